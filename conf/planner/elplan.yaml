# PPP's planner: Perturb-Configuration when the maximal precedence graph has a cycle, then LPLAN.
# Its options and their defaults (limit, eps, transit_cost, push_cost, contacts, dead_ends, k, perturbation_budget) are typed in
# ppp_jax.configs.PlannerConf.
name: elplan
