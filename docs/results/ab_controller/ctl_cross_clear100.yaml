extends: ctl_lane_change_after.yaml
traffic:
  cross_clear_steps: 100
