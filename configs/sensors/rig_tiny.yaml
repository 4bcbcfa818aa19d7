# The `tiny` overlay of InterFuser's rig (same poses as rig_paper.yaml) for CPU training.
# Budget: >= 20 samples/s on 2 cores = 50 ms fwd+bwd per sample; timm resnet18d costs ~16 ms per 96 px
# view and scales ~ with pixels (~7 ms at 64 px). Front view 96 (16 ms) + two 64 px sides + 64 px focus
# (3 x ~7 ms) leaves the rest of the budget to the LiDAR / DVS branches and the transformer, which must
# therefore use lighter backbones or share one (the model side decides). Raw renders are a little larger
# than the views (front 128 x 96, sides 96 x 72) so the crops keep InterFuser's geometry:
# front view = 96 x 96 centre of the 128 x 96 front; focus = 32 x 32 centre crop of the raw front
# (~33 deg fov, InterFuser's is ~22 deg) upsampled to 64; LiDAR BEV 96 x 96 at 4 px/m = 24 m ahead x +-12 m.
name: tiny
sensors:
  - {type: sensor.camera.rgb, id: rgb, x: 1.3, y: 0.0, z: 2.3, yaw: 0.0, width: 128, height: 96, fov: 100.0}
  - {type: sensor.camera.rgb, id: rgb_left, x: 1.3, y: 0.0, z: 2.3, yaw: 60.0, width: 96, height: 72, fov: 100.0}
  - {type: sensor.camera.rgb, id: rgb_right, x: 1.3, y: 0.0, z: 2.3, yaw: -60.0, width: 96, height: 72, fov: 100.0}
  - {type: sensor.camera.dvs, id: dvs, x: 1.3, y: 0.0, z: 2.3, yaw: 0.0, width: 128, height: 96, fov: 100.0}
  - {type: sensor.camera.dvs, id: dvs_left, x: 1.3, y: 0.0, z: 2.3, yaw: 60.0, width: 96, height: 72, fov: 100.0}
  - {type: sensor.camera.dvs, id: dvs_right, x: 1.3, y: 0.0, z: 2.3, yaw: -60.0, width: 96, height: 72, fov: 100.0}
  - {type: sensor.lidar.ray_cast, id: lidar, x: 1.3, y: 0.0, z: 2.5}
  - {type: sensor.other.imu, id: imu}
  - {type: sensor.other.gnss, id: gps}
  - {type: sensor.speedometer, id: speed}
views: {front: 96, side: 64, focus_crop: 32, focus: 64}
lidar:
  channels: 64
  azimuth_bins: 512       # 0.7 deg; 32768 rays / sweep
  range_m: 50.0
  bev_size: 96
  bev_px_per_m: 4.0
dvs_substeps: 0
scene_radius_m: 120.0
