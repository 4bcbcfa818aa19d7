# The A/B baseline arm of the L-shape criterion: configs/control/learned.yaml with the LiDAR heading refit's
# minimum-area rectangle (the learned default before session 18; idvs.control.lidar_check). Reproduces the
# "before" columns of docs/results/ab_controller/README.md's closeness rows:
#   idvs eval --agent interfuser_dvs --suite town_long --workers 2 --agent-config A.yaml
# with A.yaml holding the one line `controller: configs/control/learned_lshape_area.yaml`.
extends: learned_session24
lidar_check:
  fit: area
