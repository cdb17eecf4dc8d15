# The complete sequential planner (weighted A* over macro pushes); its node and time budgets are
# plan_problem's defaults (20000 states, 60 s), limit and eps are unused.
defaults:
  - elplan
  - _self_
name: sequential
