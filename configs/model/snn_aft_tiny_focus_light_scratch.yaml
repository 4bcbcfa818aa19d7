# The ANN->SNN ablation on the focus rig (issue 14, session 29): snn_aft_tiny_focus_light with its SEW-ResNet from
# scratch; every other tensor (frame branches, tokenizer, AFT from the encoder, decoder, heads) still comes from
# --init-from, so the two runs differ only in the SNN's initialisation:
#   idvs train --model snn_aft_tiny_focus_light_scratch --config tiny_snn_focus --data data/breadth_approach_focus \
#       --init-from checkpoints/interfuser_dvs_tiny.safetensors --out runs/s29_snn_focus_scratch
extends: snn_aft_tiny_focus_light
model:
  snn_init: scratch
