# Camera-only, without DVS (issue 15's `rgb` config): interfuser_tiny_focus_light less its LiDAR -- RGB x 4 (front,
# left, right, the focus camera) and nothing else. LiDAR sees obstacles in any light, so with it the DVS's share of
# perception is diluted; this pair (`rgb` / `rgb_dvs`) shows it undiluted. The LiDAR BEV density path goes with the
# LiDAR (density_bev 0), and the agent of a model without LiDAR runs the controller without its LiDAR check
# (idvs.models.agent: lidar_check is switched off, the frozen agent config records it). The rig still mounts the
# LiDAR (the same tiny_focus data trains every variant); nothing reads it.
extends: interfuser_tiny_focus_light
model:
  lidar: false
  density_bev: 0
