# An arm of issue 13 (session 27): learned.yaml + lamps seen from the side ignored (learned_side_on.yaml:
# LampCheckConfig.side_on_px 2) + a lit red lamp holds a standing car (TrafficRuleConfig.lamp_red_hold). The red
# lights it is aimed at, all the light head's: town_long route 0 (session 26, noon) and the unseen seed 7001
# (session 27, noon, junction 17) -- the head's P(red) fell to 0.03-0.16 at a red line while the render read a
# lit red (R - max(G, B) 157-169), and the car went; town_short route 3 (a cross street's red lamp seen edge-on
# vetoed the ego's green for the whole green). side_on_px keeps that edge-on red from holding a car at a green.
#   idvs eval --agent interfuser_dvs --suite town_short --workers 2 --agent-config A.yaml
# with A.yaml holding the one line `controller: configs/control/learned_s27.yaml`.
extends: learned_side_on
traffic:
  lamp_red_hold: true
