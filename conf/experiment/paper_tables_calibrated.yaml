# @package _global_
# Paper mode (paper_tables: Plan() as written, contacts literal, no dead-end memo, the same n, sizes
# and seeds) on the calibrated generator maze48 (conf/generator/maze48.yaml: maze32's rooms and
# corridors scaled to a 48x48 map, calibrated to the paper's flat linear share per movable; issue 24). Its
# own records: results/paper_tables_calibrated.
defaults:
  - paper_tables
  - override /generator: maze48
  - _self_
experiment:
  name: paper_tables_calibrated
