# The default workspaces: 32x32 rooms and corridors. Calibrated so that the share of linear and
# solved problems is near the paper's Table II (see docs/sweeps.md, "generator"): 3-wide corridors, and
# narrow cells twice as likely (narrow_bias 1.0) to hold a movable as open ones.
defaults:
  - maze24
  - _self_
name: maze32
height: 32
width: 32
room_size: [5, 8]
corridor_width: 3
narrow_bias: 1.0
