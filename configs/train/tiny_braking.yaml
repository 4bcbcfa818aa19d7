# The traffic-light head trained on the braking-distance target (issue 13, session 16): tiny_dagger.yaml's
# fine-tune (2 epochs at half the learning rate, from a trained run) with `light_label: braking` -- the next
# signal's state within 6 m + v^2 / (2 x 2.5 m/s^2) of its line, not only inside the oracle's 6 m trigger zone
# (idvs.data.labels.braking_light_label). Needs data collected with light_ahead / light_dist (session 15 on):
#   idvs train --model interfuser_dvs_tiny --config tiny_braking --data data/breadth_approach \
#       --init-from checkpoints/interfuser_dvs_tiny.safetensors --out runs/s16_dvs_braking
extends: tiny_dagger
train:
  light_label: braking      # (tiny_dagger.yaml: line)
  light_brake_decel: 2.5    # [m/s2] the expert's a_dec (configs/control/expert.yaml)
