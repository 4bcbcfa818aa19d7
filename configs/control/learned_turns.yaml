# learned.yaml + route keeping through junction turns (LateralConfig.route_turns, ours; issue 13, under A/B
# test -- not yet the learned agents' default). 7 of 10 town_long routes of the shipped interfuser_dvs end
# blocked inside a junction after its waypoints cut the turn (route 3: 4 m right of its lane, 25 deg off the
# plan); the plan's arcs follow the true connectors to 0.2 m median (docs/results/ab_controller/README.md).
extends: learned
lateral:
  route_turns: true
