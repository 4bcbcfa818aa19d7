# The DVS branch from scratch (issue 15's "DVS initialised from RGB vs from scratch"): interfuser_dvs_tiny_focus_light
# with dvs_init scratch -- the DVS ResNet keeps its random initialisation instead of taking the RGB backbone's
# weights (§3.7 Cross-Modal Transfer Initialization). With --init-from a stage-1 interfuser_tiny_focus_light run every
# other tensor loads from it, so the two stage-2 runs differ only in where the DVS branch starts.
extends: interfuser_dvs_tiny_focus_light
model:
  dvs_init: scratch
