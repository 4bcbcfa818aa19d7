extends: learned
lateral:
  route_lane_change_after_m: 10.0
