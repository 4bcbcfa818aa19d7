# The learned agents' controller: configs/control/default.yaml (the dataclass defaults) with these overrides
# (ours). The expert keeps default.yaml: its oracle map's speed channel is exact.
tracker:
  # A learned density map's speed channel is a guess from one frame (measured, issue 13: parked cars
  # predicted at 5-7 m/s), which the safety sweep turns into cars driving into the ego's lane; the one-step
  # difference of the detections' ~0.3 m position noise is ~6 m/s. Over 0.5 s it is ~1 m/s before smoothing.
  velocity_source: window
  velocity_window_s: 0.5    # [s]
  # ... and its heading channel is off by 0.5-1.4 rad on oncoming cars (measured, issue 13): a moving
  # track's box takes the direction it is seen to move in
  heading_from_velocity_above: 2.0   # [m/s]
lateral:
  aim_fallback: far_waypoint
  route_keeping: true
lidar_check:
  enabled: true
