# The A/B arm of session 27's adoption (issue 13): learned.yaml as sessions 24-26 drove it -- the lamp read in the
# 64 px focus view at margin 90, the overtake's queue at 0.5 m/s, no lamp abort -- the shipped interfuser_dvs:
# town_long DS 76.65 / RC 95.3 %, town_short 91.14 / 96.0 % (docs/results/ab_controller/town_long_lamp.json,
# docs/results/town_short_shipped.json before session 27). The arms written against that learned.yaml extend this.
extends: learned
lamp_check:
  source: view
  green_margin: 90
overtake:
  queue_speed: 0.5
  queue_resets_wait: false
traffic:
  lamp_abort_steps: 0
  lamp_crossover_speed: null
