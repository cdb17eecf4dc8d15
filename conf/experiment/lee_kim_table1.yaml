# @package _global_
# Lee & Kim's Table 1: retrieve an obstructed target from scenes of 15 ... 40 objects, with the
# clearance method (ours) and the Srivastava et al. baseline as Lee & Kim run it (random put-downs);
# 20 scenes per size. The mode srivastava_sampled (random put-downs and blind sampled grasps) is
# slow on crowded scenes: add it to modes on fewer scenes (docs/results.md).
# Its keys and their defaults (n_values 15..40, modes srivastava and clearance, task_planner, room:
# the scenes' room, ppp_jax.tabletop.generate.Room, scene_seed): ppp_jax.tabletop.conf.
defaults:
  - /schema/experiment/tabletop@experiment
  - _self_
experiment:
  name: lee_kim_table1
  problems_per_n: 20
