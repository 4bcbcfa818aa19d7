# town_short's route 3, explicit (its own spec: same route, lighting, seed)
suite: town_short_r3
routes:
- route_id: town_short_03_s2004
  seed: 2004
  keypoints:
  - - 158.25
    - 269.25
  - - 240.0
    - 154.75
  - - 318.25
    - 112.62
  scenarios:
  - kind: A
    at:
    - 160.0
    - 160.0
  lighting:
  - from_m: 0.0
    preset: noon
