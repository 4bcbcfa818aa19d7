# An arm of issue 13 (session 22, not yet driven): the crossover gate (learned_crossover_gate.yaml) given up 35 s
# past the crossover's count (traffic.crossover_gate_max_steps), for the stop-sign release's 2 s gap acceptance:
# town_long route 9 stood 176 s (blocked) at a stop-sign junction the light head believes red, the priority road's
# crossers 1-5 s apart. A signal's cycle is 37 s, so at a signalised line the gate has had a full cycle by then.
extends: learned_crossover_gate.yaml
traffic:
  crossover_gate_max_steps: 700
