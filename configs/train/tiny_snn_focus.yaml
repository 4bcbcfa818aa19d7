# SNN-AFT on the tiny_focus rig (issue 14, session 29): tiny_snn.yaml's stage for ONE epoch on the focus rig's
# breadth + approach union (27 790 frames), with the light head on the range target the shipped InterFuserDVS
# was fine-tuned on (tiny_range.yaml); the start (--init-from the shipped interfuser_dvs_tiny) has every tensor
# but the AFT trained:
#   idvs train --model snn_aft_tiny_focus_light --config tiny_snn_focus --data data/breadth_approach_focus \
#       --init-from checkpoints/interfuser_dvs_tiny.safetensors --out runs/s29_snn_focus
extends: tiny_snn
train:
  epochs: 1                 # (tiny_snn.yaml: 2) 18.3 min at 20.1 samples/s on 2 cores (session 29)
  light_label: range        # (tiny_snn.yaml: line) as tiny_range.yaml
  light_range_m: 25.0       # [m] idvs.data.labels.JUNCTION_RANGE_M
