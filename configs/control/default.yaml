# Hybrid safety controller (idvs.control.config.ControllerConfig). Values equal the dataclass defaults;
# tests/control/test_config.py checks that. Sources: §3.4 / §3.7 / App. B of the paper, InterFuser's
# team_code/interfuser_config.py ("InterFuser"), or "ours" where both are silent.
planner:
  d_min: 4.0   # [m] §3.4
  d_max: 50.0  # [m] §3.4
tracker:
  detect_threshold: 0.3          # density existence prob for a detection (ours)
  alpha_scale: 0.4               # alpha = 0.4 * confidence, §3.4
  match_gate: 3.0                # [m] nearest-neighbour gate (ours)
  max_misses: 5                  # unmatched frames before deletion, 0.25 s at 20 Hz (ours)
  velocity_source: detection     # detection (speed + heading) | finite_difference | window
  velocity_window_s: 0.5         # [s] velocity_source window only (ours)
  heading_from_velocity_above: null  # [m/s] moving tracks take the box heading from their velocity (ours)
  nominal_dt: 0.05               # [s] 20 Hz control loop, §3.7
turn_pid:    # InterFuser: turn_KP/KI/KD, turn_n
  kp: 1.25
  ki: 0.75
  kd: 0.3
  n: 40
speed_pid:   # InterFuser: speed_KP/KI/KD, speed_n
  kp: 5.0
  ki: 0.5
  kd: 1.0
  n: 40
lateral:
  min_speed: 0.01         # [m/s] heading error zeroed below this (InterFuser)
  aim_min_distance: 0.5   # [m] nearer aim points fall back to aim_fallback (ours)
  aim_fallback: target    # target | far_waypoint (ours)
  route_keeping: false    # Stanley blend towards the sparse plan where it is straight (ours, LateralConfig)
  route_deadband_m: 0.3
  route_full_m: 0.8
  route_deadband_rad: 0.05
  route_full_rad: 0.15
  route_gain: 1.0
  route_soft_speed: 1.0
  route_intent_m: 2.0
  route_bend_max: 0.6
  route_lane_change_m: 40.0
  route_overtake_range_m: 30.0
  route_overtake_lane_m: 1.5
  route_overtake_speed: 1.0
  route_intent_junction_m: 0.0  # [m] no overtake intent this close before a junction node (0: off; LateralConfig)
  route_max_m: .inf            # [m] no route keeping this far off the plan (.inf: no cap)
longitudinal:
  waypoint_dt: 0.5            # [s] between predicted waypoints (2 Hz labels, TransFuser/InterFuser)
  max_lateral_accel: 2.5      # [m/s^2] v <= sqrt(a / kappa) (ours)
  curvature_chord: 2.0        # [m] point spacing for the Menger curvature (ours)
  brake_speed: 0.1            # [m/s] brake when desired speed below (InterFuser brake_speed)
  brake_ratio: 1.1            # brake when speed > 1.1 * desired (InterFuser)
  max_throttle: 0.75          # (InterFuser)
  clip_delta: 0.35            # [m/s] (InterFuser; TransFuser uses 0.25)
traffic:
  light_threshold: 0.7             # P(red) + P(yellow) > 0.7, §3.7
  junction_threshold: 0.5          # red lights enforced only when P(junction) > 0.5 (ours, §3.7 fig.)
  stopped_speed: 0.1               # [m/s] (CARLA stop test threshold)
  forced_crossover_steps: 1000     # 50 s at 20 Hz, §3.7
  forced_crossover_max_steps: 200  # 10 s at 20 Hz (ours)
  forced_crossover_speed: 2.0      # [m/s] desired-speed floor while crossing (ours)
  red_release_steps: 1             # steps without red that reset the stopped-at-red count (ours)
  stop_sign_threshold: 0.6         # (InterFuser)
  stop_sign_release: 0.3           # (ours)
  stop_sign_hold_steps: 20         # 1 s at 20 Hz (ours)
collision:
  horizons: [0.0, 0.5, 0.75, 1.0, 1.5, 2.0]  # [s] §3.7
  buffer: 2.0                  # [m] App. B (§3.7's text says 2.5 m; App. B and InterFuser's code use 2.0)
  emergency_min_distance: 3.0  # [m] brake when d_0 < max(3.0, v), App. B
  v_max: 6.5                   # [m/s] 23 km/h, App. B
  damping_speed: 2.5           # [m/s] max(0, v - 2.5), App. B
  grid_resolution: 0.25        # [m] (ours)
  grid_x_min: -5.0             # [m] (ours)
  grid_x_max: 35.0             # [m] (ours)
  grid_y_half: 20.0            # [m] (ours)
  path_length: 30.0            # [m] (ours)
  path_step: 0.25              # [m] (ours)
  ego_length: 5.0              # [m] highway-env Vehicle.LENGTH
  ego_width: 2.0               # [m] highway-env Vehicle.WIDTH
  lateral_margin: 0.3          # [m] (ours)
  lateral_samples: 5           # (ours)
lidar_check:                   # LiDAR evidence for the density map's boxes (idvs.control.lidar_check; ours)
  enabled: false
  range_m: 20.0
  min_points: 3
  margin_m: 0.3
  z_min: 0.3
  z_max: 2.5
  refit_heading: true
  vehicle_min_length: 2.5
  refit_radius_m: 3.0
  refit_min_points: 10
  angle_step_deg: 5.0
  elongation: 1.5
