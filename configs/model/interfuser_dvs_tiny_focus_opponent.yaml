# interfuser_dvs_tiny_focus_window whose light path also reads two colour-opponent channels of the focus view,
# R - max(G, B) and G - R (issue 13, session 23; heads.FocusLightHead). Why: windowed, the path trained one epoch
# from stage 1's body told a standing red from a standing green worse than over the whole view (AUC of P(R+Y)
# 0.44 vs 0.60 on the learner's held-out frames; at noon 0.20), while the hand colour feature over the same window
# separates them fully at noon and night (1.00): the lamp is in the pixels, the filters do not find it. Its first
# convolution takes 5 channels, so the path starts from scratch (the output layer at zero).
#   idvs train --model interfuser_dvs_tiny_focus_opponent --config tiny_focus_light_only \
#       --data data/breadth_approach_dagger_focus --init-from runs/s20_dvs_focus_light --out runs/s23_dvs_focus_opponent
# Measured open loop (session 23, same frames): AUC standing 0.54 (noon 0.75, dusk 0.20, night 1.00, glare 0.40),
# standing red > 0.7 25 %, standing green 6 %: the colour helps at noon, the heads still miss what the hand
# feature reads. Not driven.
extends: interfuser_dvs_tiny_focus_window
model:
  light_focus_opponent: true
