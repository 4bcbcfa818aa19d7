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
