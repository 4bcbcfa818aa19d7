# The A/B arm of session 22's controller changes (issue 13): learned.yaml without the forced crossover's own
# junction-traffic gate (8 s with no crosser above 1.5 m/s), at its old 2 m/s, and without route keeping round
# roundabouts -- the learned controller as session 21 measured it (the shipped interfuser_dvs: town_short DS
# 80.72, town_long DS 46.68).
extends: learned
lateral:
  route_roundabouts: false
traffic:
  crossover_clear_steps: null
  crossover_min_speed: null
  forced_crossover_speed: 2.0
