# auto (beyond the paper): ELPLAN, then ELPLAN-k, then the sequential planner.
# Its options and their defaults are typed in ppp_jax.configs.PlannerConf.
name: auto
