# An arm of issue 13 (session 22, not yet adopted): learned.yaml with the LiDAR returns no kept box explains
# within 8 m as standing obstacles for the collision check (idvs.control.lidar_check, step 4) -- session 21's
# town_long route 4 pedestrian, beside the car and never in the density map, was in the LiDAR all along.
#   idvs eval --agent interfuser_dvs --suite town_short --workers 2 --agent-config A.yaml
# with A.yaml holding the one line `controller: configs/control/learned_unexplained.yaml`.
extends: learned_session24
lidar_check:
  unexplained_range_m: 8.0
