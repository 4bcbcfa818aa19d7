# town_long's five noon routes (0, 2, 4, 6, 8), explicit (issue 14, session 33): the other half of the A/B of
# configs/control/learned_dusk.yaml (suite_town_long_dusk.yaml is the half it is aimed at). The dusk read engages
# only while the focus camera's exposure is in the dusk band, which at noon happens in tunnels -- and routes 0, 4,
# 6 and 8 meet a signal 21-28 m after a tunnel exit -- so these routes are driven too, not assumed unchanged.
suite: town_long_noon
routes:
- route_id: town_long_00_s1001
  seed: 1001
  keypoints:
  - - 161.75
    - 214.25
  - - 161.75
    - 400.0
  - - 240.0
    - 478.25
  - - 318.25
    - 410.25
  - - 410.25
    - 318.25
  - - 478.25
    - 241.75
  - - 560.0
    - 158.25
  - - 641.75
    - 207.38
  scenarios:
  - kind: A
    at:
    - 480.0
    - 160.0
  - kind: B
    at:
    - 161.75
    - 384.5
  - kind: C
    at:
    - 395.0
    - 315.25
  lighting:
  - from_m: 0.0
    preset: noon
- route_id: town_long_02_s1003
  seed: 1003
  keypoints:
  - - 51.8
    - 158.25
  - - 240.0
    - 158.25
  - - 400.0
    - 154.75
  - - 481.75
    - 241.75
  - - 481.75
    - 400.0
  - - 549.75
    - 478.25
  - - 638.25
    - 389.75
  - - 560.0
    - 321.75
  - - 410.25
    - 321.75
  - - 321.75
    - 380.12
  scenarios:
  - kind: A
    at:
    - 480.0
    - 160.0
  - kind: B
    at:
    - 405.5
    - 321.75
  - kind: C
    at:
    - 545.5
    - 324.75
  lighting:
  - from_m: 0.0
    preset: noon
- route_id: town_long_04_s1005
  seed: 1005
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
  - - 560.0
    - 154.75
  - - 638.25
    - 88.5
  - - 579.88
    - 1.75
  scenarios:
  - kind: A
    at:
    - 480.0
    - 480.0
  - kind: B
    at:
    - 478.25
    - 395.5
  - kind: C
    at:
    - 475.25
    - 230.5
  lighting:
  - from_m: 0.0
    preset: noon
- route_id: town_long_06_s1007
  seed: 1007
  keypoints:
  - - 386.15
    - 318.25
  - - 481.75
    - 400.0
  - - 400.0
    - 481.75
  - - 240.0
    - 481.75
  - - 158.25
    - 400.0
  - - 158.25
    - 241.75
  - - 158.25
    - 78.25
  - - 237.32
    - -1.75
  scenarios:
  - kind: A
    at:
    - 480.0
    - 320.0
  - kind: B
    at:
    - 158.25
    - 420.5
  - kind: C
    at:
    - 400.5
    - 484.75
  lighting:
  - from_m: 0.0
    preset: noon
- route_id: town_long_08_s1009
  seed: 1009
  keypoints:
  - - 481.75
    - 50.75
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
  - - 259.88
    - 321.75
  scenarios:
  - kind: A
    at:
    - 480.0
    - 480.0
  - kind: B
    at:
    - 425.5
    - 321.75
  - kind: C
    at:
    - 475.25
    - 385.5
  lighting:
  - from_m: 0.0
    preset: noon
