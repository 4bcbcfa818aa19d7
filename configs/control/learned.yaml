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
  # ... but not from beyond 2 m off the plan: after a junction turn the waypoints missed (route 0, 11 m off)
  # a full-weight pull back swept across the pavement into a pedestrian (measured, issue 13)
  route_max_m: 2.0
  # ... and past a lane-change point the plan is a reference again after 10 m (LateralConfig, 40 m before): with
  # none for 40 m past a CHANGELANERIGHT point the waypoints took town_short route 3 1.9 m and then 7.2 m off the
  # plan, over the kerb twice. A/B, session 17 (docs/results/ab_controller/README.md, the range-target
  # interfuser_dvs): town_short DS 85.05 vs 75.29 (route 3 86.2 vs 27.7, the other five identical), town_long
  # in the same README.
  route_lane_change_after_m: 10.0
  # ... and through junction turns too (LateralConfig.route_turns): 7 of 10 town_long routes ended blocked
  # inside a junction after the waypoints cut the turn (route 3: 4 m right of its lane, 25 deg off the plan);
  # the plan's arcs follow the true connectors to 0.2 m median. A/B on all ten town_long routes (issue 13):
  # DS 23.13 vs 11.48, RC 41.6 vs 19.9 %, no route lower (docs/results/ab_controller/README.md).
  route_turns: true
  # ... and round a roundabout the route crosses STRAIGHT (LateralConfig.route_roundabouts): its ring's plan nodes
  # bend 0.6-0.7 rad, so there was no reference and the learned waypoints drove straight over the island
  # (session 21's town_long routes 8 and 9: 4 layout + 1 vehicle collision at the roundabout, (320, 320)).
  route_roundabouts: true
  # ... and where the waypoints' swept path is blocked but the plan's is clear, check and steer the plan's
  # (LateralConfig.plan_path): town_short route 1 stood 169 s beside a kerbside parked car (its box tracked to
  # 0.1 m of the truth, 0.3 m inside the lane) that the corridor of waypoints drifting 0.2-0.5 m right clipped,
  # while the lane centre passed it. A/B on town_short (issue 13, docs/results/ab_controller/README.md):
  # DS 68.67 vs 49.31, RC 93.4 vs 57.8 %, 4 of 6 routes completed (none before), 4 red lights (1 before).
  plan_path: true
lidar_check:
  # Phantom boxes (a parked car at the kerb where there is none held route 3 under an emergency brake for
  # 100 s) and parked trucks predicted across the lane (route 2, obstacle_false 229 s): keep only the boxes
  # the LiDAR returns confirm, refit vehicle headings by the L-shape of the returns
  # (idvs.control.lidar_check).
  enabled: true
  # ... by the closeness criterion of the L-shape fit (Zhang et al. 2017), not the minimum-area rectangle: a long
  # vehicle's corner clipped by the 3 m refit radius is a right triangle, which the area criterion fits along its
  # hypotenuse -- scenario C's 8 m truck took a box at 30 deg into the lane and held town_long routes 5, 7 and 9
  # under an emergency brake for 184-351 s (obstacle_false). A/B on those three routes (session 18,
  # docs/results/ab_controller/README.md; the other arm configs/control/learned_lshape_area.yaml): DS 41.11 vs
  # 20.77, RC 68.8 vs 27.7 %; route 7 completed (98.7 vs 26.5), route 9 past the truck (RC 79.2 vs 13.9 %).
  fit: closeness
  # ... and a box side facing the ego moves back to the nearest return inside the box, up to 0.6 m: the rays that
  # returned from an object's near face crossed the space before it (idvs.control.lidar_check, step 3). town_short
  # route 2 stood 180 s (blocked, obstacle_false) beside an 8 m parked truck whose box the model put 0.3 m into
  # the lane, inside the corridor the collision check sweeps (session 21).
  trim_free_space: true
  trim_max_m: 0.6           # [m]
traffic:
  # The learned light classifier holds P(red) ~0.87 at a line whose light is green (route 5, causal
  # confusion: in the expert's data a car stands at a line only at red), and single-frame dips below 0.7
  # restarted the 50 s forced-crossover count, so the car stood 163 s: 1 s without a red resets it ...
  red_release_steps: 20
  # ... and the crossover comes after 25 s, not 50 s: no light of our town is red for longer than 20 s
  # (configs/town/default.yaml signal: 1.5 all-red + 14 green + 3 yellow + 1.5 all-red of the other group)
  forced_crossover_steps: 500
  # Junction traffic as evidence for the traffic rules (idvs.control.safety.junction_scene, ours). On town_long,
  # 9 red-light infractions of the shipped interfuser_dvs came from forced crossovers and from stop signs the
  # model saw at signalised junctions (route 3: P(stop sign) at a red light 4 m before the line, the hold over,
  # the car went on red). A/B, issue 13 session 14 (docs/results/ab_controller/README.md, the other arm
  # configs/control/learned_no_junction.yaml): town_long DS 44.53 vs 20.35, RC 69.4 vs 54.8 %, 6 vs 2 routes
  # completed, 10 vs 18 red lights; town_short DS 76.59 vs 68.59, RC 91.1 vs 93.3 %.
  cross_clear_steps: 40        # 2 s with no track crossing the path ahead before a forced crossover / stop-sign go
  # The forced crossover's own gate (TrafficRuleConfig.crossover_*: 8 s with no crosser faster than 1.5 m/s, and
  # 4 m/s while crossing) releases into the ego's green 79 % of the time against 41 % for this 2 s gate, open loop
  # (docs/results/crossover_gate), but closed loop (session 22) it did not pay: town_long routes 0-7 DS 57.25 vs
  # 55.14, 11 red lights vs 13 (7 forced crossovers vs 11), and town_short routes 1-3 timed out (the waits are
  # longer; session 21 completed all six) -- so it is the arm configs/control/learned_crossover_gate.yaml.
  # The green-evidence release (0.5 s of a car moving with the light, oncoming or ahead in lane, ends a red hold
  # once the car has stood 5 s) was for a light head that believed red at a green line. The interfuser_dvs
  # trained on the range target (session 16, docs/results/light_label) sees the reds, and 5 of its 6 town_short
  # red lights followed that release at a red (P(red) 0.92, 13.7 s standing); without it town_short DS rose
  # from 52.80 to 75.29 (RC 90.2 %, 1 red light, 3 of 6 routes completed; the session-13 checkpoint with the
  # release: 69.76, 4 red lights; docs/results/light_label/README.md). The arm with it:
  # configs/control/learned_green_evidence.yaml.
  green_evidence_steps: 0
  green_after_steps: 100
  # A red hold that ends only once 2 s (cross_clear_steps) saw no track crossing the path ahead
  # (TrafficRuleConfig.red_hold_clear) stays off: 7 of session 20's 17 town_long red lights were holds released
  # at the red (P(red) 0.85 -> 0.05 within 1.5 s), but at a stop-sign junction the light head believes red
  # (P 0.55-0.83), and with the gate the car stood 66 s there until the cross traffic left a 2 s gap, then timed out
  # (town_short route 1 with the stage-2 light path, session 21: 126.9 s stopped for "red", timeout; 52.1 s and
  # completed, DS 95.3, without it). Hysteresis (red_hold_release) stays off too: at those releases the heads'
  # P(red) fell to 0.05-0.4, below any release threshold.
  red_hold_clear: false
  # A red hold the light head keeps at a green ends once the focus view has shown a lit green lamp and no lit red /
  # yellow one for 0.5 s, the ego having stood 1 s at the line (idvs.control.lamp_check; the lamp_check block
  # below); the car then crosses as after a forced crossover. 13 of the shipped interfuser_dvs's 15 town_long red
  # lights (session 22) were forced crossovers after standing through greens its head read as red. A/B, session 23
  # (docs/results/ab_controller/README.md; adopted session 24, the other arm configs/control/learned_session23.yaml):
  # town_short DS 91.14 vs 80.72, 0 red lights vs 2; town_long DS 76.65 vs 58.83, 7 red lights vs 15, no red light
  # after a lamp release. It never fires at dusk or in glare (the lamp's colour is not there to read) nor on the
  # tiny RGB rig's cropped focus view (interfuser, town_short: every route as without it).
  lamp_green_steps: 10          # 0.5 s of a lit green lamp
  lamp_green_after_steps: 20    # the ego has stood 1 s at the red
  # A lamp-started crossover ends before the line once the lamp has read no lit green for 0.5 s (a yellow reads as
  # no colour) while the car's front is > 2 m before the plan's line and it can stop there at 4 m/s^2; the red hold
  # then lasts until the lamp reads green again (TrafficRuleConfig.lamp_abort_*; session 25's three red lights after
  # lamp releases late in a green). A lamp crossover runs at 4 m/s, not the forced crossover's creep at 2.
  # Session 26's arm learned_s26.yaml, adopted session 27 (the other arm: learned_session24.yaml): town_long DS
  # 86.36 / RC 100 %, 10 of 10 completed, 5 red lights, no collision (this file before: 76.65 / 95.3 %, 7 red
  # lights); town_short 91.66 / 97.7 % (91.14 / 96.0 %), 9 lamp releases all at a green, 3 aborts all at a yellow;
  # the RGB interfuser 65.65 (64.22: its tiny rig's lamp never fires), snn_aft 74.50 (78.97, session 13's run).
  lamp_abort_steps: 10          # 0.5 s without a lit green lamp
  lamp_abort_decel: 4.0         # [m/s^2]
  lamp_abort_min_m: 2.0         # [m] the front this close to the line: go on
  lamp_crossover_speed: 4.0     # [m/s]
overtake:
  # Scenario B (a double-parked car on a two-way single-lane road, every town_long route has one) blocked
  # the learned agent for good: it stood 9.3 m behind the car until the 180 s blocked rule (town_long route 0,
  # 161 m of 1124). The expert's manoeuvre from tracks, the plan and GNSS + compass (idvs.control.overtake):
  # after 5 s behind a standing track on the plan, with the oncoming lane clear, no queue beyond it and no
  # junction of the plan within 25 m past it (measured on route 0: past it, 255 m by t = 173 s).
  enabled: true
  # A queue (a car standing ahead of the standing one) is one that moves slower than 2 m/s, not 0.5, and seeing
  # one starts the wait over (OvertakeConfig.queue_*; learned_overtake_queue.yaml, session 25: it ended town_long
  # route 6's block behind a car whose tracked speed wandered 0.5-1.5 m/s). Adopted session 27 with the lamp below.
  queue_speed: 2.0          # [m/s]
  queue_resets_wait: true
lamp_check:
  # the signal lamp's colour peaks in the focus view window (LampCheckConfig's window and margins: per frame they
  # fired at no standing red at noon or dusk in the approach collections, at 21-33 % of standing greens at noon)
  enabled: true
  # ... read in the focus camera's own 96 px render, not the 64 px view the model sees (LampCheckConfig.source;
  # learned_lamp_camera.yaml, session 25): the view area-averages a 1-2 px lamp 19-38 m away into its surround; at
  # town_long's signal lines at noon (`python -m paper_repro.lamp_reach --suite town_long`) the view read a lit green
  # at about half of the green seconds and never at several lines, the render at every green second, neither a
  # false green. A lit green reads 112-151 (G - R) in the render at noon; at dusk a cross street's green lamp (the
  # opposite phase) reads 88-92 at a red (town_long route 3, junction 11), hence the margin of 105, not 90.
  source: camera
  green_margin: 105
