# learned.yaml + junction traffic as evidence for the traffic rules (idvs.control.safety.junction_scene, ours;
# issue 13, under A/B test -- not yet the learned agents' default). On town_long, 9 red-light infractions of the
# shipped interfuser_dvs came from forced crossovers and from stop signs the model saw at signalised junctions
# (route 3: P(stop sign) at a red light 4 m before the line, the hold over, the car went on red), and 7 of 10
# routes then stood blocked inside a junction (docs/results/closed_loop/town_long_interfuser_dvs_tiny_diagnosis.md).
# Session 14, all ten town_long routes on top of today's learned.yaml: DS 44.53 vs 20.35, RC 69.4 vs 54.8 %, 6 vs 2
# routes completed, 10 vs 18 red lights (docs/results/ab_controller/README.md); the default once the shipped
# town_short records are re-measured with it.
extends: learned
traffic:
  cross_clear_steps: 40        # 2 s with no track crossing the path ahead before a forced crossover / stop-sign go
  green_evidence_steps: 10     # 0.5 s of a car moving with the light (oncoming, or ahead in lane) ends a red hold ...
  green_after_steps: 100       # ... once the car has stood 5 s at it (yellow 3 s + all-red 1.5 s are over)
