# The A/B arm of session 22's controller change (issue 13): learned_session23.yaml (learned.yaml without the lamp
# check) without route keeping round roundabouts the route crosses STRAIGHT -- the learned controller as session 21
# measured it (the shipped interfuser_dvs: town_short DS 80.72, town_long DS 46.68).
extends: learned_session23.yaml
lateral:
  route_roundabouts: false
