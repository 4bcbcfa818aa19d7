extends: ../../../configs/control/learned.yaml
lamp_check:
  white_lamp: true
