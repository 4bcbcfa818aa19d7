# SNN-AFT (§5 Future Architecture), `tiny`: InterFuserDVS tiny's frame branches, transformer width, decoder,
# heads and loss (extends below), its DVS branch replaced by discretizer -> SEW-ResNet -> AFT (idvs_snn).
# The SEW-ResNet has the ANN DVS backbone's architecture (test_resnet, stem 8, channels 16/32/48/64, stage 3),
# so `--init-from` an interfuser_dvs run transfers its DVS weights (snn_init: ann).
extends: interfuser_dvs_tiny
model:
  name: snn_aft
  dvs_init: scratch            # the ANN's RGB->DVS transfer does not apply; the SNN's init is snn_init
  bins: 4                      # T: 4 bins of 25 ms (ours; §5 names no T)
  window_us: 100000            # [us] the stored 2-step event window the frame baseline's event frame spans
  bin_clip: 2.0                # [events] per pixel, polarity and 25 ms bin (the frame baseline: 4 per 100 ms)
  neuron: spikingjelly         # or snntorch (same dynamics, tests/snn/test_neurons.py)
  tau: 2.0                     # SEW-ResNet's LIF tau
  v_threshold: 1.0
  surrogate_alpha: 2.0         # ATan
  detach_reset: true
  snn_init: ann                # from the trained interfuser_dvs DVS backbone (--init-from) | scratch
  time_encoding: time2vec      # each bin's dt to the frame (or sine)
  time_dim: 16
  aft_layers: 1                # = interfuser_dvs_tiny's enc_layers
  rate_reg_weight: 0.0         # firing-rate regulariser weight (ours)
