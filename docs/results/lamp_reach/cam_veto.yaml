extends: ../../../configs/control/learned_lamp_camera.yaml
lamp_check:
  white_veto: true
