# An arm of issue 13 (session 26): learned_s26.yaml plus two lamp fixes.
# 1. The lamp check knows dusk by the focus camera's own exposure (LampCheckConfig.dusk_exposure_*; the camera reports
#    it beside its image, SensorSuite's EXPOSURE_KEY): in the band it reads only the lamp clipped to white under its
#    unlit lenses (the colour read is blind there, and made false releases at 1 of 25 town_long lines 3.5 m back in
#    the render), outside it only the colour (at night every lamp clips and the white read fired at 10-37 % of the
#    reds). Exposures at the signal lines 3.5-5 m back: noon 0.96-1.58e-4, glare 1.1-4.4e-4, dusk 0.61-1.8e-3,
#    night 0.34-0.80 [s x gain]. Open loop (docs/results/lamp_reach/README.md, session 26) at 34 dusk lines: green
#    read at 56-59 % of the green seconds, no false release (the colour read: 0 %, and a false release at 1 line);
#    at noon, night and glare as the colour read.
# 2. A lit red lamp holds a standing car (TrafficRuleConfig.lamp_red_hold): town_long route 0 with learned_s26.yaml
#    stood at a red reading a lit red (R - max(G, B) 157-169) while its head's P(red) fell from 0.75 to 0.16, and went.
# Driven on town_long routes 0, 1, 3, 5, 7, 9 (session 26, docs/results/ab_controller/README.md): DS 61.18 vs
# learned_s26.yaml's 78.1 -- routes 0 and 1 fixed (98.6 each), routes 3, 5, 7 lost to other events; not adopted.
#   idvs eval --agent interfuser_dvs --suite town_long --workers 2 --agent-config A.yaml
# with A.yaml holding the one line `controller: configs/control/learned_s26_dusk.yaml`.
extends: learned_s26
lamp_check:
  dusk_exposure_min: 5.0e-4   # [s x gain] between glare's 4.4e-4 and dusk's 6.1e-4
  dusk_exposure_max: 0.03     # [s x gain] between dusk's 1.8e-3 and night's 0.34
traffic:
  lamp_red_hold: true
