# The `tiny` rig (rig_tiny.yaml, same poses and sizes) plus a real focus camera: the focus view is the render of
# its own narrow-FOV RGB camera instead of an upsampled crop of the 128 px front (issue 13, session 19).
# Why: a signal lamp is 0.26 m; at a stop line the signal head stands 19.3-38 m from the camera (the far side
# of the junction), 5-17 deg right of the lane and 4-8 deg up (every signal arm and lane of the town,
# paper_repro/focus_geometry.py). The tiny front's focal length is 53.7 px, so the lit lamp is 0.7 rendered px
# there: one ray per pixel hits it or not by chance, and the 32 px crop upsampled to 64 shows the same samples.
# The focus camera: 96 x 96 at 36 deg (+-18 deg covers the 17.0 deg worst case with yaw 0, so the flip
# augmentation stays exact), focal 148 px, area-resized to the 64 px view (2.25 rays per view pixel): the lamp
# spans 2.0 rendered px at 19.3 m, 1.7 at the median 22.7 m, 1.0 from 16 m short of the line (37.6 m), so it is
# always sampled at the line and its colour survives the resize as a partial pixel. Ours, not the paper's
# (InterFuser's focus is a 128 px crop of an 800 px front at 100 deg, focal 336 px: 4.5 px lamps at 19.3 m).
name: tiny_focus
sensors:
  - {type: sensor.camera.rgb, id: rgb, x: 1.3, y: 0.0, z: 2.3, yaw: 0.0, width: 128, height: 96, fov: 100.0}
  - {type: sensor.camera.rgb, id: rgb_left, x: 1.3, y: 0.0, z: 2.3, yaw: 60.0, width: 96, height: 72, fov: 100.0}
  - {type: sensor.camera.rgb, id: rgb_right, x: 1.3, y: 0.0, z: 2.3, yaw: -60.0, width: 96, height: 72, fov: 100.0}
  - {type: sensor.camera.rgb, id: rgb_focus, x: 1.3, y: 0.0, z: 2.3, yaw: 0.0, width: 96, height: 96, fov: 36.0}
  - {type: sensor.camera.dvs, id: dvs, x: 1.3, y: 0.0, z: 2.3, yaw: 0.0, width: 128, height: 96, fov: 100.0}
  - {type: sensor.camera.dvs, id: dvs_left, x: 1.3, y: 0.0, z: 2.3, yaw: 60.0, width: 96, height: 72, fov: 100.0}
  - {type: sensor.camera.dvs, id: dvs_right, x: 1.3, y: 0.0, z: 2.3, yaw: -60.0, width: 96, height: 72, fov: 100.0}
  - {type: sensor.lidar.ray_cast, id: lidar, x: 1.3, y: 0.0, z: 2.5}
  - {type: sensor.other.imu, id: imu}
  - {type: sensor.other.gnss, id: gps}
  - {type: sensor.speedometer, id: speed}
views: {front: 96, side: 64, focus_crop: 32, focus: 64, focus_camera: rgb_focus}
lidar:
  channels: 64
  azimuth_bins: 512       # 0.7 deg; 32768 rays / sweep
  range_m: 50.0
  bev_size: 96
  bev_px_per_m: 4.0
dvs_substeps: 0
scene_radius_m: 120.0
