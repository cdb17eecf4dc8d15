# @package _global_
# Paper mode's problems (paper_tables: maze32, n = 3..10, 125 each, the same seeds; graph mode only)
# planned once per reading of ELPLAN's two parameters the paper leaves open for its random problems
# (issue 24): eps = 3, 4, 6 cells (robot diameters) and Select()'s tie-break nearest (paper mode's),
# seeded random or best of ties (every tie tried: an upper bound, not a policy). One job per
# reading (9, the heaviest first), each over every (n, chunk), its records in
# results/paper_sensitivity/<select>-eps<eps>; when the multirun ends the sensitivity table of them
# all is printed (ppp-jax tables --sensitivity results/paper_sensitivity prints it again).
defaults:
  - paper_tables
  - _self_
experiment:
  name: paper_sensitivity
  modes: [graph]
out_dir: results/paper_sensitivity/${planner.select}-eps${planner.eps}
tables:
  sensitivity: results/paper_sensitivity
hydra:
  sweeper:
    params:
      n: "null"
      chunk: "null"
      planner.select: best,nearest,random
      planner.eps: 3,4,6
