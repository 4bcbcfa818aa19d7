# The A/B arm of session 21's controller change (issue 13): learned.yaml without the LiDAR free-space trim of box
# sides facing the ego -- the learned controller as sessions 18-20 measured it (nor session 22's crossover gate).
extends: learned_session21.yaml
lidar_check:
  trim_free_space: false
