# town_long's five dusk routes (1, 3, 5, 7, 9), explicit (issue 14, session 33): the A/B of the lamp check's dusk read
# (lamp_check.dusk_exposure_*) for snn_aft -- every red light of the shipped snn_aft on town_long (9) was on these
# routes; the noon routes' exposures (~1e-4 s x gain) never enter the dusk band.
suite: town_long_dusk
routes:
- route_id: town_long_01_s1002
  seed: 1002
  keypoints:
  - - 371.8
    - 158.25
  - - 560.0
    - 158.25
  - - 641.75
    - 241.75
  - - 641.75
    - 389.75
  - - 549.75
    - 481.75
  - - 478.25
    - 400.0
  - - 410.25
    - 321.75
  - - 321.75
    - 380.12
  scenarios:
  - kind: A
    at:
    - 480.0
    - 480.0
  - kind: B
    at:
    - 641.75
    - 253.0
  - kind: C
    at:
    - 415.5
    - 324.75
  lighting:
  - from_m: 0.0
    preset: dusk
- route_id: town_long_03_s1004
  seed: 1004
  keypoints:
  - - 321.75
    - 386.15
  - - 400.0
    - 478.25
  - - 549.75
    - 478.25
  - - 638.25
    - 389.75
  - - 638.25
    - 241.75
  - - 638.25
    - 88.5
  - - 549.75
    - 1.75
  - - 400.0
    - 1.75
  - - 321.75
    - 78.25
  - - 275.25
    - 161.75
  scenarios:
  - kind: A
    at:
    - 320.0
    - 160.0
  - kind: B
    at:
    - 374.5
    - 478.25
  - kind: C
    at:
    - 324.75
    - 54.5
  lighting:
  - from_m: 0.0
    preset: dusk
- route_id: town_long_05_s1006
  seed: 1006
  keypoints:
  - - 51.8
    - 158.25
  - - 240.0
    - 154.75
  - - 318.25
    - 78.25
  - - 400.0
    - -1.75
  - - 549.75
    - -1.75
  - - 641.75
    - 88.5
  - - 641.75
    - 241.75
  - - 560.0
    - 321.75
  - - 481.75
    - 400.0
  - - 400.0
    - 481.75
  - - 318.25
    - 440.38
  scenarios:
  - kind: A
    at:
    - 320.0
    - 480.0
  - kind: B
    at:
    - 641.75
    - 243.0
  - kind: C
    at:
    - 394.5
    - -4.75
  lighting:
  - from_m: 0.0
    preset: dusk
- route_id: town_long_07_s1008
  seed: 1008
  keypoints:
  - - 641.75
    - 214.25
  - - 641.75
    - 389.75
  - - 549.75
    - 481.75
  - - 478.25
    - 400.0
  - - 478.25
    - 241.75
  - - 400.0
    - 161.75
  - - 240.0
    - 161.75
  - - 158.25
    - 78.25
  - - 204.75
    - -1.75
  scenarios:
  - kind: A
    at:
    - 160.0
    - 160.0
  - kind: B
    at:
    - 478.25
    - 245.5
  - kind: C
    at:
    - 475.25
    - 415.5
  lighting:
  - from_m: 0.0
    preset: dusk
- route_id: town_long_09_s1010
  seed: 1010
  keypoints:
  - - 158.25
    - 428.2
  - - 229.75
    - 318.25
  - - 410.25
    - 318.25
  - - 478.25
    - 241.75
  - - 478.25
    - 78.25
  - - 549.75
    - -1.75
  - - 641.75
    - 88.5
  - - 560.0
    - 165.25
  - - 481.75
    - 207.38
  scenarios:
  - kind: A
    at:
    - 160.0
    - 320.0
  - kind: B
    at:
    - 405.0
    - 318.25
  - kind: C
    at:
    - 234.5
    - 315.25
  lighting:
  - from_m: 0.0
    preset: dusk
