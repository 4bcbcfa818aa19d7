# CARLA Leaderboard 1.0 scoring constants, read by idvs.eval.scoring.load_scoring_config.
# Source: carla-simulator/leaderboard (Leaderboard 1.0), leaderboard/utils/statistics_manager.py:
#   PENALTY_COLLISION_PEDESTRIAN = 0.50, PENALTY_COLLISION_VEHICLE = 0.60,
#   PENALTY_COLLISION_STATIC = 0.65, PENALTY_TRAFFIC_LIGHT = 0.70, PENALTY_STOP = 0.80.
# Route deviation, route timeout and vehicle blocked carry no penalty in 1.0: they end the route.
# The defaults of idvs.eval.scoring.ScoringConfig are identical; a test checks they agree.
penalties:
  collision_pedestrian: 0.50  # PENALTY_COLLISION_PEDESTRIAN
  collision_vehicle: 0.60     # PENALTY_COLLISION_VEHICLE
  collision_layout: 0.65      # PENALTY_COLLISION_STATIC
  red_light: 0.70             # PENALTY_TRAFFIC_LIGHT
  stop_sign: 0.80             # PENALTY_STOP
# [km] floor of the per-km denominator: max(score_route / 100 * route_length / 1000, 0.001)
# in StatisticsManager.compute_global_statistics.
min_route_km: 0.001

# Reference only: the paper's Table 2 (InterFuserDVS, CARLA Town05 Long). NOT our benchmark;
# idvs.eval.table prints it in its own column labelled with this benchmark name.
paper_table2:
  label: "paper: CARLA Town05 Long"
  DS: 77.200   # Driving Score
  RC: 100.000  # [%] Route Completion
  IS: 0.772    # Infraction Score
  per_km:      # [1/km]
    collision_pedestrian: 0.008
    collision_vehicle: 0.036
    collision_layout: 0.0
    red_light: 0.010
    stop_sign: 0.0
    route_deviation: 0.0
    route_timeout: 0.0
    vehicle_blocked: 0.0

# Reference only: the paper's Table 1 (tab:comparison, §4 "Quantitative Analysis": "Performance comparison on
# the public CARLA leaderboard"), its seven published rows in its order. "-" in the paper = null here.
# NOT our benchmark; `idvs repro table1` prints them above our measured rows (paper_repro/table1.py).
paper_table1:
  label: "paper: CARLA leaderboard"
  rows:
    - {rank: 1, method: "M2DA", DS: 85.34, RC: null, IS: null}
    - {rank: 2, method: "ReasonNet", DS: 79.95, RC: 89.89, IS: 0.89}
    - {rank: 3, method: "InterFuserDVS (paper)", DS: 77.20, RC: 100.00, IS: 0.77}
    - {rank: 4, method: "InterFuser", DS: 76.18, RC: 88.23, IS: 0.84}
    - {rank: 5, method: "TCP", DS: 75.14, RC: 85.63, IS: 0.87}
    - {rank: 6, method: "LAV", DS: 61.85, RC: 94.46, IS: 0.64}
    - {rank: 7, method: "TransFuser", DS: 61.18, RC: 86.69, IS: 0.71}
