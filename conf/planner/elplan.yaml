# PPP's planner: Perturb-Configuration when the maximal precedence graph has a cycle, then LPLAN.
# Its options and their defaults (limit, eps, transit_cost, push_cost, contacts, dead_ends, k, perturbation_budget) are typed in
# ppp_jax.pushing_conf.PlannerConf.
defaults:
  - /schema/planner/ppp@_here_  # its keys: ppp_jax.pushing_conf
  - _self_
name: elplan
