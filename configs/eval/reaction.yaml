# Scenario C's reaction watch (idvs.eval.reaction.ReactionConfig). "Visible" uses the thresholds of
# configs/eval/visibility.yaml (max_range_m, min_pixels, occluder_margin_m).
rig: tiny                 # ours: the reference cameras for agents without a rig (the expert): the learned agents'
detect_radius_m: 2.0      # ours: a track within 2 m of her true position is a detection (density grid ~1 m cells
                          #   plus the tracker's lag at 1.6 m/s walking speed)
pass_margin_m: 10.0       # ours: stop watching once the ego's route progress is 10 m past her
cast_margin_m: 3.0        # ours: cast the id buffer once she is within max_range_m + 3 m of the ego centre
                          #   (the cameras sit 1.3 m ahead of it)
