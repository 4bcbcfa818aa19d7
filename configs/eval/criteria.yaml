# Route criteria (idvs.eval.infractions.CriteriaConfig), after Leaderboard 1.0 / scenario_runner.
min_area_of_collision_m: 3.0   # CollisionTest.MIN_AREA_OF_COLLISION
max_area_of_collision_m: 5.0   # CollisionTest.MAX_AREA_OF_COLLISION
max_id_time_s: 5.0             # CollisionTest.MAX_ID_TIME
route_deviation_m: 30.0        # > 30 m off the route ends it (issue 2)
blocked_s: 180.0               # no progress for 180 s simulated ends the route (issue 2)
seconds_per_meter: 0.8         # ours (Leaderboard 1.0 used 0.4; our town has a signal every 160 m)
min_timeout_s: 60.0            # ours: a floor for short routes
stop_speed_mps: 0.1            # RunningStopTest.SPEED_THRESHOLD
stop_zone_m: 6.0               # ours: the stop zone before a stop line
end_reached_m: 5.0             # within this of the route end = completed
route_track_m: 6.0             # progress only counts this close to the route
