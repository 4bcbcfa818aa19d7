# Stage 2 for the focus path alone (configs/model/interfuser_dvs_tiny_focus_only.yaml): only heads.focus_light
# trains, from stage 1's path (runs/s20_dvs_focus_light; the query's light layer is not in this model), the rest
# frozen (issue 13, session 20):
#   idvs train --model interfuser_dvs_tiny_focus_only --config tiny_focus_light_only \
#       --data data/breadth_approach_dagger_focus --init-from runs/s20_dvs_focus_light --out runs/s20_dvs_light_only
extends: tiny_focus_light_head
train:
  trainable: [heads.focus_light]
