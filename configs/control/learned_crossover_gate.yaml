# The arm of session 22's forced-crossover gate (issue 13; TrafficRuleConfig crossover_*): a forced crossover
# waits for 8 s with no track crossing faster than 1.5 m/s, not the stop-sign release's 2 s / 3 m/s, and crosses at
# 4 m/s, not 2. Open loop (`python -m paper_repro.crossover_gate`, docs/results/crossover_gate: 11 stands, 614
# release moments) it releases into the ego's green with 2.5 s to the line 79 % of the time (the 2 s gate: 41 %,
# a release at random 38 %). Closed loop, session 22, the shipped interfuser_dvs: town_long routes 0-7 DS 57.25 vs
# 55.14 (11 red lights vs 13, 7 of them forced crossovers vs 11; routes 8-9 with route_roundabouts too: 48.5 and
# 58.5), but town_short routes 1, 2 and 3 timed out (the longer waits on 300 m routes). Two failure modes read from
# the flight traces: crossers inside the ego's own green (likely oncoming left-turners, not checked) restart the 8 s and push the
# release to its yellow; at a stop-sign junction the head believes red the priority road never leaves 8 s
# (route 9: 176 s, blocked) -- configs/control/learned_crossover_cap.yaml caps that wait.
extends: learned_session24
traffic:
  crossover_clear_steps: 160
  crossover_min_speed: 1.5     # [m/s]
  forced_crossover_speed: 4.0  # [m/s]
