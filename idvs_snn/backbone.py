"""SNN event backbone: a multi-step spike-element-wise ResNet (SEW-ResNet, Fang et al., NeurIPS 2021) with the
architecture of the ANN DVS backbone, so the trained ANN's weights transfer where shapes match.

The network is timm's ResNet of the same name and widths as ``idvs.models.backbones.Backbone`` (the same
``body.*`` state-dict keys, so an ``interfuser_dvs`` checkpoint's ``dvs_backbone.*`` loads into it: ANN->SNN
transfer), with every ReLU replaced by a multi-step LIF neuron (``idvs_snn.neurons``) and SEW residuals:

    stateless layers (conv, BN, pooling) run on the T x B merged batch, neurons on (T, B, ...)
    stem       S = SN(BN(conv(...SN(BN(conv(X))))))  then max-pool                  (X real: event counts)
    block      O = SN(BN_last(conv_last(... SN(BN_1(conv_1(S)))))) + D(S)            (SEW "ADD")
    shortcut   D(S) = S (identity) or SN(BN(conv(avgpool(S)))) (SEW's spiking downsample)

Block outputs of ADD are spike counts (0, 1, 2, ...), not binary: the next layer's synaptic operations are
counted as accumulates of those integers (``idvs_snn.energy``). The first convolution sees real-valued bins
(an encoding layer: MACs); every later weight layer sees spikes (ACs).

Firing rates: after each forward, ``rates`` maps every neuron's name to its mean output (spikes per
neuron and time step) and ``rate_loss_terms`` holds the differentiable means for a regulariser.
"""

from __future__ import annotations

import torch
from torch import nn

from idvs.models.backbones import Backbone
from idvs_snn.neurons import NEURON_TYPES, NeuronConfig, make_neuron, reset_neurons


def seq(module: nn.Module, x: torch.Tensor) -> torch.Tensor:
    """A stateless layer on (T, B, ...): run on the merged T x B batch."""
    t, b = x.shape[:2]
    return module(x.flatten(0, 1)).unflatten(0, (t, b))


def make_sew_block(block: nn.Module, neuron: NeuronConfig) -> None:
    """Turn one timm BasicBlock / Bottleneck into a SEW block in place: its ReLUs become neurons and a spiking
    downsample gets its own neuron (``down_sn``). Neurons hold no parameters, so the block's state-dict keys
    stay timm's."""
    for i in range(1, _n_convs(block) + 1):
        setattr(block, f"act{i}", make_neuron(neuron))
    if block.downsample is not None:
        block.down_sn = make_neuron(neuron)


def _n_convs(block: nn.Module) -> int:
    return 3 if hasattr(block, "conv3") else 2


def sew_block(block: nn.Module, x: torch.Tensor) -> torch.Tensor:
    """O = SN(BN_last(conv_last(... SN(BN_1(conv_1(S)))))) + D(S) on (T, B, C, H, W) (module docstring)."""
    y = x
    for i in range(1, _n_convs(block) + 1):
        y = getattr(block, f"act{i}")(seq(getattr(block, f"bn{i}"), seq(getattr(block, f"conv{i}"), y)))
    if block.downsample is None:
        return y + x
    return y + block.down_sn(seq(block.downsample, x))


class SEWResNet(nn.Module):
    """(T, B, 2, H, W) event bins -> (T, B, C, h, w) spike maps (module docstring)."""

    def __init__(self, name: str, in_chans: int, stage: int, neuron: NeuronConfig, stem_width: int | None = None,
                 channels: tuple[int, ...] | None = None) -> None:
        super().__init__()
        ann = Backbone(name, in_chans, stage, channels_last=False, stem_width=stem_width, channels=channels)
        self.body = ann.body  # timm FeatureListNet: conv1 (stem), bn1, act1, maxpool, layer1 ..
        self.out_channels, self.reduction, self.first_conv = ann.out_channels, ann.reduction, ann.first_conv
        self.name, self.in_chans, self.stage = name, in_chans, stage
        self.stem_width, self.channels = stem_width, None if channels is None else tuple(channels)
        stem = self.body.conv1
        if isinstance(stem, nn.Sequential):  # deep stem: conv, bn, relu, conv, bn, relu, conv
            for i, m in enumerate(stem):
                if isinstance(m, nn.ReLU):
                    stem[i] = make_neuron(neuron)
        self.body.act1 = make_neuron(neuron)
        self.blocks = [blk for k in ("layer1", "layer2", "layer3", "layer4") if hasattr(self.body, k)
                       for blk in getattr(self.body, k)]  # plain list: the modules live (and save) in body
        for blk in self.blocks:
            make_sew_block(blk, neuron)
        self.rates: dict[str, float] = {}
        self.rate_loss_terms: list[torch.Tensor] = []
        for n, m in self.named_modules():
            if isinstance(m, NEURON_TYPES):
                m.register_forward_hook(self._record(n))

    def _record(self, name: str):
        def hook(module, args, out):
            r = out.mean()
            self.rate_loss_terms.append(r)
            self.rates[name] = float(r.detach())
        return hook

    def grid(self, hw: tuple[int, int]) -> tuple[int, int]:
        """(h, w) of the spike maps for an (H, W) input (the ANN backbone's, same layers)."""
        from idvs.models.backbones import feature_grid

        return feature_grid(self.name, self.in_chans, self.stage, self.stem_width, self.channels,
                            (int(hw[0]), int(hw[1])))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        require_steps(x)
        reset_neurons(self)  # every call is a new sample (spikingjelly functional.reset_net)
        self.rates, self.rate_loss_terms = {}, []
        b = self.body
        stem = b.conv1
        y = x
        for m in stem if isinstance(stem, nn.Sequential) else [stem]:
            y = m(y) if isinstance(m, NEURON_TYPES) else seq(m, y)
        y = b.act1(seq(b.bn1, y))
        y = seq(b.maxpool, y)
        for blk in self.blocks:
            y = sew_block(blk, y)
        return y


def fold_batchnorm(net: SEWResNet) -> SEWResNet:
    """Fold every eval-mode BatchNorm into the convolution before it, in place (the SNN's counterpart of
    ``idvs.models.interfuser.fuse_for_inference``): same outputs up to float rounding, fewer ops per step.
    Inference only; the folded net's state-dict keys differ (no ``bn*``), so save the original."""
    from torch.nn.utils.fusion import fuse_conv_bn_eval

    b = net.body

    def fold(owner: nn.Module, conv_name: str, bn_name: str) -> None:
        conv, bn = getattr(owner, conv_name), getattr(owner, bn_name)
        if isinstance(conv, nn.Conv2d) and isinstance(bn, nn.BatchNorm2d):
            setattr(owner, conv_name, fuse_conv_bn_eval(conv.eval(), bn.eval()))
            setattr(owner, bn_name, nn.Identity())

    stem = b.conv1
    if isinstance(stem, nn.Sequential):
        for i in range(len(stem) - 1):
            fold(stem, str(i), str(i + 1))
        fold_last = (stem, str(len(stem) - 1))
    else:
        fold_last = (b, "conv1")
    conv = getattr(*fold_last)
    if isinstance(conv, nn.Conv2d) and isinstance(b.bn1, nn.BatchNorm2d):
        setattr(fold_last[0], fold_last[1], fuse_conv_bn_eval(conv.eval(), b.bn1.eval()))
        b.bn1 = nn.Identity()
    for blk in net.blocks:
        for i in range(1, _n_convs(blk) + 1):
            fold(blk, f"conv{i}", f"bn{i}")
        if blk.downsample is not None:
            ds = blk.downsample
            for i in range(len(ds) - 1):
                fold(ds, str(i), str(i + 1))
    return net


def require_steps(x: torch.Tensor) -> None:
    if x.ndim != 5:
        raise ValueError(f"SEW-ResNet: expected (T, B, C, H, W) input, got shape {tuple(x.shape)}")
