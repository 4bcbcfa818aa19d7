# The A/B arm of session 21's two controller changes (issue 13): learned.yaml without the LiDAR free-space trim
# of box sides facing the ego and without the cross-traffic gate on a red hold's release -- the learned
# controller as sessions 18-20 measured it.
extends: learned
lidar_check:
  trim_free_space: false
traffic:
  red_hold_clear: false
