# Data-collection recipe for the traffic-light head (issue 13, session 15): short routes (150-350 m) with at
# least one signalised junction, so every episode of configs/data/collect_approach.yaml holds an approach to
# a signal from the route's start to past its line. The breadth collection keeps the first 30 s of 64 long
# routes and so saw a car moving towards a red light in 1 of 1950 held-out frames (docs/results/light_head_val.md).
# No scenarios (the breadth data has them). Lighting comes from collect.lighting_cycle, as for train.yaml.
suite: approach
recipe:
  length_m: [150, 350]
  min_signalised: 1
  scenarios: []
  scenario_cycle: []
  require_tunnel: false
seeds: [5001, 5002, 5003, 5004, 5005, 5006, 5007, 5008, 5009, 5010, 5011, 5012, 5013, 5014, 5015, 5016,
        5017, 5018, 5019, 5020, 5021, 5022, 5023, 5024, 5025, 5026, 5027, 5028, 5029, 5030, 5031, 5032]
exclude_suites: [town_long, town_short]
