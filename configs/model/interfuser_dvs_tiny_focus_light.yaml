# interfuser_dvs_tiny_focus plus the focus-view light path (heads.FocusLightHead, issue 13, session 20): a small
# full-resolution conv net on the 64 px focus view whose global max is added to the traffic query's light logits
# (its output layer starts at zero: the model starts as interfuser_dvs_tiny_focus, every tensor of which loads).
extends: interfuser_dvs_tiny_focus
model:
  light_focus: 16                      # channels (ours): conv 3->16, 16->16 at 64 px, 16->32 at 32 px
