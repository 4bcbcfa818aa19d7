# The models of issue 15's ablation, trained by one recipe on one dataset (paper_repro/ablation_models.py;
# `idvs repro models --data data/breadth_approach_focus`). The shipped checkpoints each have their own lineage
# (checkpoints/README.md: the shipped InterFuserDVS had six stages, DAgger data among them; the shipped InterFuser
# is on another rig), so comparing them mixes the DVS with everything else; these differ only where named:
#   stage 1 (from scratch, §4.2's two-stage recipe): an RGB model with LiDAR and one without (camera-only);
#   stage 2 (from its stage-1 run): the same model again (`without_dvs`, `rgb`: the DVS variants' extra epochs
#   given to the model without DVS too), + DVS initialised from the RGB backbone (§3.7 Cross-Modal Transfer
#   Initialization), + DVS from scratch, and the camera-only + DVS.
# All on the tiny_focus rig (the shipped InterFuserDVS's: the focus camera, the focus-view light path, the lamp
# check). Each stage is a run directory OUT/<name> (resumable); `init_from` names an earlier stage.
ablation_models:
  stages:
    - {name: rgb_lidar_s1, model: interfuser_tiny_focus_light, config: ablation_stage1}
    - {name: rgb_s1, model: rgb_tiny_focus_light, config: ablation_stage1}
    - {name: without_dvs, model: interfuser_tiny_focus_light, config: ablation_stage2, init_from: rgb_lidar_s1}
    - {name: with_dvs, model: interfuser_dvs_tiny_focus_light, config: ablation_stage2, init_from: rgb_lidar_s1}
    - {name: dvs_scratch, model: interfuser_dvs_tiny_focus_light_scratch, config: ablation_stage2,
       init_from: rgb_lidar_s1}
    - {name: rgb, model: rgb_tiny_focus_light, config: ablation_stage2, init_from: rgb_s1}
    - {name: rgb_dvs, model: rgb_dvs_tiny_focus_light, config: ablation_stage2, init_from: rgb_s1}
