# Smaller, more crowded rooms-and-corridors workspaces (24x24, 2-wide corridors): harder problems.
name: maze24
height: 24
width: 24
rooms: [3, 3]
room_size: [4, 7]
corridor_width: 2
extra_doors: 0.25
# shape -> probability of a movable having it
shapes: {"1x1": 0.5, "2x2": 0.3, "1x2": 0.1, "2x1": 0.1}
narrow_bias: 4.0
robot_goal_probability: 0.5
require_pushable_alone: true
nontrivial: true
max_attempts: 200
