# An arm of issue 13 (session 25): the three fixes of sessions 24-25 stacked -- free-space carving and the queue-aware
# overtake (learned_carve_queue.yaml: town_long routes 4 and 6's blocks) and the lamp read from the focus camera's
# own render (learned_lamp_camera.yaml: the stands through greens that end in forced crossovers at red).
#   idvs eval --agent interfuser_dvs --suite town_long --workers 2 --agent-config A.yaml
# with A.yaml holding the one line `controller: configs/control/learned_s25.yaml`.
extends: learned_carve_queue
lamp_check:
  source: camera
  # a lit green in the render reads 112-151 (G - R) at noon at every line measured; at dusk a cross street's green
  # lamp (the opposite phase) reads 88-92 at a red (town_long route 3, junction 11), the view's margin of 90
  green_margin: 105
