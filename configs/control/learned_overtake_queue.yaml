# An arm of issue 13 (session 24, built, not yet driven closed loop): learned.yaml whose perception overtake
# treats a track slower than 2 m/s within queue_gap_m beyond the obstacle as a queue, and starts its 5 s wait over
# whenever it sees one (OvertakeConfig.queue_speed / queue_resets_wait). Town_long route 6 (session 23's lamp run,
# replayed with `python -m paper_repro.moment --suite town_long --route 6 --from 360 --to 367 --every 2`): the car
# stood behind a standing queue 10.7 and 18.8 m ahead; the second car's track read 0.1-0.35 m/s and, in single
# frames, 0.61 and 0.65 m/s (over the 0.5 m/s of "standing") -- the wait saw a lone standing car there, and 5 s after
# the first sighting one such frame started the overtake; 1 s later an oncoming car stopped nose to nose with the
# ego in its lane, and both stood until the 180 s blocked rule (obstacle_true).
#   idvs eval --agent interfuser_dvs --suite town_long --workers 2 --agent-config A.yaml
# with A.yaml holding the one line `controller: configs/control/learned_overtake_queue.yaml`.
extends: learned_session24
overtake:
  queue_speed: 2.0        # [m/s]
  queue_resets_wait: true
