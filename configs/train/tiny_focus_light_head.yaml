# Stage 2 of the focus light path (issue 13, session 20): only the light heads train -- the focus-view path
# (heads.focus_light) and the traffic query's light layer (heads.light) -- at 8x the fine-tune's learning rate, on
# the DAgger union, from the run that added the path (runs/s20_dvs_focus_light, configs/train/tiny_focus_dagger.yaml).
# Why: after that run the path had learnt a little red (its red logit +0.31 on held-out standing reds, +-0.67) and
# nothing of green (-0.01 at standing greens), while the query's red logit at a standing green was +1.79 (the
# context: a car stands at a line at red); 2 900 AdamW steps at 2.5e-4 from a zero output layer are few for it.
# Everything else is frozen (BatchNorm in eval mode), so waypoints and density map are those of that run.
#   idvs train --model interfuser_dvs_tiny_focus_light --config tiny_focus_light_head \
#       --data data/breadth_approach_dagger_focus --init-from runs/s20_dvs_focus_light --out runs/s20_dvs_light_head
extends: tiny_focus_dagger
train:
  lr: 2.0e-3                # (tiny_focus_dagger.yaml: 2.5e-4) a fresh head, the rest frozen
  trainable: [heads.focus_light, heads.light]
