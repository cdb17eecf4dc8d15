# @package _global_
# Beyond the paper: tiny problems (up to 3 movables) labelled by the exact planner, to check how
# often a cycle-free maximal precedence graph coincides with true linearity (claim 1).
defaults:
  - default
  - override /generator: tiny
  - _self_
experiment:
  name: beyond_paper
  n_values: [2, 3]
  problems_per_n: 40
  modes: [graph]
  exact_labels: true
