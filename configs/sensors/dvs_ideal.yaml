# DVS preset `ideal` over dvs.yaml (keys that differ only): CARLA 0.9.x sensor.camera.dvs blueprint
# defaults, i.e. the simulator before the presets existed: an ideal change detector.
simulator:
  sigma: 0.0                # [-] CARLA `sigma_positive/negative_threshold` default 0.0
  refractory_us: 0          # [us] CARLA `refractory_period_ns` default 0 (ESIM default 0)
  cutoff_hz: 0.0            # [Hz] no photoreceptor low-pass (CARLA has none; v2e 'clean' preset 0)
  shot_noise_rate_hz: 0.0   # [Hz/pixel] CARLA has none; v2e 'clean' preset 0
  leak_rate_hz: 0.0         # [Hz/pixel] CARLA has none; v2e 'clean' preset 0
