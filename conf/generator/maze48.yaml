# Calibrated (issue 24; beyond the paper's text, and said so): maze32's rooms and corridors (a 3x3
# lattice of 5-8 cell rooms, 3-wide corridors, narrow cells twice as likely to hold a movable) on a
# 48x48 map, so the longer corridors and larger free space keep the share of cyclic problems from
# rising with n as it does on the fixed 32x32 map. Calibrated to one thing: the slope of Table II's
# linear share per movable, flat in the paper (-1.4 +- 1.4 points per movable); only the map's size
# was changed, to 48 (the paper gives neither its map's size nor its discretization).
defaults:
  - maze32
  - _self_
name: maze48
height: 48
width: 48
