# @package _global_
# The paper's setup (Section IX): n = 3..10, 125 problems each, every problem with the maximal
# precedence graph and with the null graph, Plan() limit n**3. One job per (n, chunk).
defaults:
  - default
  - _self_
experiment:
  name: paper_tables
  problems_per_n: 125
  chunks: 5
hydra:
  mode: MULTIRUN
  sweeper:
    params:
      n: range(3,11)
      chunk: range(0,5)
