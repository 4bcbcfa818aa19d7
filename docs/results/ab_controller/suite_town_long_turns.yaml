# town_long routes 3, 6, 8, 9 (the ones blocked in a junction after a turn), explicit
suite: town_long_turns
routes:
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
