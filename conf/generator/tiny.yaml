# Tiny maps for tests and for the exact planner's labels (beyond the paper). `shapes` merges into
# the default weights (a dict setting does): 1x1 1.0, 2x2 0.3, 1x2 0.1, 2x1 0.1, so a 1x1 is 2/3
# of the movables here (records and results were made so; `2x2: 0` and the like would draw 1x1 only).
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
