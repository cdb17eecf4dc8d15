# Calibrated (issue 24; beyond the paper's text, and said so): maze32's layout scaled by 1.5, a
# 48x48 map with a 3x3 lattice of rooms 8-12 cells a side (maze32's 5-8, times 1.5), 3-wide
# corridors and narrow cells twice as likely to hold a movable, so the movables' density falls as
# the map grows and the share of cyclic problems no longer rises with n as on the fixed 32x32 map.
# Calibrated to one thing: the slope of Table II's linear share per movable, flat in the paper
# (-1.4 +- 1.4 points per movable). The 48x48 map with maze32's own 5-8 cell rooms, tried first,
# made the share fall faster on the full run, not flatter (docs/results.md, "The calibrated
# generator", gives both slopes). The paper gives neither its map's size nor its rooms.
defaults:
  - maze32
  - _self_
name: maze48
height: 48
width: 48
room_size: [8, 12]
