# InterFuser without DVS on the same rig as the shipped InterFuserDVS (issue 15's fair "without DVS" column):
# interfuser_dvs_tiny_focus_light less its DVS views -- the tiny_focus rig's own focus camera, the focus-view light
# path, the LiDAR BEV density path. The shipped interfuser_tiny is on the `tiny` rig (its focus view a crop of the
# front camera, so no focus light path and no lamp check): an RGB-vs-DVS comparison against it also compares rigs.
# The ablation recipe trains this from scratch (stage 1) and the DVS variants from it (stage 2): checkpoints/README.md.
extends: interfuser_dvs_tiny_focus_light
model:
  name: interfuser
  dvs_views: []
