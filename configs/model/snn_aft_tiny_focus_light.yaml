# SNN-AFT on the tiny_focus rig with the focus-view light path (issue 14, session 29): snn_aft_tiny with the
# shipped InterFuserDVS's sensors and light heads (configs/model/interfuser_dvs_tiny_focus_light.yaml), so
# `--init-from checkpoints/interfuser_dvs_tiny.safetensors` loads its focus camera branch and FocusLightHead too
# and the controller's lamp check reads the focus camera (snn_aft_tiny, on the tiny rig, has neither):
#   idvs collect --config configs/data/collect_approach.yaml --rig tiny_focus --out data/approach_focus --workers 2
#   idvs collect --config configs/data/collect_breadth.yaml --rig tiny_focus --out data/breadth_focus --workers 2 \
#       --seeds $(seq -s, 3001 3032)          # the shipped file's data (session 29): half the breadth seeds
#   idvs data union data/breadth_focus data/approach_focus --out data/breadth_approach_focus
#   idvs train --model snn_aft_tiny_focus_light --config tiny_snn_focus --data data/breadth_approach_focus \
#       --init-from checkpoints/interfuser_dvs_tiny.safetensors --out runs/s29_snn_focus
extends: snn_aft_tiny
model:
  rig: tiny_focus                      # (snn_aft_tiny: tiny) the focus view from its own 96 px / 36 deg camera
  light_focus: 16                      # as interfuser_dvs_tiny_focus_light.yaml
  aft_init: encoder                    # (snn_aft_tiny: scratch) the AFT starts as the run's trained encoder
