# Stage 2 of the ablation recipe (configs/train/ablation_models.yaml): tiny_range.yaml (2 epochs at lr 2.5e-4, the
# shipped InterFuserDVS's fine-tuning recipe) from a stage-1 run, the same for the variants with and without DVS.
extends: tiny_range
