# Short routes (150-400 m) for quick checks; route k holds scenario A, B, C in turn.
suite: town_short
recipe:
  length_m: [150, 400]
  min_signalised: 0
  scenarios: []
  scenario_cycle: [A, B, C]
  require_tunnel: false
  lighting: [noon]
  start_margin_m: 40.0
seeds: [2001, 2002, 2003, 2004, 2005, 2006]
