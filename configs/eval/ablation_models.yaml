# `idvs repro ablation --config configs/eval/ablation_models.yaml` (issue 15): "why DVS matters" on models that
# differ only where named -- trained by one recipe on one dataset and rig (configs/train/ablation_models.yaml,
# `idvs repro models`; the files in checkpoints/ablation/ are its exports, checkpoints/README.md). The rows and
# faults are those of ablation.yaml.
ablation:
  suite: town_short
  conditions: [noon, dusk, night, glare, tunnel]
  fault_condition: noon
  faults:                          # as configs/eval/ablation.yaml
    - rgb_black:rgb:10:20
    - rgb_frozen:rgb:10:20
    - dvs_noise:dvs:10:20
    - lidar_dropout:lidar:10:20
  # each finished cell is recorded here (results + manifest, committed) and restored from here by a rerun, so the
  # hours of driving can be spread over sessions and machines; `--records` tabulates what is recorded, drives none
  records: docs/results/ablation_models
  variants:
    - {name: without_dvs, agent: interfuser, checkpoint: checkpoints/ablation/without_dvs.safetensors}
    - {name: with_dvs, agent: interfuser_dvs, checkpoint: checkpoints/ablation/with_dvs.safetensors}
    - {name: dvs_scratch, agent: interfuser_dvs, checkpoint: checkpoints/ablation/dvs_scratch.safetensors,
       rows: [noon, dusk, night, glare, tunnel]}
    # camera-only (no LiDAR in the model or the controller): the DVS's share of perception undiluted
    - {name: rgb, agent: interfuser, checkpoint: checkpoints/ablation/rgb.safetensors,
       rows: [noon, dusk, night, glare, tunnel, rgb_black, rgb_frozen]}
    - {name: rgb_dvs, agent: interfuser_dvs, checkpoint: checkpoints/ablation/rgb_dvs.safetensors,
       rows: [noon, dusk, night, glare, tunnel, rgb_black, rgb_frozen, dvs_noise]}
  pairs:                           # the difference columns: a's DS minus b's
    - [with_dvs, without_dvs]
    - [with_dvs, dvs_scratch]
    - [rgb_dvs, rgb]
