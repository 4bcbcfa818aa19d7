# An arm of issue 13 (session 26): the lamp read from the focus camera's own render (learned_lamp_camera.yaml) with
# the two fixes its drives named -- a lamp-started crossover ends before the line once the lamp stops reading green
# (TrafficRuleConfig.lamp_abort_*: session 25's three red lights after lamp releases late in a green) and crosses at
# 4 m/s rather than creeping at the forced crossover's 2 -- and the queue-aware overtake (learned_overtake_queue.yaml:
# session 25 fixed town_long route 6's block with it). No free-space carving (implicated in route 4's block).
# Driven (session 26; docs/results/ab_controller/README.md): town_long DS 86.36 / RC 100 %, 10 of 10 completed, 5 red
# lights, no collision (learned.yaml: 76.65 / 95.3 %); town_short 91.66 / 97.7 % (learned.yaml: 91.14 / 96.0 %).
#   idvs eval --agent interfuser_dvs --suite town_long --workers 2 --agent-config A.yaml
# with A.yaml holding the one line `controller: configs/control/learned_s26.yaml`.
# Adopted in session 27: learned.yaml is this arm (tests/control/test_config.py checks it).
extends: learned_lamp_camera
overtake:
  queue_speed: 2.0        # [m/s]
  queue_resets_wait: true
traffic:
  lamp_abort_steps: 10      # 0.5 s without a lit green lamp (a yellow reads as no colour)
  lamp_abort_decel: 4.0     # [m/s^2]
  lamp_abort_min_m: 2.0     # [m] the front this close to the line: go on
  lamp_crossover_speed: 4.0 # [m/s]
