# ELPLAN (Plan() limit and eps as for elplan), then the sequential planner with the rest of a 60 s
# budget (plan_problem's defaults).
defaults:
  - elplan
  - _self_
name: auto
