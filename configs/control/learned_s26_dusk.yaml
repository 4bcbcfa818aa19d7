# An arm of issue 13 (session 26): learned_s26.yaml plus two lamp fixes.
# 1. The lamp check knows dusk by the focus camera's own exposure (LampCheckConfig.dusk_exposure_*; the camera reports
#    it beside its image, SensorSuite's EXPOSURE_KEY): in the band it reads only the lamp clipped to white under its
#    unlit lenses (the colour read is blind there, and made false releases at 1 of 25 town_long lines 3.5 m back in
#    the render), outside it only the colour (at night every lamp clips and the white read fired at 10-37 % of the
#    reds). Exposures at town_long's lines 5 m back: noon 0.96-1.46e-4, glare 1.1-4.0e-4, dusk 0.6-1.8e-3, night
#    0.45-0.80 [s x gain]. Open loop at town_long routes 1 and 3's 9 dusk lines (docs/results/lamp_reach): green read
#    at 56 % of the green seconds 3.5 and 5 m back (5 lines at every one, 4 never), no false release; the colour
#    read, 0 %.
# 2. A lit red lamp holds a standing car (TrafficRuleConfig.lamp_red_hold): town_long route 0 with learned_s26.yaml
#    stood at a red reading a lit red (R - max(G, B) 157-169) while its head's P(red) fell from 0.75 to 0.16, and went.
#   idvs eval --agent interfuser_dvs --suite town_long --workers 2 --agent-config A.yaml
# with A.yaml holding the one line `controller: configs/control/learned_s26_dusk.yaml`.
extends: learned_s26
lamp_check:
  dusk_exposure_min: 5.0e-4   # [s x gain] between glare's 4.0e-4 and dusk's 6e-4
  dusk_exposure_max: 0.03     # [s x gain] between dusk's 1.8e-3 and night's 0.45
traffic:
  lamp_red_hold: true
