# InterFuser's sensor rig at the paper's sizes (InterFuser leaderboard/team_code/interfuser_agent.py
# `sensors()`: rgb 800x600 and rgb_left / rgb_right 400x300 at (1.3, 0, 2.3) m, fov 100, yaw 0 / -60 / +60
# in CARLA's left-handed yaw = +60 / -60 in ours; lidar at (1.3, 0, 2.5) m), plus one DVS per RGB camera.
# Views (idvs.sensors.camera.make_views): front 224 (short side resized to 224, centre crop), sides 128
# (same recipe), focus = 128 x 128 centre crop of the raw 800 x 600 front (no resize, ~22 deg fov).
name: paper
sensors:
  - {type: sensor.camera.rgb, id: rgb, x: 1.3, y: 0.0, z: 2.3, yaw: 0.0, width: 800, height: 600, fov: 100.0}
  - {type: sensor.camera.rgb, id: rgb_left, x: 1.3, y: 0.0, z: 2.3, yaw: 60.0, width: 400, height: 300, fov: 100.0}
  - {type: sensor.camera.rgb, id: rgb_right, x: 1.3, y: 0.0, z: 2.3, yaw: -60.0, width: 400, height: 300, fov: 100.0}
  - {type: sensor.camera.dvs, id: dvs, x: 1.3, y: 0.0, z: 2.3, yaw: 0.0, width: 800, height: 600, fov: 100.0}
  - {type: sensor.camera.dvs, id: dvs_left, x: 1.3, y: 0.0, z: 2.3, yaw: 60.0, width: 400, height: 300, fov: 100.0}
  - {type: sensor.camera.dvs, id: dvs_right, x: 1.3, y: 0.0, z: 2.3, yaw: -60.0, width: 400, height: 300, fov: 100.0}
  - {type: sensor.lidar.ray_cast, id: lidar, x: 1.3, y: 0.0, z: 2.5}
  - {type: sensor.other.imu, id: imu}
  - {type: sensor.other.gnss, id: gps}
  - {type: sensor.speedometer, id: speed}
views: {front: 224, side: 128, focus_crop: 128, focus: 128}
lidar:
  channels: 64            # SPEC §3
  azimuth_bins: 1024      # 0.35 deg; 65536 rays / sweep, ~20k points after CARLA's 45 % general drop-off
  range_m: 50.0
  bev_size: 224           # InterFuser: 224 x 224 at 8 px/m = 28 m ahead x +-14 m
  bev_px_per_m: 8.0
dvs_substeps: 0
scene_radius_m: 150.0
