# @package _global_
# The README's main job: a small sweep (8 problems per n = 3..10, both modes) in one process.
# Its settings are the defaults of ppp_jax.configs.ExperimentConf (kind, n_values, problems_per_n,
# chunks, modes, seed, exact_labels, exact_budget, fail_index, batch_across_problems, allow_errors,
# task_planner, room).
experiment:
  name: default
