# ELPLAN-k (LP_eps^k, beyond the paper): a bounded search over perturbations, then LPLAN.
# Its options and their defaults are typed in ppp_jax.pushing_conf.PlannerConf.
defaults:
  - /schema/planner/ppp@_here_  # its keys: ppp_jax.pushing_conf
  - _self_
name: elplan-k
