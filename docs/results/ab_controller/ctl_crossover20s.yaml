extends: ctl_lane_change_after.yaml
traffic:
  forced_crossover_steps: 410
