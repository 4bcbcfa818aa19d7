# An arm of issue 13 (session 24, built, not yet driven closed loop): learned.yaml with free-space carving of the
# density map's vehicle boxes (idvs.control.lidar_check, step 5; LidarCheckConfig.carve_*): the parts of a box the
# LiDAR sees through to a farther return at the same bearing are peeled off. Town_long route 4 stood blocked 182 s
# (obstacle_false) in the tunnel under an emergency brake from a 6.3 m box on the wall ahead of a real car; on the
# recorded frames of that stand (t 471.5 - 480 s) the box is peeled to a 0.5 m sliver at the car's front, or to
# nothing.
#   idvs eval --agent interfuser_dvs --suite docs/results/ab_controller/suite_town_long_4.yaml --agent-config A.yaml
# with A.yaml holding the one line `controller: configs/control/learned_carve.yaml`.
extends: learned_session24
lidar_check:
  carve_free_space: true
