# The ANN->SNN ablation (issue 14): snn_aft_tiny with its SEW-ResNet from scratch; every other tensor still
# comes from --init-from (the interfuser_dvs run's frame branches, tokenizer, decoder and heads), so the two
# runs differ only in the SNN's initialisation:
#   idvs train --model snn_aft_tiny_scratch --config tiny_snn --data data/breadth \
#       --init-from checkpoints/interfuser_dvs_tiny.safetensors --out runs/s3_snn_aft_tiny_scratch
extends: snn_aft_tiny
model:
  snn_init: scratch
