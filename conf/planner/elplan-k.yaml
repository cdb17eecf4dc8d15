# ELPLAN-k (LP_eps^k, beyond the paper): a bounded search over perturbations, then LPLAN.
# Its options and their defaults are typed in ppp_jax.configs.PlannerConf.
name: elplan-k
