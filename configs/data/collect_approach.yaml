# Signal approaches for the traffic-light head (issue 13, session 15): the 32 short routes of
# configs/routes/approach.yaml, each with a signalised junction, two lighting presets / traffic seeds per route,
# 5 Hz, whole routes (at most 300 frames = 60 s per episode). Joined with the breadth data by `idvs data union`:
#   idvs collect --config configs/data/collect_approach.yaml --out data/approach --workers 2
#   idvs data union data/breadth data/approach --out data/breadth_approach
# Only the marked values differ from collect_breadth.yaml.
collect:
  recipe: approach            # (collect_breadth.yaml: train)
  rig: tiny
  save_every: 4               # [steps] 5 Hz
  event_window_steps: 2
  frames_per_part: 500
  max_frames_per_route: 300   # 60 s (collect_breadth.yaml: 150 = 30 s): a 310 m route with two red stops fits
  episodes_per_route: 2
  lighting_cycle: [noon, dusk, night, glare]
  traffic_seed_stride: 1000
  compress: false
  noise:
    enabled: true
    interval_s: [6.0, 14.0]
    duration_s: 1.0
    steer_min: 0.15
    steer_max: 0.35
    min_speed: 2.0
