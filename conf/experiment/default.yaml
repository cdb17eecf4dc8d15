# @package _global_
# The README's main job: a small sweep (8 problems per n = 3..10, both modes) in one process.
# Its settings are the defaults of ppp_jax.pushing_conf.PushingExperimentConf (the shared keys of
# ppp_jax.configs.ExperimentConf: name, kind, n_values, problems_per_n, chunks, modes, seed,
# allow_errors; the pushing world's: exact_labels, exact_budget, fail_index, batch_across_problems).
defaults:
  - /schema/experiment/ppp@experiment
  - _self_
experiment:
  name: default
