"""The energy proxy against hand counts: kernel fan-out at borders, ACs of a spike-fed conv and linear layer,
MACs of real-valued layers, a listed layer with fractional input staying MACs, the energy formula."""

from __future__ import annotations

import pytest
import torch
from torch import nn

from idvs.models.energy import E_AC_PJ, E_MAC_PJ, conv_fan, measure_energy


def test_conv_fan_by_hand():
    conv = nn.Conv2d(1, 1, 3, padding=1)
    fan = conv_fan((4, 4), conv, (4, 4), "cpu")
    assert fan.tolist() == [[4, 6, 6, 4], [6, 9, 9, 6], [6, 9, 9, 6], [4, 6, 6, 4]]
    s2 = nn.Conv2d(1, 1, 3, stride=2, padding=1)  # 4 -> 2: window 0 covers rows -1..1, window 1 rows 1..3
    assert conv_fan((4, 4), s2, (2, 2), "cpu").tolist() == [[1, 2, 1, 1], [2, 4, 2, 2], [1, 2, 1, 1], [1, 2, 1, 1]]


class Branch(nn.Module):
    def __init__(self) -> None:
        super().__init__()
        self.conv = nn.Conv2d(2, 3, 3, padding=1, bias=False)

    def forward(self, x):
        return self.conv(x)


class Toy(nn.Module):
    """a fixed input -> dvs_backbone.conv (listed as spike-fed) -> mean pool -> head (linear, real input)."""

    def __init__(self, fed_input: torch.Tensor) -> None:
        super().__init__()
        self.dvs_backbone = Branch()
        self.head = nn.Linear(3, 5)
        self.fed_input = fed_input

    def spike_fed_layers(self):
        return ["dvs_backbone.conv"]

    def forward(self, batch):
        y = self.dvs_backbone(self.fed_input)
        return self.head(y.mean((2, 3)))


def test_acs_and_macs_by_hand():
    x = torch.zeros(1, 2, 4, 4)
    x[0, 0, 0, 0] = 1.0  # a corner spike: fan 4 output positions x 3 output channels = 12 ACs
    x[0, 1, 1, 1] = 2.0  # an interior count of 2 (SEW ADD): 2 x 9 x 3 = 54 ACs
    e = measure_energy(Toy(x), [None])
    assert e["event_branch"]["acs"] == 66 and e["event_branch"]["macs"] == 0
    assert e["total"]["acs"] == 66 and e["total"]["macs"] == 3 * 5  # the head: 3 x 5 real MACs
    assert e["total"]["energy_pj"] == pytest.approx(15 * E_MAC_PJ + 66 * E_AC_PJ)


def test_fractional_input_to_a_listed_layer_stays_macs():
    x = torch.full((1, 2, 4, 4), 0.25)  # an avg-pooled spike map: not spike counts
    e = measure_energy(Toy(x), [None])
    assert e["event_branch"]["acs"] == 0 and e["event_branch"]["macs"] == 3 * 16 * 2 * 9


class PoolBranch(nn.Module):
    def __init__(self) -> None:
        super().__init__()
        self.pool = nn.AvgPool2d(2, 2)
        self.conv = nn.Conv2d(2, 3, 1, bias=False)

    def forward(self, x):
        return self.conv(self.pool(x))


class PoolToy(Toy):
    def __init__(self, fed_input: torch.Tensor) -> None:
        super().__init__(fed_input)
        self.dvs_backbone = PoolBranch()


def test_avg_pool_then_pointwise_conv_of_spikes_counts_as_acs():
    """avg-pool 2x2 / 2 then a 1x1 conv = a 2x2 stride-2 conv with W / 4 on the spikes: 5 spikes x 3 outputs."""
    x = torch.zeros(1, 2, 4, 4)
    x[0, 0, 0, 0] = x[0, 0, 0, 1] = x[0, 1, 3, 3] = 1.0
    x[0, 1, 2, 2] = 2.0  # an ADD count of 2: two accumulates per output channel
    e = measure_energy(PoolToy(x), [None])
    assert e["event_branch"]["acs"] == 5 * 3 and e["event_branch"]["macs"] == 0
    assert e["total"]["macs"] == 3 * 5  # only the real-valued head
