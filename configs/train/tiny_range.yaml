# The traffic-light head trained on the range target (issue 13, session 16): tiny_dagger.yaml's fine-tune (2
# epochs at half the learning rate, from a trained run) with `light_label: range` -- the next signal's state
# within 25 m of its line (the junction head's JUNCTION_RANGE_M, whatever the speed), not only inside the
# oracle's 6 m trigger zone (idvs.data.labels.range_light_label). Needs data collected with light_ahead /
# light_dist (session 15 on):
#   idvs train --model interfuser_dvs_tiny --config tiny_range --data data/breadth_approach \
#       --init-from checkpoints/interfuser_dvs_tiny.safetensors --out runs/s16_dvs_range
# (`light_label: braking`, the braking-distance target, shows a moving car a red light on 59 of the 37 390
# frames of data/breadth_approach, this one on 931: README, "Why the learned agents run red lights".)
extends: tiny_dagger
train:
  light_label: range        # (tiny_dagger.yaml: line)
  light_range_m: 25.0       # [m] idvs.data.labels.JUNCTION_RANGE_M
