# An arm of issue 13 (session 27): learned.yaml whose lamp check ignores lamps seen from the side
# (LampCheckConfig.side_on_px: a blob >= 2 px taller than wide is another street's head seen edge-on). Town_short
# route 3 (session 26/27): 7.2 m before junction 9's line at a green, the cross street's head showed a 3 x 1 px lit
# red beside the ego's own 1 x 1 px green lamp; the red vetoed the green for the whole green, the forced crossover
# came at the yellow and crossed at red (route DS 60.4).
extends: learned
lamp_check:
  side_on_px: 2
