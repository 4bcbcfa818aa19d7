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
  # A crawling learned agent's aim point hovers under aim_min_distance, and the route target 40 m ahead
  # round the next corner pulled it off its lane (measured, issue 13: route 3, cross-track +1.13 m, then
  # blocked): aim at the furthest predicted waypoint instead.
  aim_fallback: far_waypoint
  # The waypoints drift ~1 m left of the lane towards the oncoming traffic and do not pull back (issue 13):
  # blend in the Stanley law towards the plan's reference curve (LateralConfig, idvs.control.planner.RouteLine).
  route_keeping: true
  route_max_m: 2.0
lidar_check:
  # Phantom boxes (a parked car at the kerb where there is none held route 3 under an emergency brake for
  # 100 s) and parked trucks predicted across the lane (route 2, obstacle_false 229 s): keep only the boxes
  # the LiDAR returns confirm, refit vehicle headings by the L-shape of the returns
  # (idvs.control.lidar_check).
  enabled: true
traffic:
  red_release_steps: 20
  forced_crossover_steps: 500
