extends: ../../../configs/control/learned.yaml
lamp_check:
  source: camera
