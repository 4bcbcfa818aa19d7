# snn_aft_tiny_focus_light whose light loss weighs standing greens as much as standing reds (issue 14, session 31;
# LossConfig.light_standing_class_weight, as configs/model/interfuser_dvs_tiny_focus_light_balanced.yaml): within
# 25 m of a line the SNN-AFT's DAgger union (data/breadth_approach_dagger_snn: data/breadth_approach_focus +
# data/dagger_snn, `python -m paper_repro.light_labels ... --label range`) has 9 183 standing red / yellow frames
# and 1 926 standing green ones (4.77:1). The light heads trained on it without the weights (session 31,
# runs/s31_snn_light_head) learnt the prior: standing => red (held-out DAgger frames, standing green P(R+Y) > 0.7
# 38 % -> 62 %) and closed loop the car stood twice as long at lights (town_short red_light hold 237.6 s vs 119.5 s).
# Same architecture as snn_aft_tiny_focus_light: every tensor of runs/s29_snn_focus loads.
#   idvs train --model snn_aft_tiny_focus_light_balanced --config tiny_snn_light_head \
#       --data data/breadth_approach_dagger_snn --init-from runs/s29_snn_focus --out runs/s31_snn_light_bal
extends: snn_aft_tiny_focus_light
loss:
  light_standing_class_weight: [1.0, 1.0, 4.77, 1.0]   # red, yellow, green, none (ours, the 4.77:1 above)
  light_standing_speed: 0.5                            # [m/s]
