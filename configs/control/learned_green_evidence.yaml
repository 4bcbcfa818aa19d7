# The A/B arm of session 16 (docs/results/light_label): learned.yaml with the green-evidence release of
# session 15 -- a red hold ends after 0.5 s of a car moving with the light once the car has stood 5 s -- which
# the light head trained on the 6 m label needed (it believed red at a green line) and the range-target one
# does not. Use: `idvs eval ... --agent-config A.yaml`, A.yaml holding
# `controller: configs/control/learned_green_evidence.yaml`.
extends: learned_session24
traffic:
  green_evidence_steps: 10     # [steps] 0.5 s at 20 Hz
