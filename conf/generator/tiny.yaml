# Tiny maps for tests and for the exact planner's labels (beyond the paper).
defaults:
  - maze24
  - _self_
name: tiny
height: 12
width: 12
rooms: [2, 2]
room_size: [3, 4]
corridor_width: 1
shapes: {"1x1": 1.0}
