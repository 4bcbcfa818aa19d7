# DAgger collection (issue 13): the shipped interfuser_dvs drives the training routes in 3 s segments, the
# expert drives a segment with probability 0.3 (beta) and labels every frame from the state reached.
#   idvs collect --config configs/data/collect_dagger.yaml --out data/dagger --workers 2 --seeds $(seq -s, 3001 3064)
#   idvs data union data/breadth data/dagger --out data/breadth_dagger
# Everything else as collect_breadth.yaml (the union needs the same rig, keys and save rate), one episode
# per route (a traffic seed and lighting preset of the breadth set's first episode) and no steering noise:
# the learner's own errors are the disturbance.
collect:
  recipe: train
  rig: tiny
  save_every: 4
  event_window_steps: 2
  frames_per_part: 500
  max_frames_per_route: 150
  episodes_per_route: 1
  lighting_cycle: [noon, dusk, night, glare]
  traffic_seed_stride: 1000
  compress: false
  noise:
    enabled: false
  driver:
    agent: interfuser_dvs
    checkpoint: null          # the shipped checkpoints/interfuser_dvs_tiny.safetensors
    expert_share: 0.3         # DAgger beta (ours)
    segment_s: 3.0            # [s] (ours)
