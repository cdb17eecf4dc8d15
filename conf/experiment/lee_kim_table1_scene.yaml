# @package _global_
# Lee & Kim's Table 1, second protocol (issue 24): one fixed scene per size (Object-15 ... Object-40,
# each drawn from scene_seed 0, the first scene of lee_kim_table1's protocol; not chosen by its
# results) and 10 randomized runs of each method on it (the run's seed = experiment seed + index:
# the baseline's random put-downs; ours is deterministic, so its 10 runs agree). The paper's table
# fits this reading: its "ours" column is a whole number in every row and its baseline's cells are
# multiples of 0.1 (docs/results.md). Same room, methods and planner as lee_kim_table1.
defaults:
  - lee_kim_table1
  - _self_
experiment:
  name: lee_kim_table1_scene
  problems_per_n: 10
  scene_seed: 0
