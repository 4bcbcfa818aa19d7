# The SNN-AFT's light heads on its own DAgger frames (issue 14, session 31): configs/train/tiny_focus_light_head.yaml's
# stage for the SNN-AFT. The shipped snn_aft_tiny inherited the InterFuserDVS's light heads (trained on that agent's
# DAgger frames, docs/results/focus_light) and then trained one epoch of everything on expert-only frames, where a car
# almost never stands at a green: closed loop it stood 20-25 s at greens with P(red) 0.91-0.97 until the forced
# crossover (town_long, session 30). Here only the light heads train -- the focus-view path (heads.focus_light) and
# the traffic query's light layer (heads.light) -- on the union of the expert data and a DAgger collection driven by
# the shipped snn_aft; everything else is frozen (BatchNorm in eval mode):
#   idvs collect --config configs/data/collect_approach.yaml --rig tiny_focus --out data/dagger_snn --workers 2 \
#       --agent snn_aft
#   idvs data union data/breadth_approach_focus data/dagger_snn --out data/breadth_approach_dagger_snn
#   idvs train --model snn_aft_tiny_focus_light --config tiny_snn_light_head \
#       --data data/breadth_approach_dagger_snn --init-from runs/s29_snn_focus --out runs/s31_snn_light_head
extends: tiny_snn_focus
train:
  lr: 2.0e-3                # (tiny_snn_focus.yaml: 2.5e-4) as tiny_focus_light_head.yaml
  trainable: [heads.focus_light, heads.light]
