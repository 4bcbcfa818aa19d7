# An arm of issue 13 (session 23): learned.yaml with the signal lamp read by its colour in the focus view
# (idvs.control.lamp_check, LampCheckConfig's thresholds): a red hold the light head keeps at a green ends once
# the view has shown a lit green lamp and no lit red / yellow one for 0.5 s, the ego having stood 1 s, and the car
# crosses as after a forced crossover. 13 of the shipped agent's 15 town_long red lights (session 22) were forced
# crossovers after standing through greens its head read as red. Per frame the lamp reading fired at no standing
# red at noon or dusk in the approach collections, at 21-33 % of the standing greens at noon, never at dusk.
#   idvs eval --agent interfuser_dvs --suite town_short --workers 2 --agent-config A.yaml
# with A.yaml holding the one line `controller: configs/control/learned_lamp.yaml`.
extends: learned
lamp_check:
  enabled: true
traffic:
  lamp_green_steps: 10          # 0.5 s of a lit green lamp
  lamp_green_after_steps: 20    # the ego has stood 1 s at the red
