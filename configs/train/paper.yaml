# Training protocol of the paper (idvs.train.config.TrainConfig; values equal the dataclass defaults,
# tests/train/test_config.py checks that). Sources: §4.2 "Training Parameters" / "Data Augmentation";
# "timm" = InterFuser's timm train.py defaults; "ours" where both are silent.
train:
  batch_size: 32          # global, summed over the DDP processes, §4.2 (32 over 4 A100s)
  epochs: 50              # §4.2
  lr: 5.0e-4              # peak, §4.2
  min_lr: 0.0             # cosine floor (ours)
  warmup_epochs: 5.0      # linear warm-up (per step), §4.2
  weight_decay: 0.01      # AdamW, §4.2
  betas: [0.9, 0.999]     # AdamW (timm)
  eps: 1.0e-8             # AdamW (timm)
  no_decay_1d: true       # no weight decay on biases / norm scales (timm filter_bias_and_bn)
  grad_clip: 0.1          # global L2 gradient norm, §4.2
  num_workers: 4          # per DDP process (ours)
  seed: 0
  amp: auto               # bf16 autocast: auto (CUDA with bf16 only) | on | off
  log_every: 50           # [steps] (ours)
  checkpoint_every: 1000  # [steps], plus every epoch end and the end (ours)
  ddp_find_unused: false
  split:                  # validation = whole held-out routes, never a frame split (ours)
    val_fraction: 0.1
    val_routes: []        # explicit route ids override val_fraction
    seed: 0
  augment:
    enabled: true
    flip_p: 0.5           # §4.2
    scale: [0.9, 1.1]     # camera zoom, §4.2
    rotation_deg: 10.0    # ego-yaw perturbation, §4.2
    brightness: 0.4       # colour jitter on RGB, §4.2 (strengths: timm --color-jitter 0.4)
    contrast: 0.4
    saturation: 0.4
    polarity_mask_p: 0.2  # DVS polarity-channel dropping, §4.2 (p ours)
