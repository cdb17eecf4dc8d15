# LPLAN alone: the precedence-guided search of push orders, no perturbation (options as elplan's).
defaults:
  - /schema/planner/ppp@_here_  # its keys: ppp_jax.pushing_conf
  - _self_
name: lplan
