# DVS event simulator and event-frame defaults (idvs.sensors.dvs.DVSConfig, idvs.sensors.event_frames).
# This file is the `realistic` preset; overlays beside it hold only the keys that differ:
#   dvs_ideal.yaml  `ideal`: CARLA 0.9.x sensor.camera.dvs blueprint defaults (no noise, no low-pass, no
#                   refractory period), the simulator's behaviour before the presets existed.
# Sources: CARLA DVSCamera.cpp (itself ESIM's model, Rebecq et al. 2018); v2e (Hu, Liu, Delbruck 2021,
# SensorsINI/v2e v2ecore/emulator.py, emulator_utils.py, v2e_args.py); DVS128 (Lichtsteiner, Posch,
# Delbruck 2008, IEEE JSSC 43(2):566, the paper v2e's --cutoff_hz help cites).
preset: realistic
simulator:
  threshold_pos: 0.3        # [log] CARLA `positive_threshold` default 0.3 (kept: the paper's numbers are CARLA's DVS)
  threshold_neg: 0.3        # [log] CARLA `negative_threshold` default 0.3
  sigma: 0.1                # [-] relative mismatch: v2e --sigma_thres default 0.03 log units / 0.3 (DVS128: 2.1 %)
  refractory_us: 500        # [us] v2e --refractory_period default 0.0005 s (v2e_args.py); CARLA default 0
  refractory_mode: carla    # carla: dropped crossings still move the reference (DVSCamera.cpp); or v2e_note
  cutoff_hz: 3000.0         # [Hz] photoreceptor 3 dB cutoff at inten01 = 1: DVS128 "pixel bandwidth of 3 kHz under
                            #   1 klux scene illumination" (Lichtsteiner 2008); v2e's cutoff scales with inten01
                            #   (emulator_utils.low_pass_filter); v2e --cutoff_hz default 300 is relative to a video's
                            #   white, which has no absolute level, so the datasheet anchor is used instead
  intensity_ref: 40.0       # [DVS units] inten01 = 1: a white Lambertian surface under 1 klux, 1000 / pi = 318 cd/m^2;
                            #   relative radiance 1.0 (noon sky) ~ 8000 cd/m^2 = 1000 DVS units (camera.yaml
                            #   dvs_radiance_scale), so 318 cd/m^2 ~ 40 units. Approximation: a DVS128 figure for a
                            #   DAVIS-class pixel, reflectance 1, lens transmission and the bandwidth's saturation
                            #   curve ignored (clipped at inten01 = 1); a street-lit road at night (~1 cd/m^2 =
                            #   0.125 units) gets inten01 0.003, i.e. ~9 Hz (tau 17 ms)
  shot_noise_rate_hz: 5.0   # [Hz/pixel] ON+OFF in the dark (v2e: "in darkest parts of scene; reduced in brightest
                            #   parts"), v2e 'noisy' preset 5.0 (set_dvs_params); x SHOT_NOISE_INTEN_FACTOR 0.25 at
                            #   inten01 = 1, so 1.25 Hz in daylight (v2e's 4x span is narrower than real DVS noise)
  leak_rate_hz: 0.1         # [Hz/pixel] v2e 'noisy' preset and EventEmulator default 0.1 (v2e --leak_rate_hz 0.01)
  leak_rate_cov_decades: 0.1  # [decades] v2e `noise_rate_cov_decades` default 0.1
  log_eps: 0.001            # [-] CARLA `log_eps` default 0.001 with `use_log` true: L = log(I + eps)
  seed: 0                   # threshold mismatch and noise seed
frames:
  kind: polarity_histogram  # 2 channels (OFF, ON), tonic ToFrame's order; or count / polarity_sum
  window_us: 50000          # [us] one control step at 20 Hz (SPEC §2)
  normalization: none       # none / max (F / max|F|) / clip (clip(F, -m, m) / m)
  clip_max: 4.0             # [events] m for `clip`
