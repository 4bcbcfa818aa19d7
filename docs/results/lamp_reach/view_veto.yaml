extends: ../../../configs/control/learned.yaml
lamp_check:
  white_veto: true
