# The sequential planner (beyond the paper): complete weighted A* over macro pushes.
# Its options and their defaults are typed in ppp_jax.pushing_conf.PlannerConf.
defaults:
  - /schema/planner/ppp@_here_  # its keys: ppp_jax.pushing_conf
  - _self_
name: sequential
