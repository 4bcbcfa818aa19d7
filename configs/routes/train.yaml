# Data-collection recipe: routes never coincide with an evaluation route (checked lane by lane against
# the suites listed in exclude_suites). No lighting here: each episode's lighting is collect.lighting_cycle
# in configs/data/collect.yaml (idvs.data.collect refuses a recipe that sets its own).
suite: train
recipe:
  length_m: [300, 1200]
  min_signalised: 1
  scenarios: []
  scenario_cycle: [A, B, C]
  require_tunnel: false
seeds: [3001, 3002, 3003, 3004, 3005, 3006, 3007, 3008, 3009, 3010, 3011, 3012, 3013, 3014, 3015, 3016,
        3017, 3018, 3019, 3020, 3021, 3022, 3023, 3024, 3025, 3026, 3027, 3028, 3029, 3030, 3031, 3032]
exclude_suites: [town_long, town_short]
