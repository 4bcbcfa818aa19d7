# preset `ideal`: the camera before issue 9, over camera.yaml. One normalised exposure E in [0.02, 2000]
# (K t / N_fw: t in [5e-7, 0.05] s at K = 4e8 e-/s, gain 1), read noise 1e-3 of full scale, no ADC steps
# beyond 16 bit, no motion blur, veiling glare as 2 % of the mean image flux on every pixel, and the old
# lighting constants (a night ~30-100x brighter than a real one; see camera.yaml for the cited levels).
render:
  street_light_irradiance: 0.02
  headlight_irradiance: 40.0
  window_radiance_night: 0.02
  sun_disk_radiance: 2000.0
flare:
  mode: uniform
model:
  meter_eps: 1.0e-6
  t_min_s: 5.0e-7
  t_max_s: 0.05
  gain_max: 1.0
  sensitivity_e: 4.0e+8
  adc_bits: 16
  motion_blur: false
