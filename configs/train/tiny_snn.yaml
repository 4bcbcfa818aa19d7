# SNN-AFT (issue 14), stage 3 of the recipe: tiny.yaml's optimiser and augmentation, started from the trained
# InterFuserDVS (--init-from: its RGB / LiDAR backbones, tokenizer, decoder and heads, and its DVS ResNet
# into the SEW-ResNet, snn_aft_tiny.yaml snn_init: ann); the AFT is new:
#   idvs train --model snn_aft_tiny --config tiny_snn --data data/breadth \
#       --init-from checkpoints/interfuser_dvs_tiny.safetensors --out runs/s3_snn_aft_tiny
train:
  batch_size: 16          # (paper 32) per-sample cost at 16 is ~85 % of that at 8 on this CPU
  epochs: 2               # (SNN stage; tiny.yaml 6) frame branches, decoder and heads start trained
  lr: 2.5e-4              # (half of §4.2's 5e-4: all but the AFT and the event projection start trained)
  min_lr: 0.0
  warmup_epochs: 0.3      # (10 % of the run, as tiny.yaml)
  weight_decay: 0.01      # §4.2
  betas: [0.9, 0.999]
  eps: 1.0e-8
  no_decay_1d: true
  grad_clip: 0.1          # §4.2
  num_workers: 1          # (paper 4) one loader process beside the trainer on 2 cores
  seed: 0
  amp: auto               # off on CPU (CPU bf16 autocast is slower here)
  log_every: 10           # (paper 50)
  checkpoint_every: 200   # (paper 1000)
  ddp_find_unused: false
  split:
    val_fraction: 0.2     # (paper 0.1) few routes
    val_routes: []
    seed: 0
  augment:
    enabled: true
    flip_p: 0.5
    scale: [1.0, 1.0]       # (paper [0.9, 1.1]) no zoom / rotation: at 600 steps val ADE 4.99 m with them,
                            # 4.04 without (docs/results/ab_loss_aug); flip and colour kept
    rotation_deg: 0.0       # (paper 10)
    brightness: 0.4
    contrast: 0.4
    saturation: 0.4
    polarity_mask_p: 0.2
