# Data collection (idvs.data.collect.CollectConfig, run by idvs.eval.collect_runner) and the Dataset's input normalisation
# (idvs.data.dataset.NormConfig: the one place the model inputs are normalised; agents import it too).
collect:
  recipe: train               # a collection recipe suite (configs/routes/train.yaml): never an evaluation route
  rig: tiny                   # configs/sensors/rig_<name>.yaml
  save_every: 2               # [steps] 20 Hz / 2 = 10 Hz saved frames
  event_window_steps: 2       # [steps] each frame's DVS events: the reads of the last 2 steps (0.1 s)
  frames_per_part: 500        # shard files hold at most this many frames (one route = one or more parts)
  max_frames_per_route: 3000  # an episode stops after this many saved frames (status "frame cap")
  episodes_per_route: 1       # > 1: the same route again with the next lighting preset and traffic seed
  lighting_cycle: [noon, dusk, night, glare]   # the only lighting of an episode: route k's episode e gets [(k E + e) % len]
  traffic_seed_stride: 1000   # traffic seed of episode e = route seed * stride + e
  compress: false             # true: each shard array a deflated .npz (smaller files; no memory-mapping)
  noise:                      # steering disturbances for recovery data (labels stay the expert's)
    enabled: true
    interval_s: [6.0, 14.0]   # [s] gap between disturbances, uniform
    duration_s: 1.0           # [s]
    steer_min: 0.15           # peak |steer offset|, half-sine shaped
    steer_max: 0.35
    min_speed: 2.0            # [m/s]
dataset:
  rgb_mean: [0.485, 0.456, 0.406]   # ImageNet (InterFuser's timm backbones): x = (rgb / 255 - mean) / std
  rgb_std: [0.229, 0.224, 0.225]
  event_clip: 4.0                   # [events] DVS frames: clip(count, 0, m) / m (fixed scale)
