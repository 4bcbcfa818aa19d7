# interfuser_dvs_tiny on the tiny_focus rig (configs/sensors/rig_tiny_focus.yaml): the same model, its focus view
# rendered by a 36 deg focus camera instead of cropped from the front (issue 13, session 19).
extends: interfuser_dvs_tiny
model:
  rig: tiny_focus
