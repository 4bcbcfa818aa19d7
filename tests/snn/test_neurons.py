"""spikingjelly's LIFNode and snntorch's Leaky give the same spike trains (and, without a detached reset, the same
gradients) for equivalent parameters; a hand-computed LIF trace; state reset between samples."""

from __future__ import annotations

import pytest
import torch

from idvs.configio import ConfigError
from idvs_snn.neurons import NeuronConfig, make_neuron, reset_neurons


def test_lif_trace_by_hand():
    """tau 2, v_th 1: H = V + (X - V) / 2; X = 1.5, 1.5, 0, 3 -> H 0.75 (no spike), 1.125 (spike, V 0), 0 (no), 1.5."""
    n = make_neuron(NeuronConfig(tau=2.0, v_threshold=1.0))
    x = torch.tensor([1.5, 1.5, 0.0, 3.0]).view(4, 1)
    assert n(x).view(-1).tolist() == [0.0, 1.0, 0.0, 1.0]


@pytest.mark.parametrize("detach", [False, True])
def test_spikingjelly_and_snntorch_agree(detach):
    torch.manual_seed(0)
    x = (torch.rand(8, 3, 5, 7) * 3.0 - 0.5)  # (T, B, C, W) currents around the threshold
    outs, grads = [], []
    for kind in ("spikingjelly", "snntorch"):
        n = make_neuron(NeuronConfig(kind=kind, tau=2.5, v_threshold=0.8, detach_reset=detach))
        xi = x.clone().requires_grad_(True)
        s = n(xi)
        (s * torch.linspace(0.1, 1.0, s.numel()).view_as(s)).sum().backward()
        outs.append(s.detach())
        grads.append(xi.grad)
        reset_neurons(n)
    assert outs[0].sum() > 0 and outs[0].mean() < 0.9  # a real mix of spikes and silence
    torch.testing.assert_close(outs[0], outs[1], rtol=0, atol=0)
    if not detach:  # snntorch's zero reset keeps the reset's gradient; spikingjelly's detach_reset drops it
        torch.testing.assert_close(grads[0], grads[1], rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize("kind", ["spikingjelly", "snntorch"])
def test_state_reset_between_samples(kind):
    n = make_neuron(NeuronConfig(kind=kind))
    x = torch.full((3, 1), 1.5)  # from V = 0: H 0.75, 1.125 (spike), 0.75 -> 0, 1, 0
    a = n(x)
    reset_neurons(n)
    b = n(x)
    assert a.view(-1).tolist() == b.view(-1).tolist() == [0.0, 1.0, 0.0]  # V = 0 again, whatever was left


def test_bad_neuron_config():
    with pytest.raises(ConfigError, match="kind"):
        NeuronConfig(kind="loihi")
    with pytest.raises(ConfigError, match="tau"):
        NeuronConfig(tau=1.0)
