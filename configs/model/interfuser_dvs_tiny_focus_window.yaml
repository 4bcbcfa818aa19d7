# interfuser_dvs_tiny_focus_only_balanced whose focus light path reads only the part of the focus view where a
# signal head seen from the line falls, with the window's mean features beside their max (issue 13, session 23).
# Why: over the whole view the path's global max cannot tell a lit red lamp from a red tail light, stop-sign
# plate or car body, so its P(red + yellow) told a standing red from a standing green no better than AUC 0.61
# (the shipped file's: 0.48) on the learner's held-out frames; a hand colour feature (max of R - max(G, B) minus
# max of G - R) over the window below separates them fully at noon and night (AUC 1.0 on those frames), over the
# whole view 0.67 at noon. At dusk and in glare the colour alone fails (the lamp clips to white), hence the mean.
# The window (rows 8-32, columns 32-64 of the 64 px / 36 deg view, focal 98.5 px): every signal head of the town
# seen from 1 to 16 m behind its line is at elevation 4.1-8.0 deg and 5.0-16.7 deg right of the lane
# (docs/results/focus_camera/README.md, paper_repro/focus_geometry.py), its lamps +-0.33 m about the head's
# centre (+-1.0 deg at 19 m) -- rows 16-27, columns 41-62 -- plus ~5 px for the car's yaw in its lane.
# The body's convolutions load from runs/s20_dvs_focus_light (stage 1); the output layer, twice as wide, starts at zero.
#   idvs train --model interfuser_dvs_tiny_focus_window --config tiny_focus_light_only \
#       --data data/breadth_approach_dagger_focus --init-from runs/s20_dvs_focus_light --out runs/s23_dvs_focus_window
# Measured open loop (session 23, same frames): AUC standing 0.44 (noon 0.20, night 1.00), standing red > 0.7 17 %:
# worse than the whole view. Not driven.
extends: interfuser_dvs_tiny_focus_only_balanced
model:
  light_focus_window: [8, 32, 32, 64]   # row0, row1, col0, col1 of the 64 px focus view (above)
  light_focus_pool: max_mean
