# The default town and background traffic (idvs.sim.config.WorldConfig).
town:
  seed: 5
  nx: 5
  ny: 4
  spacing_m: 160.0
  lane_width_m: 3.5
  parking_width_m: 2.5
  sidewalk_width_m: 3.0
  crosswalk_width_m: 4.0
  arterial_row: 1
  arterial_lanes: 2
  corner_radius_m: 30.0
  roundabout: [2, 2]
  roundabout_radius_m: 16.0
  stop_nodes: [[0, 2], [4, 2], [1, 3], [3, 0]]
  tunnels:
    - {a: [3, 1], b: [4, 1], start_frac: 0.15, end_frac: 0.85, height_m: 5.5}
    - {a: [1, 0], b: [1, 1], start_frac: 0.2, end_frac: 0.8, height_m: 5.0}
    - {a: [2, 2], b: [2, 3], start_frac: 0.2, end_frac: 0.8, height_m: 5.0}
  town_speed_mps: 8.3
  arterial_speed_mps: 11.1
  parked_prob: 0.35
  parking_slot_m: 7.0
  signal: {green_s: 14.0, yellow_s: 3.0, all_red_s: 1.5, ped_clearance_s: 9.0}
traffic:
  n_vehicles: 64
  n_pedestrians: 26
  spawn_radius_m: 120.0
  despawn_radius_m: 130.0
  min_spawn_dist_m: 35.0
  ped_speed_mps: [1.0, 1.6]
  cross_prob: 0.5
  stuck_despawn_s: 35.0
  speed_factor: [0.8, 1.05]
  behaviour:                 # idvs.sim.config.NPCBehaviour (all ours)
    gap_vehicle_m: 3.0       # bumper gap at standstill behind a vehicle (highway-env: 5 m)
    gap_stopline_m: 0.6      # front bumper to the stop line
    gap_ped_m: 3.0           # front bumper to a pedestrian
    lookahead_m: 60.0        # leader search along the NPC's lanes
    corridor_m: 25.0         # path-corridor check for pedestrians / the ego
    ego_disc_r_m: 1.1        # the ego's body as discs of this radius
    ego_disc_at: [-1.0, 0.0, 1.0]
    merge_lat_m: 4.5         # a waiting ego signalling into the lane is let in ...
    merge_max_v: 1.0         # [m/s]
    merge_max_dh_deg: 35.0
    merge_range_m: 20.0
    left_courtesy_line_m: 8.0
    standing_v: 1.0          # [m/s] slower counts as standing at a stop-sign junction
    spawn_spacing_m: 9.0
  rules:                     # idvs.sim.config.JunctionRules: the one junction rule set, NPC values (ours)
    lookahead_m: 60.0        # [m] centre to stop line
    comfort_dec: 5.0         # [m/s2] highway-env IDMVehicle COMFORT_ACC_MIN
    yellow_margin_m: 2.0     # run a yellow when centre-to-line < v^2 / (2 comfort_dec) + 2 m
    left_gap_base_m: 12.0    # unprotected left: oncoming closer than 12 m + 4.5 s * v blocks it
    left_gap_per_mps: 4.5
    priority_base_m: 10.0    # stop-sign stem: through traffic closer than 10 m + 4 s * v blocks it
    priority_per_mps: 4.0
    full_stop_m: 1.6         # front bumper within 1.6 m of the line ...
    full_stop_speed: 0.2     # ... below 0.2 m/s counts as the full stop
    ring_check_m: 20.0
    conflict_check_m: 15.0
    courtesy_s: 6.0          # through traffic lets in a stop-sign car that waited 6 s
    through_left_yields: true
