# interfuser_dvs_tiny_focus_light whose light loss weighs standing greens as much as standing reds (issue 13,
# session 21; LossConfig.light_standing_class_weight): within 25 m of a line the DAgger union
# (data/breadth_approach_dagger_focus) has 10 656 standing red / yellow frames and 2 290 standing green ones (4.65:1),
# and after the path's two stages the traffic query still put +2.04 on red at a standing green. Same architecture
# as interfuser_dvs_tiny_focus_light: every tensor of runs/s20_dvs_focus_light loads.
#   idvs train --model interfuser_dvs_tiny_focus_light_balanced --config tiny_focus_light_head \
#       --data data/breadth_approach_dagger_focus --init-from runs/s20_dvs_focus_light --out runs/s21_dvs_light_bal
# Measured open loop (session 21, docs/results/focus_light/README.md): it trades reds for greens -- on the expert's
# held-out frames standing green P(R+Y) > 0.7 20 % -> 4 %, standing red 61 % -> 51 %, moving red 25 % -> 15 %; on
# the learner's, standing green 62 % -> 56 % (the query still +1.67 on red there). Not driven closed loop.
extends: interfuser_dvs_tiny_focus_light
loss:
  light_standing_class_weight: [1.0, 1.0, 4.65, 1.0]   # red, yellow, green, none (ours, the 4.65:1 above)
  light_standing_speed: 0.5                            # [m/s]
