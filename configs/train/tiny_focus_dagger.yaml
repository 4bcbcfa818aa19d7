# DAgger on the tiny_focus rig (issue 13, session 20): tiny_range.yaml's fine-tune for ONE epoch, started from the
# session-19 fine-tune on tiny_focus data (runs/s19_dvs_focus), on the union of that data and a DAgger collection
# of the signal approaches driven by that fine-tune (it stands through greens: the frames the expert data lacks,
# 17 standing-at-green frames among 848 held-out approach frames within 25 m of a line):
#   idvs collect --config configs/data/collect_approach.yaml --rig tiny_focus --out data/dagger_focus --workers 2 \
#       --agent interfuser_dvs --checkpoint runs/export/interfuser_dvs_tiny.safetensors
#   idvs data union data/breadth_approach_focus data/dagger_focus --out data/breadth_approach_dagger_focus
#   idvs train --model interfuser_dvs_tiny_focus_light --config tiny_focus_dagger \
#       --data data/breadth_approach_dagger_focus --init-from runs/s19_dvs_focus/model.safetensors \
#       --out runs/s20_dvs_focus_light
# (the model with the focus light path, configs/model/interfuser_dvs_tiny_focus_light.yaml; its new layers start
# from scratch, every other tensor from the session-19 run)
extends: tiny_range
train:
  epochs: 1                 # (tiny_range.yaml: 2) the start already had 2 epochs on 37 390 of these frames
