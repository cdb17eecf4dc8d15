# The sequential planner (beyond the paper): complete weighted A* over macro pushes.
# Its options and their defaults are typed in ppp_jax.configs.PlannerConf.
name: sequential
