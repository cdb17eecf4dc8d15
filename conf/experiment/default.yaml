# @package _global_
# The README's main job: a small sweep (8 problems per n = 3..10, both modes) in one process.
experiment:
  name: default
  kind: ppp          # ppp (Tables II-IV) | tabletop (Lee & Kim Table 1)
  n_values: [3, 4, 5, 6, 7, 8, 9, 10]
  problems_per_n: 8
  chunks: 1
  modes: [graph, "null"]
  seed: 0
  exact_labels: false
  exact_budget: 2000000
  fail_index: null   # tests: make this problem index fail
  # ask for every precedence graph of a job's problems in one kernel batch
  batch_across_problems: true
