# Stage 1 of the ablation recipe (configs/train/ablation_models.yaml): tiny.yaml from scratch with the range light
# label every shipped focus-rig model was trained on. Only the marked values differ from tiny.yaml.
extends: tiny
train:
  epochs: 3                 # (tiny.yaml: 6) 27 790 frames here vs tiny.yaml's 19 200; the ablation's CPU budget
  warmup_epochs: 0.3        # (tiny.yaml: 0.6 of 6) the same 10 % of the run
  light_label: range        # (tiny.yaml: line) as tiny_range.yaml
  light_range_m: 25.0       # [m] idvs.data.labels.JUNCTION_RANGE_M
