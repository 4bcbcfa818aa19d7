# The "depth" side of issue 12's breadth-vs-depth measurement (benchmarks/breadth_vs_depth.py): few routes at
# 10 Hz, the frame count of a 32-route breadth subset. 8 train routes (seeds 3001-3003, 3005-3009: none is a
# validation route of the breadth split), two lighting presets / traffic seeds per route, 10 Hz, 300 frames
# (30 s, as a breadth episode) per episode = 4800 frames. Regenerate with:
#   idvs collect --config configs/data/collect_depth.yaml --out data/depth --workers 2 \
#     --seeds 3001,3002,3003,3005,3006,3007,3008,3009
# Only the marked values differ from collect_breadth.yaml.
collect:
  recipe: train
  rig: tiny
  save_every: 2               # [steps] 10 Hz (collect_breadth.yaml: 5 Hz)
  event_window_steps: 2
  frames_per_part: 500
  max_frames_per_route: 300   # 30 s of driving per episode at 10 Hz (collect_breadth.yaml: 150 at 5 Hz)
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
