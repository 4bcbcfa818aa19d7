# `idvs repro ablation` (issue 15, paper_repro/ablation.py): the paper's "why DVS matters", measured closed loop.
# Each (variant, condition) cell is one `idvs eval` run of `suite` under one lighting condition, or under one
# sensor fault on `fault_condition`'s lighting. Conditions: the four lighting presets of idvs.sim.lighting
# (§4: adverse light -- night, low-sun glare) on the suite's own routes (a lighting_override suite, as
# adverse.yaml does for town_long), and `tunnel`: the suite's recipe on the same seeds with every route through
# a tunnel (dark interior, bright exit; other routes than the suite's own, so that row is not paired).
ablation:
  suite: town_short
  conditions: [noon, dusk, night, glare, tunnel]
  fault_condition: noon
  faults:                          # kind:sensor:onset_s:duration_s[:param] (idvs.sensors.faults; ours)
    - rgb_black:rgb:10:20          # the front camera dead from 10 s to 30 s
    - rgb_frozen:rgb:10:20         # the front camera re-sending its 10 s frame until 30 s
    - dvs_noise:dvs:10:20          # a 20 s burst of 50 Hz / px noise events on the front DVS (NOISE_RATE_HZ)
    - lidar_dropout:lidar:10:20    # every LiDAR point lost for 20 s
  # each finished cell is recorded here (results + manifest, committed) and restored from here by a rerun, so the
  # hours of driving can be spread over sessions and machines; `--records` tabulates what is recorded, drives none
  records: docs/results/ablation
  variants:                        # one column each: an agent, optionally on other weights than its shipped ones
    - {name: without_dvs, agent: interfuser}
    - {name: with_dvs, agent: interfuser_dvs}
  pending:                         # what this config does not measure (the table's last line)
    - "a fair pair: the shipped interfuser is on the tiny rig (no focus camera, no lamp check), interfuser_dvs on
      tiny_focus -- configs/eval/ablation_models.yaml compares models trained by one recipe on one rig"
