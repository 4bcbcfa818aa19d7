# An arm of issue 13 (session 28): learned.yaml whose route law keeps its weight before a junction when the
# waypoints leave the reference (LateralConfig.route_intent_junction_m): within 30 m of the plan's next junction
# node (the perception overtake's own range, route_overtake_range_m) no overtake the model means is read from
# them. Seed 7001 route 0 (session 27, ControllerDebug.route_gate): the route's lane bent left into a roundabout's
# entry where cars queued, the learned waypoints stayed straight, the intent gate dropped the route law 0.9-1.5 m
# off the lane and the ego hit the kerb twice (layout collisions, route DS 28.8).
extends: learned
lateral:
  route_intent_junction_m: 30.0
