# learned.yaml + the plan's path when the waypoints' is blocked (LateralConfig.plan_path, ours; issue 13, under
# A/B test -- not yet the learned agents' default). town_short route 1 of the shipped interfuser_dvs stood 169 s
# (blocked) at a kerbside parked car whose box clipped the corridor of waypoints drifting right, while the lane
# centre passed it.
extends: learned
lateral:
  plan_path: true
