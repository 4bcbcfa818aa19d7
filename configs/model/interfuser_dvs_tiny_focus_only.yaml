# interfuser_dvs_tiny_focus_light with the light state from the focus path alone (light_query: false): the traffic
# query, which sees the whole scene, gives no light logits (issue 13, session 20: after the path's two stages the
# query still put +2.04 on red at a standing green -- "a car stands at a line" is red in 82 % of the standing frames).
extends: interfuser_dvs_tiny_focus_light
model:
  light_query: false
