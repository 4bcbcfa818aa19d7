# Held-out signal approaches (issue 13, session 16): the recipe of approach.yaml (150-350 m, at least one
# signalised junction ~100 m from the start, no scenarios) on seeds no collection uses, never the same lane
# sequence as a route of approach / train / town_long / town_short. A quick closed-loop check of the
# traffic-light head and the red-light rule -- red-light infractions per route, time standing at a green:
#   idvs eval --agent interfuser_dvs --suite signals --workers 2
suite: signals
recipe:
  length_m: [150, 350]
  min_signalised: 1
  scenarios: []
  scenario_cycle: []
  require_tunnel: false
seeds: [6001, 6002, 6003, 6004, 6005, 6006, 6007, 6008, 6009, 6010, 6011, 6012]
exclude_suites: [approach, train, town_long, town_short]
