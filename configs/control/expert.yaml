# The privileged expert's planner (idvs.control.config.ExpertConfig). Values equal the dataclass defaults;
# tests check that. All "ours" (tuned on the town suites; the paper's expert is CARLA's autopilot).
a_lat: 2.0              # [m/s2] curvature speed limit v = sqrt(a_lat / kappa)
a_dec: 2.5              # [m/s2] comfortable deceleration for stop points
a_acc: 2.0              # [m/s2] acceleration used to integrate the waypoints
horizon_m: 60           # [m] path planned ahead, 1 m spacing
stop_margin_m: 1.0      # [m] front bumper to the stop line when holding
obstacle_gap_m: 3.0     # [m] bumper gap to a stopped obstacle
overtake_offset_m: 3.5  # [m] scenario B: lateral shift into the oncoming lane
overtake_ramp_m: 11.0   # [m] length of each lateral ramp
overtake_speed: 4.5     # [m/s] assumed mean speed during the manoeuvre
overtake_margin_s: 3.0  # [s] extra time the oncoming lane must stay clear
rules:                  # idvs.sim.config.JunctionRules, the expert's values (the NPCs': configs/town/default.yaml)
  lookahead_m: 45.0       # [m] junction rules apply from 45 m (centre to line)
  comfort_dec: 3.5        # [m/s2] run a yellow when room < v^2 / (2 * 3.5) + 0.5 m (room: bumper - margin)
  yellow_margin_m: 0.5
  left_gap_base_m: 14.0   # unprotected left: oncoming closer than 14 m + 5.5 s * v blocks it
  left_gap_per_mps: 5.5
  priority_base_m: 12.0   # stop-sign stem: through traffic closer than 12 m + 5 s * v blocks it
  priority_per_mps: 5.0
  full_stop_m: 2.5        # room (bumper - margin) below 2.5 m ...
  full_stop_speed: 0.05   # ... and below 0.05 m/s counts as the full stop
  ring_check_m: 20.0
  conflict_check_m: 15.0
  courtesy_s: 0.0         # off: the expert on a through road does not stop to let a stem car in
  through_left_yields: false
