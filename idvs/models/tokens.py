"""Tokenisation (§3.7 Tokenization and Transformer Encoder): feature maps -> one token sequence.

For every configured source s (a Sample field: ``rgb_front`` ... ``lidar`` ... ``dvs_right``) with backbone
feature map F_s and its projection X_s = Conv1x1_m(F_s) in R^{D x h x w} (one 1x1 conv per backbone m,
shared by that backbone's views):

    spatial tokens  t_{s,ij} = X_s[:, i, j] + PE_2d(i, j) + e_s           (h * w tokens, row-major)
    global token    g_s      = mean_ij X_s[:, i, j] + e^glob_s             (1 token, InterFuser's global_embed)

with e_s, e^glob_s learned per-source embeddings and PE_2d the sinusoidal encoding below. The sequence is
[t_{s0}, g_{s0}, t_{s1}, g_{s1}, ...] in ``ModelConfig.sources`` order; ``TokenLayout`` records where each
source's tokens sit, computed from the real feature-map sizes (InterFuser hard-coded 151 tokens).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import torch
from torch import nn

PE_TEMPERATURE = 10000.0  # §3.3 Positional Encoding (Vaswani et al.)


def modality(source: str) -> str:
    """Backbone of a source: ``rgb_front`` -> ``rgb``, ``dvs_left`` -> ``dvs``, ``lidar`` -> ``lidar``."""
    return source.split("_", 1)[0]


def sine_position_encoding(h: int, w: int, dim: int, normalize: bool = True) -> torch.Tensor:
    """2-D sinusoidal positional encoding (§3.3 Positional Encoding), (h * w, dim), row-major.

    Per axis (d = dim / 2 channels each, rows first then columns; DETR's / InterFuser's PositionEmbeddingSine):

        PE(pos, 2i) = sin(pos' / 10000^(2i / d)),   PE(pos, 2i + 1) = cos(pos' / 10000^(2i / d))

    with pos' = (pos + 1) / n * 2 pi when `normalize` (positions relative to the map's extent n, InterFuser),
    else pos' = pos + 1.
    """
    d = dim // 2
    ys = torch.arange(1, h + 1, dtype=torch.float64)
    xs = torch.arange(1, w + 1, dtype=torch.float64)
    if normalize:
        ys, xs = ys / h * 2 * math.pi, xs / w * 2 * math.pi
    freq = PE_TEMPERATURE ** (2 * (torch.arange(d, dtype=torch.float64) // 2) / d)  # (d,)

    def axis(p: torch.Tensor) -> torch.Tensor:  # (n,) -> (n, d): sin on even, cos on odd channels
        a = p[:, None] / freq
        return torch.where(torch.arange(d) % 2 == 0, a.sin(), a.cos())

    py, px = axis(ys), axis(xs)  # (h, d), (w, d)
    pe = torch.cat([py[:, None, :].expand(h, w, d), px[None, :, :].expand(h, w, d)], dim=-1)  # (h, w, dim)
    return pe.reshape(h * w, dim).float()


@dataclass(frozen=True)
class SourceTokens:
    """Where one source's tokens sit: spatial tokens [start, start + h w), its global token at start + h w."""

    name: str  # Sample field, e.g. "dvs_front"
    start: int
    grid: tuple[int, int]  # (h, w) of the feature map

    @property
    def n_spatial(self) -> int:
        return self.grid[0] * self.grid[1]

    @property
    def global_index(self) -> int:
        return self.start + self.n_spatial

    @property
    def stop(self) -> int:
        return self.start + self.n_spatial + 1


@dataclass(frozen=True)
class TokenLayout:
    """The encoder's token sequence, derived from the configured sources and their feature-map sizes."""

    sources: tuple[SourceTokens, ...]

    @staticmethod
    def from_grids(grids: Mapping[str, tuple[int, int]]) -> TokenLayout:
        """`grids`: source -> (h, w), in token order."""
        out, start = [], 0
        for name, (h, w) in grids.items():
            out.append(SourceTokens(name, start, (int(h), int(w))))
            start += int(h) * int(w) + 1
        return TokenLayout(tuple(out))

    @property
    def n_tokens(self) -> int:
        return self.sources[-1].stop if self.sources else 0

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(s.name for s in self.sources)

    def __getitem__(self, name: str) -> SourceTokens:
        for s in self.sources:
            if s.name == name:
                return s
        raise KeyError(f"no source '{name}' in the token layout {self.names}")

    def describe(self) -> str:
        parts = [f"{s.name} {s.grid[0]}x{s.grid[1]}+1" for s in self.sources]
        return f"{self.n_tokens} tokens: " + ", ".join(parts)


class Tokenizer(nn.Module):
    """Projected feature maps -> (B, N, D) tokens (module docstring has the equations)."""

    def __init__(self, sources: tuple[str, ...], in_channels: Mapping[str, int], dim: int) -> None:
        """`in_channels`: backbone (``rgb`` / ``lidar`` / ``dvs``) -> channels of its feature map."""
        super().__init__()
        self.sources, self.dim = tuple(sources), dim
        self.proj = nn.ModuleDict({m: nn.Conv2d(c, dim, kernel_size=1) for m, c in in_channels.items()})
        # e_s and e^glob_s keyed by source, so a checkpoint of another view set loads the shared ones
        self.source_embed = nn.ParameterDict({s: nn.Parameter(torch.zeros(dim)) for s in sources})
        self.global_embed = nn.ParameterDict({s: nn.Parameter(torch.zeros(dim)) for s in sources})
        for p in [*self.source_embed.values(), *self.global_embed.values()]:
            nn.init.trunc_normal_(p, std=0.02)
        self._pe: dict[tuple, torch.Tensor] = {}  # (h, w, device, dtype) -> (h w, D), not state

    def position_encoding(self, h: int, w: int, like: torch.Tensor) -> torch.Tensor:
        key = (h, w, like.device, like.dtype)
        if key not in self._pe:
            self._pe[key] = sine_position_encoding(h, w, self.dim).to(like.device, like.dtype)
        return self._pe[key]

    def forward(self, features: Mapping[str, torch.Tensor]) -> tuple[torch.Tensor, TokenLayout]:
        """`features`: source -> its backbone's feature map (B, C_m, h, w), for every configured source."""
        tokens, grids = [], {}
        for name in self.sources:
            x = self.proj[modality(name)](features[name])  # (B, D, h, w)
            h, w = int(x.shape[-2]), int(x.shape[-1])
            pos = self.position_encoding(h, w, x) + self.source_embed[name]  # (hw, D)
            spatial = x.flatten(2).transpose(1, 2) + pos  # (B, hw, D)
            glob = x.mean(dim=(2, 3)) + self.global_embed[name]  # (B, D)
            tokens += [spatial, glob[:, None, :]]
            grids[name] = (h, w)
        return torch.cat(tokens, dim=1), TokenLayout.from_grids(grids)  # (B, N, D)
