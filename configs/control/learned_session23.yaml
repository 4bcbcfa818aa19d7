# The A/B arm of session 24's adoption (issue 13): learned.yaml without the signal lamp read by its colour -- the
# learned controller as session 23 measured it before its lamp arm (the shipped interfuser_dvs: town_short DS
# 80.72, town_long DS 58.83; docs/results/closed_loop/town_long_interfuser_dvs_tiny.json).
extends: learned_session24
lamp_check:
  enabled: false
traffic:
  lamp_green_steps: 0
