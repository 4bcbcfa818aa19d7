# interfuser_dvs_tiny_focus_only (the light state from the focus path alone: the traffic query gives no light
# logits) with the light loss of interfuser_dvs_tiny_focus_light_balanced (standing greens weighed as standing reds)
# -- issue 13, session 23: the two remedies session 21 named for "a car stands at a line, so red", together. Same
# tensors as interfuser_dvs_tiny_focus_light less the query's light layer: runs/s20_dvs_focus_light loads.
#   idvs train --model interfuser_dvs_tiny_focus_only_balanced --config tiny_focus_light_only \
#       --data data/breadth_approach_dagger_focus --init-from runs/s20_dvs_focus_light --out runs/s23_dvs_focus_only_bal
# Measured open loop (session 23; docs/results/focus_light/light_head_s23_dagger_val.json, the learner's held-out
# frames): standing green P(R+Y) > 0.7 8 % (shipped 63 %), but standing red 37 % (shipped 68 %); AUC of P(R+Y), red vs
# green, standing 0.60 (shipped 0.48; noon 0.66, dusk 0.48, night 1.00, glare 0.24). Not driven closed loop.
extends: interfuser_dvs_tiny_focus_only
loss:
  light_standing_class_weight: [1.0, 1.0, 4.65, 1.0]   # red, yellow, green, none (ours; session 21's 4.65:1)
  light_standing_speed: 0.5                            # [m/s]
