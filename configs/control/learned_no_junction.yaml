# The A/B baseline arm of the junction-evidence rules: configs/control/learned.yaml without junction traffic
# as evidence (the learned default before session 15). Reproduces the "before" columns of
# docs/results/ab_controller/README.md (town_long DS 20.35, town_short DS 68.59 for the shipped interfuser_dvs):
#   idvs eval --agent interfuser_dvs --suite town_long --workers 2 --agent-config A.yaml
# with A.yaml holding the one line `controller: configs/control/learned_no_junction.yaml`.
extends: learned_session24
traffic:
  cross_clear_steps: 0
  green_evidence_steps: 0
