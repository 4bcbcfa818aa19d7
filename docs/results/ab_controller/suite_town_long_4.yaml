# town_long's route 4, explicit: its pedestrian collisions (sessions 21 and 22) at the same junction corner,
# (635-638, 149-153), the A/B of lidar_check.unexplained_range_m (configs/control/learned_unexplained.yaml).
suite: town_long_4
routes:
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
  - - 579.875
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
