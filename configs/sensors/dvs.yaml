# DVS event simulator and event-frame defaults (idvs.sensors.dvs.DVSConfig, idvs.sensors.event_frames).
# Sources: CARLA 0.9.x sensor.camera.dvs blueprint defaults (itself ESIM's model), v2e (Hu, Liu, Delbruck
# 2021, v2ecore/emulator.py), ESIM (Rebecq et al. 2018).
simulator:
  threshold_pos: 0.3        # [log] CARLA `positive_threshold` default 0.3
  threshold_neg: 0.3        # [log] CARLA `negative_threshold` default 0.3
  sigma: 0.0                # [-] relative mismatch; CARLA `sigma_positive/negative_threshold` default 0.0 (absolute there)
  refractory_us: 0          # [us] CARLA `refractory_period_ns` default 0 (ESIM default 0)
  shot_noise_rate_hz: 0.0   # [Hz/pixel] v2e `shot_noise_rate_hz` default 0 (off; v2e 'noisy' preset uses 5.0)
  leak_rate_hz: 0.0         # [Hz/pixel] off; v2e `leak_rate_hz` default 0.1, 'clean' preset 0
  leak_rate_cov_decades: 0.1  # [decades] v2e `noise_rate_cov_decades` default 0.1
  log_eps: 0.001            # [-] CARLA `log_eps` default 0.001 with `use_log` true: L = log(I + eps)
  seed: 0                   # threshold mismatch and noise seed
frames:
  kind: polarity_histogram  # 2 channels (OFF, ON), tonic ToFrame's order; or count / polarity_sum
  window_us: 50000          # [us] one control step at 20 Hz (SPEC §2)
  normalization: none       # none / max (F / max|F|) / clip (clip(F, -m, m) / m)
  clip_max: 4.0             # [events] m for `clip`
