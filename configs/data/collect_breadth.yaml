# The issue-12 training dataset: breadth over depth. 64 train routes (the recipe's 32 seeds and 32 more), two lighting presets
# and traffic seeds per route, 5 Hz, at most 150 frames (30 s) per episode, instead of 10 Hz frames of
# the first 14 routes (neighbouring frames 0.1 s apart are near copies). Regenerate with:
#   idvs collect --config configs/data/collect_breadth.yaml --out data/breadth --workers 2 --seeds $(seq -s, 3001 3064)
# Only the marked values differ from collect.yaml.
collect:
  recipe: train
  rig: tiny
  save_every: 4               # [steps] 5 Hz (collect.yaml: 10 Hz)
  event_window_steps: 2       # [steps] each frame's DVS events: the reads of the last 2 steps (0.1 s)
  frames_per_part: 500
  max_frames_per_route: 150   # 30 s of driving per episode (collect.yaml: 3000)
  episodes_per_route: 2       # two lighting presets / traffic seeds per route (collect.yaml: 1)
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
