# An arm of issue 13 (session 25): both of session 24's built-but-undriven fixes together -- free-space carving of
# the density map's vehicle boxes (learned_carve.yaml: town_long route 4's phantom box on the tunnel wall) and the
# queue-aware overtake wait (learned_overtake_queue.yaml: town_long route 6's overtake behind a standing queue).
#   idvs eval --agent interfuser_dvs --suite town_long --workers 2 --agent-config A.yaml
# with A.yaml holding the one line `controller: configs/control/learned_carve_queue.yaml`.
extends: learned_carve
overtake:
  queue_speed: 2.0        # [m/s]
  queue_resets_wait: true
