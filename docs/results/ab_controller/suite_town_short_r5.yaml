suite: town_short_r5
routes:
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
