# DAgger fine-tuning (issue 13): tiny.yaml, but started from a trained run (--init-from) on the union of
# the expert data and a DAgger collection (configs/data/collect_dagger.yaml), so 2 epochs at half the
# learning rate with a short warm-up:
#   idvs train --model interfuser_dvs --config tiny_dagger --data data/breadth_dagger \
#       --init-from runs/s2_interfuser_dvs_tiny --out runs/s3_interfuser_dvs_dagger
# CPU-sized training (2 cores, the `tiny` rig): the paper's optimiser, schedule shape and augmentation
# (configs/train/paper.yaml, §4.2), a small batch and a short run. Only the marked values differ from paper.yaml.
train:
  batch_size: 16          # (paper 32) per-sample cost at 16 is ~85 % of that at 8 on this CPU
  epochs: 2               # (DAgger fine-tune; tiny.yaml 6) ~15 min per model on 2 cores
  lr: 2.5e-4              # (DAgger fine-tune: half of §4.2's 5e-4, the weights are trained already)
  min_lr: 0.0
  warmup_epochs: 0.1      # (DAgger fine-tune: 5 % of the run)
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
