# town_short's scenario-C routes (2, 5), explicit
suite: town_short_c
routes:
- route_id: town_short_02_s2003
  seed: 2003
  keypoints:
  - - 428.2
    - 481.75
  - - 240.0
    - 481.75
  - - 120.38
    - 481.75
  scenarios:
  - kind: C
    at:
    - 385.5
    - 484.75
  lighting:
  - from_m: 0.0
    preset: noon
- route_id: town_short_05_s2006
  seed: 2006
  keypoints:
  - - 321.75
    - 386.15
  - - 400.0
    - 478.25
  - - 531.89
    - 478.25
  scenarios:
  - kind: C
    at:
    - 414.5
    - 475.25
  lighting:
  - from_m: 0.0
    preset: noon
