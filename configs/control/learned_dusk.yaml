# An arm of issue 14 (session 33): learned.yaml + the lamp check's dusk read (LampCheckConfig.dusk_exposure_*;
# learned_s26_dusk.yaml without its lit-red hold, to measure the read alone). Aimed at the SNN-AFT: all 9 red lights
# of the shipped snn_aft on town_long (session 30, docs/results/closed_loop/town_long_snn_aft_tiny.json) were on the
# five dusk routes (1, 3, 5, 7, 9), 6 of them forced crossovers at red after the car stood through a green its light
# head read red (P(red) 0.91-0.97) while the colour read of the lamp was blind (the lamp clips to white at dusk: red
# peak 4-36, green 25-89 at the line). In the dusk band the check reads the white lamp under its unlit lenses
# (session 26, docs/results/lamp_reach/README.md: 56-59 % of the green seconds at 34 dusk lines, no false release);
# outside it (noon ~1e-4, glare <= 4.4e-4, night >= 0.34 s x gain) the colour read as before, so only dusk changes.
#   idvs eval --agent snn_aft --suite docs/results/snn_dusk/suite_town_long_dusk.yaml --workers 2 --agent-config A.yaml
# with A.yaml holding the one line `controller: configs/control/learned_dusk.yaml`.
extends: learned
lamp_check:
  dusk_exposure_min: 5.0e-4   # [s x gain] between glare's 4.4e-4 and dusk's 6.1e-4
  dusk_exposure_max: 0.03     # [s x gain] between dusk's 1.8e-3 and night's 0.34
