"""Multi-step leaky integrate-and-fire neurons, (T, B, ...) currents -> (T, B, ...) spikes, from spikingjelly
(default) or snntorch, with identical dynamics for equivalent parameters.

spikingjelly ``neuron.LIFNode`` (decay_input, hard reset to v_reset = 0; its step_mode "m", torch backend):

    H[t] = V[t-1] + (X[t] - V[t-1]) / tau        (decay_input true)
    S[t] = Theta(H[t] - v_th)                    (Theta(x) = x >= 0; surrogate gradient ATan(alpha))
    V[t] = H[t] (1 - S[t])

snntorch ``Leaky(beta, threshold, reset_mechanism="zero", reset_delay=False)`` runs mem[t] = beta mem[t-1] +
I[t], spk = Theta'(mem - thr) (Theta'(x) = x > 0), then mem = mem (1 - spk): the same neuron with

    beta = 1 - 1 / tau,   I[t] = X[t] / tau

(equal up to inputs landing exactly on the threshold; tests/snn/test_neurons.py). Both surrogates are ATan
with the same derivative alpha / 2 / (1 + (pi / 2 alpha x)^2). ``SnnTorchLIF`` keeps its membrane as an
explicit tensor, zeroed at the start of every forward: every call is a fresh sample, like
``spikingjelly.activation_based.functional.reset_net``, which ``reset_neurons`` applies to both kinds.
snntorch's zero reset has no detached form: with ``detach_reset`` (spikingjelly's, SEW-ResNet's default) the
spike trains are the same and only the gradient through the reset differs; without it gradients agree too.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Literal

import torch
from torch import nn

from idvs.configio import require


@dataclass(frozen=True)
class NeuronConfig:
    """The spiking neuron of the SNN backbone (``configs/model/snn_aft_*.yaml``, ``neuron:``)."""

    kind: Literal["spikingjelly", "snntorch"] = "spikingjelly"
    tau: float = 2.0  # membrane time constant [steps] (spikingjelly LIFNode default; SEW-ResNet uses 2.0)
    v_threshold: float = 1.0
    surrogate_alpha: float = 2.0  # ATan surrogate's alpha (spikingjelly / snntorch default 2.0)
    detach_reset: bool = True  # SEW-ResNet: no gradient through the reset (spikingjelly only; see above)

    def __post_init__(self) -> None:
        require(self.kind in ("spikingjelly", "snntorch"), f"neuron.kind: 'spikingjelly' or 'snntorch', got "
                f"{self.kind!r}")
        require(self.tau > 1.0, f"neuron.tau must be > 1 (beta = 1 - 1/tau in (0, 1)), got {self.tau}")
        require(self.v_threshold > 0.0 and self.surrogate_alpha > 0.0, "neuron: v_threshold, surrogate_alpha > 0")


class SpikingJellyLIF(nn.Module):
    """spikingjelly's multi-step ``LIFNode`` (torch backend, no CuPy)."""

    def __init__(self, cfg: NeuronConfig) -> None:
        super().__init__()
        with warnings.catch_warnings():  # spikingjelly 0.0.0.0.14 decorates with the deprecated torch.jit.script
            warnings.filterwarnings("ignore", message=".*torch.jit.script.*", category=FutureWarning)
            from spikingjelly.activation_based import neuron, surrogate

        self.node = neuron.LIFNode(tau=cfg.tau, decay_input=True, v_threshold=cfg.v_threshold, v_reset=0.0,
                                   surrogate_function=surrogate.ATan(alpha=cfg.surrogate_alpha),
                                   detach_reset=cfg.detach_reset, step_mode="m", backend="torch")

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.node(x)

    def reset(self) -> None:
        self.node.reset()


class SnnTorchLIF(nn.Module):
    """snntorch's ``Leaky`` stepped over T with an explicit membrane (module docstring has the mapping)."""

    def __init__(self, cfg: NeuronConfig) -> None:
        super().__init__()
        import snntorch
        from snntorch import surrogate

        self.tau = cfg.tau
        self.leaky = snntorch.Leaky(beta=1.0 - 1.0 / cfg.tau, threshold=cfg.v_threshold,
                                    spike_grad=surrogate.atan(alpha=cfg.surrogate_alpha), reset_mechanism="zero",
                                    reset_delay=False)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        mem = torch.zeros_like(x[0])
        out = []
        for t in range(x.shape[0]):
            spk, mem = self.leaky(x[t] / self.tau, mem)
            out.append(spk)
        return torch.stack(out)

    def reset(self) -> None:  # state lives only inside forward
        pass


def make_neuron(cfg: NeuronConfig) -> nn.Module:
    return SpikingJellyLIF(cfg) if cfg.kind == "spikingjelly" else SnnTorchLIF(cfg)


NEURON_TYPES = (SpikingJellyLIF, SnnTorchLIF)


def reset_neurons(net: nn.Module) -> None:
    """Zero every neuron's state (spikingjelly ``functional.reset_net`` semantics) before a new sample."""
    for m in net.modules():
        if isinstance(m, NEURON_TYPES):
            m.reset()
