# @package _global_
# The paper's setup (Section IX): n = 3..10, 125 problems each, every problem with the maximal
# precedence graph and with the null graph, Plan() limit n**3. One job per (n, chunk).
# Plan() as the paper's pseudo-code is written (`paper` mode): contacts `literal` (I_tmp refrozen
# inside the contact loop), no dead-end memo. `literal` is closer to the paper's Table III than
# `all` on a sample (README "Tables II-IV regenerated", docs/results.md).
defaults:
  - default
  - _self_
experiment:
  name: paper_tables
  problems_per_n: 125
  chunks: 5
  # each problem asks for its own graphs, so kernel_s holds all its backend time (Table IV); on
  # this CPU the cross-problem batch is no faster (README "Sweeps")
  batch_across_problems: false
planner:
  contacts: literal
  dead_ends: false
hydra:
  mode: MULTIRUN
  sweeper:
    params:
      n: range(3,11)
      chunk: range(0,5)
