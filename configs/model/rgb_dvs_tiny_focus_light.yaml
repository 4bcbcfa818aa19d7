# Camera-only, with DVS (issue 15's `rgb_dvs` config): interfuser_dvs_tiny_focus_light less its LiDAR -- RGB x 4 +
# DVS x 3. The pair of rgb_tiny_focus_light.yaml (see there: no LiDAR BEV density path, no LiDAR check in the agent).
extends: interfuser_dvs_tiny_focus_light
model:
  lidar: false
  density_bev: 0
