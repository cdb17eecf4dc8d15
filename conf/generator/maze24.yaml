# Smaller, more crowded rooms-and-corridors workspaces (24x24, 2-wide corridors): harder problems.
# These are the defaults of ppp_jax.generate.GeneratorConfig (height, width, rooms, room_size,
# corridor_width, extra_doors, shapes, narrow_bias, robot_goal_probability, require_pushable_alone,
# nontrivial, max_attempts); see ppp_jax.pushing_conf.GeneratorConf.
defaults:
  - /schema/generator/ppp@_here_  # its keys: ppp_jax.pushing_conf
  - _self_
name: maze24
