# @package _global_
# Lee & Kim's Table 1: retrieve an obstructed target from scenes of 15 ... 40 objects, with the
# clearance method (ours) and the Srivastava-style baseline; 20 scenes per size.
defaults:
  - default
  - _self_
experiment:
  name: lee_kim_table1
  kind: tabletop
  n_values: [15, 20, 25, 30, 35, 40]
  problems_per_n: 20
  chunks: 1
  modes: [srivastava, clearance]
  task_planner: pyperplan
