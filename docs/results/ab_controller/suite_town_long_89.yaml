# town_long's routes 8 and 9 (the two that cross the roundabout STRAIGHT), explicit: the A/B of
# lateral.route_roundabouts (session 22); the other eight routes do not meet the flag.
suite: town_long_89
routes:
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
  - - 259.875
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
    - 207.375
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
