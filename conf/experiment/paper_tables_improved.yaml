# @package _global_
# The paper's problems and setup (paper_tables) with Plan() improved beyond the paper (`improved`
# mode): one recursion per free-space component of the reachable contacts, and the dead-end memo.
# Its own records: results/paper_tables_improved.
defaults:
  - paper_tables
  - _self_
experiment:
  name: paper_tables_improved
planner:
  contacts: components
  dead_ends: true
