"""Asynchronous Fusion Transformer (§5 Future Architecture): spike features of every time bin become tokens that
carry where and when they come from, and meet the frame sensors' tokens in one attention.

Source encoding of a token from sensor s (type tau_s in {rgb, lidar, dvs}, camera pose p_s = (x, y, z) [m] and
yaw psi_s [rad] in the ego frame) observed dt [s] before the frame (dt <= 0; 0 for RGB / LiDAR tokens):

    E(s, dt) = e_type[tau_s] + W_pose [x, y, z, cos psi, sin psi] + W_time phi(dt / W)

with W the window [s] and phi the time features (``time_dim`` k of them):

    time2vec  phi_0(u) = w_0 u + b_0,  phi_i(u) = sin(w_i u + b_i)          (Kazemi et al. 2019, learned w, b)
    sine      phi_2i(u) = sin(u / 10000^(2i / k)),  phi_2i+1(u) = cos(...)  (fixed)

Event tokens, per DVS view v and bin k (spike map F_vk of the SEW-ResNet, (C, h, w)):

    z_vk,ij = W_ev F_vk[:, i, j] + PE_2d(i, j) + E(v, dt_k)      (one 1x1 projection W_ev for every view and bin)

Slow tokens: ``idvs.models.tokens.Tokenizer`` on the RGB / LiDAR feature maps (its positional and per-source
embeddings) + E(s, 0). Fusion: ``aft_layers`` post-norm transformer encoder layers over the joint sequence
[slow; fast], so every token's attention over frame and event tokens depends on its own content and the
others' (the per-context weighting); the memory then goes to idvs's query decoder.

Between frames, ``forward(..., upto=k)`` uses only the event tokens of bins < k: the outputs after bin k - 1
with the last frame's slow tokens cached, and no look-ahead (the SNN itself is causal in time).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import torch
from torch import nn

from idvs.models.tokens import sine_position_encoding

SENSOR_TYPES = ("rgb", "lidar", "dvs")
POSE_FEATURES = 5  # x, y, z, cos yaw, sin yaw


class Time2Vec(nn.Module):
    """phi(u) = [w_0 u + b_0, sin(w_i u + b_i)], (n,) -> (n, k)."""

    def __init__(self, k: int) -> None:
        super().__init__()
        self.w = nn.Parameter(torch.randn(k) * math.pi)
        self.b = nn.Parameter(torch.zeros(k))

    def forward(self, u: torch.Tensor) -> torch.Tensor:
        a = u[:, None] * self.w + self.b
        return torch.cat([a[:, :1], torch.sin(a[:, 1:])], dim=1)


class SineTime(nn.Module):
    """Fixed sinusoidal features of u, (n,) -> (n, k)."""

    def __init__(self, k: int) -> None:
        super().__init__()
        freq = 10000.0 ** (torch.arange(k // 2, dtype=torch.float32) * 2 / k)
        self.register_buffer("freq", freq, persistent=False)

    def forward(self, u: torch.Tensor) -> torch.Tensor:
        a = u[:, None] / self.freq
        return torch.stack([a.sin(), a.cos()], dim=-1).flatten(1)


class SourceEncoding(nn.Module):
    """E(s, dt) of the module docstring: (type index, pose (5,), dt (n,) [s]) -> (n, D)."""

    def __init__(self, dim: int, time_encoding: str, time_dim: int, window_s: float) -> None:
        super().__init__()
        self.type_embed = nn.Embedding(len(SENSOR_TYPES), dim)
        nn.init.trunc_normal_(self.type_embed.weight, std=0.02)
        self.pose = nn.Linear(POSE_FEATURES, dim)
        self.time_features = Time2Vec(time_dim) if time_encoding == "time2vec" else SineTime(time_dim)
        self.time = nn.Linear(time_dim, dim)
        self.window_s = window_s

    def forward(self, sensor_type: str, pose: torch.Tensor, dt: torch.Tensor) -> torch.Tensor:
        t = torch.tensor(SENSOR_TYPES.index(sensor_type), device=dt.device)
        e = self.type_embed(t) + self.pose(pose.to(dt.device))  # (D,)
        return e + self.time(self.time_features(dt / self.window_s))  # (n, D)


def pose_features(x: float, y: float, z: float, yaw_deg: float) -> torch.Tensor:
    """(5,) [x, y, z, cos yaw, sin yaw] of a sensor mounted at (x, y, z) [m] with yaw [deg] (the rig's)."""
    a = math.radians(yaw_deg)
    return torch.tensor([x, y, z, math.cos(a), math.sin(a)], dtype=torch.float32)


class AsyncFusionTransformer(nn.Module):
    """Slow tokens + per-bin spike maps -> fused memory (B, N, D) (module docstring)."""

    def __init__(self, spike_channels: int, dim: int, heads: int, layers: int, ffn_mult: int, dropout: float,
                 poses: Mapping[str, torch.Tensor], time_encoding: str, time_dim: int, window_s: float) -> None:
        """`poses`: source (``rgb_front`` ... ``lidar``, ``dvs_front`` ...) -> pose features (5,)."""
        super().__init__()
        self.dim = dim
        self.event_proj = nn.Conv2d(spike_channels, dim, kernel_size=1)
        self.source = SourceEncoding(dim, time_encoding, time_dim, window_s)
        for name, p in poses.items():
            self.register_buffer(f"pose_{name}", p.clone(), persistent=False)
        layer = nn.TransformerEncoderLayer(dim, heads, dim * ffn_mult, dropout, activation="gelu", batch_first=True)
        self.layers = nn.TransformerEncoder(layer, layers, enable_nested_tensor=False)
        self._pe: dict[tuple, torch.Tensor] = {}

    def pose(self, source: str) -> torch.Tensor:
        return getattr(self, f"pose_{source}")

    def slow_encoding(self, layout_sources: list[tuple[str, int]], like: torch.Tensor) -> torch.Tensor:
        """(N_slow, D): E(s, 0) for each slow token; `layout_sources`: (source, token count) in sequence order."""
        zero = torch.zeros(1, device=like.device, dtype=like.dtype)
        parts = [self.source(s.split("_", 1)[0], self.pose(s), zero).expand(n, -1) for s, n in layout_sources]
        return torch.cat(parts, dim=0)

    def event_tokens(self, spikes: Mapping[str, torch.Tensor], dt: torch.Tensor, upto: int | None = None,
                     ) -> torch.Tensor:
        """`spikes`: DVS source -> (T, B, C, h, w); `dt` (T,) [s] -> (B, sum_v k h w, D) tokens of bins < upto,
        ordered by bin, then view, then position."""
        k = dt.shape[0] if upto is None else upto
        per_view = []
        for name, f in spikes.items():
            t, b = f.shape[:2]
            x = self.event_proj(f[:k].flatten(0, 1))  # (k B, D, h, w): one projection for all bins
            h, w = int(x.shape[-2]), int(x.shape[-1])
            key = (h, w, x.device, x.dtype)
            if key not in self._pe:
                self._pe[key] = sine_position_encoding(h, w, self.dim).to(x.device, x.dtype)
            enc = self.source("dvs", self.pose(name), dt[:k].to(x.dtype))  # (k, D)
            x = x.flatten(2).transpose(1, 2).unflatten(0, (k, b))  # (k, B, h w, D)
            per_view.append(x + self._pe[key] + enc[:, None, None, :])
        return torch.cat(per_view, dim=2).transpose(0, 1).flatten(1, 2)  # (B, k * sum_v h w, D)

    def forward(self, slow: torch.Tensor, slow_enc: torch.Tensor, spikes: Mapping[str, torch.Tensor],
                dt: torch.Tensor, upto: int | None = None) -> torch.Tensor:
        """slow (B, N_s, D) tokens, slow_enc (N_s, D) -> memory (B, N_s + N_fast, D)."""
        fast = self.event_tokens(spikes, dt, upto)
        return self.layers(torch.cat([slow + slow_enc, fast], dim=1))
