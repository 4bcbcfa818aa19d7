"""Prediction heads on the decoder's query features (§3.8 Safety Controllers and Decoding).

- Waypoints: a GRU over the L waypoint-query features, its initial state conditioned on the target point
  AND the navigation command (§3.8: "conditioned on the high-level navigational command"; InterFuser's
  default used the target point only), predicting displacements that are summed (InterFuser):

      h_0 = W_0 [tp_x, tp_y, onehot(command)] + b_0,   h_l = GRU(q_l, h_{l-1}),   w_l = sum_{m <= l} W_d h_m + b_d

- Traffic: linear heads on the traffic query: light (4 logits: red, yellow, green, none), stop sign and
  junction (one logit each), as InterFuser.
- Object density map: the Q x Q density queries cover the R x R map, query q owning a P x P patch (P = R / Q);
  every cell (i, j) is decoded by ONE MLP shared by all cells from its query's feature, a learned per-cell
  embedding e_ij and the ego speed v [m/s] (InterFuser concatenates the speed to every density feature):

      M[i, j, :] = W_2 ReLU(W_1 [h_q(i, j), e_ij, v] + b_1) + b_2,    q(i, j) = (floor(i / P), floor(j / P))

  With Q = R and no cell embedding this is InterFuser's per-cell head on 400 queries; Q < R decodes the same
  map from Q^2 queries (the CPU budget). A shared per-cell MLP (not a linear layer emitting a whole patch)
  keeps App. A's balanced loss balanced on every output unit: a patch decoder's per-position units see far
  more positive than negative weight and saturate whole patch positions.
  ``density_decoder: patch_linear`` (ours, the A/B of issue 12) instead maps each query's feature and v by ONE
  linear layer to its whole P x P x 7 patch, so every cell position of a patch has its own weights:

      M[qP + a, q'P + b, :] = W_ab [h_(q, q'), v] + c_ab,    a, b = 0 .. P - 1

  Channel 0 is the probability logit; channels 1..6 are meta values in label units, unbounded (offsets may
  be negative), so no output activation.
- LiDAR-BEV density path (``density_bev: C`` > 0, ours): a small fully convolutional net on the LiDAR BEV
  histogram whose output grid is the density map's own 1 m grid, ADDED to the query head's map:

      F = conv1x1(ReLU(conv3x3)^3(ReLU(conv_{k x k, stride k}(BEV)))),  k = px_per_m * CELL
      M[i, j, :] += F[:, r(i), c(j)],     r(i) = x_far / CELL - 1 - i,
                                          c(j) = (S / (2 px_per_m) - R CELL / 2) / CELL + R - 1 - j

  (BEV row 0 is the farthest, column 0 the leftmost; density row 0 the nearest, column 0 the rightmost).
  Its last conv starts at zero, so the model starts as the query head alone. Why: with 5 x 5 queries on
  6 x 6 LiDAR tokens of 4 m the tiny models did not place objects in 1 m cells (issue 13); a convolution
  that sees the points of each cell at that cell is translation-equivariant and learns it in a few hundred
  steps. The transformer path still adds what the cameras see.
- Focus light path (``light_focus: C`` > 0, ours): a small fully convolutional net on the focus view whose
  global max over positions is ADDED to the traffic query's light logits:

      l = W_l h_traffic + b_l + W_f maxpool_xy(ReLU(conv_3x3)(MaxPool_2(ReLU(conv_3x3)^2(I_focus)))) + b_f

  W_f, b_f start at zero, so the model starts as the query head alone. Why: at a stop line the lit lamp is ~2
  rendered px of the tiny_focus rig's focus view (paper_repro/focus_geometry.py), and the traffic query reads
  it only through stride-16 backbone tokens and one decoder layer (issue 13: fine-tuned on that view, the
  query head's P(green) at a standing green did not move); a max over a full-resolution colour feature map
  sees a small lit blob anywhere in the view. ``light_query: false`` drops the W_l h_traffic + b_l term: the
  path decides alone (the query sees the whole scene, and "standing at a line" says red in the data).
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from idvs.configio import ConfigError
from idvs.data.density import CELL, DENSITY_CHANNELS, DENSITY_R
from idvs.data.labels import LIGHT_STATES
from idvs.models.outputs import ModelOutput
from idvs.sim.types import RoadOption

N_COMMANDS = RoadOption.CHANGELANERIGHT - RoadOption.LEFT + 1  # RoadOption 1..6 (CARLA numbering)
N_LIGHT_CLASSES = len(LIGHT_STATES)  # red, yellow, green, none (idvs.control.perception.TrafficLight)


def command_one_hot(command: torch.Tensor) -> torch.Tensor:
    """(B,) int RoadOption 1..6 -> (B, 6) float one-hot; any other value (VOID = -1) -> all zeros."""
    idx = command.long() - RoadOption.LEFT
    valid = (idx >= 0) & (idx < N_COMMANDS)
    return F.one_hot(idx.clamp(0, N_COMMANDS - 1), N_COMMANDS).float() * valid[:, None].float()


class WaypointGRU(nn.Module):
    """L waypoint-query features -> (B, L, 2) waypoints [m], ego frame (module docstring equation)."""

    def __init__(self, dim: int, hidden: int) -> None:
        super().__init__()
        self.init_state = nn.Linear(2 + N_COMMANDS, hidden)  # W_0: target point [m] + command one-hot
        self.gru = nn.GRU(input_size=dim, hidden_size=hidden, batch_first=True)
        self.delta = nn.Linear(hidden, 2)  # W_d

    def forward(self, queries: torch.Tensor, target_point: torch.Tensor, command: torch.Tensor) -> torch.Tensor:
        cond = torch.cat([target_point.float(), command_one_hot(command)], dim=1)  # (B, 8)
        h0 = self.init_state(cond)[None]  # (1, B, H)
        out, _ = self.gru(queries, h0)  # (B, L, H)
        return torch.cumsum(self.delta(out), dim=1)  # (B, L, 2)


class DensityHead(nn.Module):
    """Q^2 density-query features + ego speed -> (logit (B, R, R), meta (B, R, R, 6)) (module docstring)."""

    def __init__(self, dim: int, grid: int, hidden: int, cell_dim: int, decoder: str = "cell_mlp") -> None:
        super().__init__()
        self.grid, self.patch, self.decoder = grid, DENSITY_R // grid, decoder
        if decoder == "patch_linear":
            self.patch_out = nn.Linear(dim + 1, self.patch * self.patch * DENSITY_CHANNELS)
            return
        self.cell_embed = nn.Parameter(torch.zeros(DENSITY_R, DENSITY_R, cell_dim))  # e_ij
        nn.init.normal_(self.cell_embed, std=1.0)
        self.mlp = nn.Sequential(nn.Linear(dim + cell_dim + 1, hidden), nn.ReLU(inplace=True),
                                 nn.Linear(hidden, DENSITY_CHANNELS))

    def forward(self, queries: torch.Tensor, speed: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        b, q, p = queries.shape[0], self.grid, self.patch
        if self.decoder == "patch_linear":
            v = speed.float().reshape(b, 1, 1).expand(b, q * q, 1)
            m = self.patch_out(torch.cat([queries, v], dim=-1))  # (B, Q^2, P P 7)
            m = m.reshape(b, q, q, p, p, DENSITY_CHANNELS).permute(0, 1, 3, 2, 4, 5)  # (B, Q, P, Q, P, 7)
            m = m.reshape(b, DENSITY_R, DENSITY_R, DENSITY_CHANNELS)
            return m[..., 0], m[..., 1:]
        h = queries.reshape(b, q, q, -1)  # (B, Q, Q, D), query (qi, qj) owns rows qi P .. qi P + P - 1
        h = h.repeat_interleave(p, dim=1).repeat_interleave(p, dim=2)  # (B, R, R, D): h_q(i, j)
        e = self.cell_embed.expand(b, -1, -1, -1)  # (B, R, R, E)
        v = speed.float().reshape(b, 1, 1, 1).expand(b, DENSITY_R, DENSITY_R, 1)
        m = self.mlp(torch.cat([h, e, v], dim=-1))  # (B, R, R, 7)
        return m[..., 0], m[..., 1:]


class BevDensityHead(nn.Module):
    """LiDAR BEV (B, C_in, S, S) -> (logit (B, R, R), meta (B, R, R, 6)) on the density grid (module docstring)."""

    def __init__(self, in_chans: int, channels: int, bev_size: int, px_per_m: float, back_m: float,
                 cell: float = CELL) -> None:
        super().__init__()
        k = px_per_m * cell
        if abs(k - round(k)) > 1e-6 or round(k) < 1:
            raise ConfigError(f"density_bev: px_per_m x cell = {k:g} must be a whole number of BEV pixels")
        k = round(k)
        n = bev_size // k  # output grid (n x n cells of `cell` metres)
        x_far = bev_size / px_per_m - back_m
        rows = x_far / cell - 1 - torch.arange(DENSITY_R)  # r(i)
        cols = (bev_size / (2 * px_per_m) - DENSITY_R * cell / 2) / cell + DENSITY_R - 1 - torch.arange(DENSITY_R)
        if rows.min() < 0 or rows.max() >= n or cols.min() < 0 or cols.max() >= n \
                or (rows - rows.round()).abs().max() > 1e-6 or (cols - cols.round()).abs().max() > 1e-6:
            raise ConfigError(f"density_bev: the {DENSITY_R} x {DENSITY_R} density map ({cell:g} m cells, ahead of "
                              f"the ego) is not a cell-aligned part of the {bev_size} px BEV at {px_per_m:g} px/m, "
                              f"{back_m:g} m behind")
        self.register_buffer("rows", rows.round().long(), persistent=False)
        self.register_buffer("cols", cols.round().long(), persistent=False)
        layers: list[nn.Module] = [nn.Conv2d(in_chans, channels, k, stride=k), nn.ReLU(inplace=True)]
        for _ in range(3):
            layers += [nn.Conv2d(channels, channels, 3, padding=1), nn.ReLU(inplace=True)]
        self.body = nn.Sequential(*layers)
        self.out = nn.Conv2d(channels, DENSITY_CHANNELS, 1)
        nn.init.zeros_(self.out.weight)
        nn.init.zeros_(self.out.bias)

    def forward(self, bev: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        f = self.out(self.body(bev.float()))  # (B, 7, n, n)
        m = f[:, :, self.rows[:, None], self.cols[None, :]].permute(0, 2, 3, 1)  # (B, R, R, 7)
        return m[..., 0], m[..., 1:]


class FocusLightHead(nn.Module):
    """Focus view (B, 3, F, F) -> light logits (B, N_LIGHT_CLASSES), added to the query head's (module docstring).

    ``window`` = (row0, row1, col0, col1): the path reads only that part of the view (where a signal head seen from
    the line falls: configs/model/interfuser_dvs_tiny_focus_window.yaml), so a red tail light or stop-sign plate
    elsewhere is not a red lamp. ``pool`` "max": the global max of the features (a lamp anywhere in the window);
    "max_mean": the global mean beside it (the window's overall look -- dusk, glare -- as context for the max).
    ``opponent`` = (rgb_mean, rgb_std) of the view's normalisation: two colour-opponent channels of the de-normalised
    view, R - max(G, B) and G - R (in [-1, 1]), go in beside the three normalised ones -- a lit red or green lamp of
    1-2 px is a peak of one of them, which a few random 3 x 3 filters on normalised RGB do not find in one epoch."""

    def __init__(self, in_chans: int, channels: int, window: tuple[int, int, int, int] | None = None,
                 pool: str = "max", opponent: tuple[tuple[float, ...], tuple[float, ...]] | None = None) -> None:
        super().__init__()
        if opponent is not None:
            if in_chans != 3:
                raise ConfigError(f"FocusLightHead: opponent channels need an RGB view, got {in_chans} channels")
            self.register_buffer("rgb_mean", torch.tensor(opponent[0], dtype=torch.float32).view(1, 3, 1, 1),
                                 persistent=False)
            self.register_buffer("rgb_std", torch.tensor(opponent[1], dtype=torch.float32).view(1, 3, 1, 1),
                                 persistent=False)
            in_chans += 2
        self.opponent = opponent is not None
        if pool not in ("max", "max_mean"):
            raise ConfigError(f"FocusLightHead: pool must be 'max' or 'max_mean', got {pool!r}")
        if window is not None and not (0 <= window[0] < window[1] and 0 <= window[2] < window[3]):
            raise ConfigError(f"FocusLightHead: window (row0, row1, col0, col1) must be non-empty, got {window}")
        self.window = tuple(int(v) for v in window) if window is not None else None
        self.pool = pool
        self.body = nn.Sequential(nn.Conv2d(in_chans, channels, 3, padding=1), nn.ReLU(inplace=True),
                                  nn.Conv2d(channels, channels, 3, padding=1), nn.ReLU(inplace=True),
                                  nn.MaxPool2d(2),
                                  nn.Conv2d(channels, 2 * channels, 3, padding=1), nn.ReLU(inplace=True))
        self.out = nn.Linear((4 if pool == "max_mean" else 2) * channels, N_LIGHT_CLASSES)
        nn.init.zeros_(self.out.weight)
        nn.init.zeros_(self.out.bias)

    def forward(self, focus: torch.Tensor) -> torch.Tensor:
        f = self.body(self.inputs(focus))
        pooled = f.amax(dim=(2, 3))
        if self.pool == "max_mean":
            pooled = torch.cat([pooled, f.mean(dim=(2, 3))], 1)
        return self.out(pooled)

    def inputs(self, focus: torch.Tensor) -> torch.Tensor:
        """The normalised view -> what the convolutions read: its window, with the opponent channels if set."""
        if self.window is not None:
            r0, r1, c0, c1 = self.window
            if r1 > focus.shape[-2] or c1 > focus.shape[-1]:
                raise ValueError(f"FocusLightHead: window {self.window} outside the {tuple(focus.shape[-2:])} view")
            focus = focus[..., r0:r1, c0:c1]
        focus = focus.float()
        if self.opponent:
            rgb = focus * self.rgb_std + self.rgb_mean  # [0, 1]
            r, g, b = rgb[:, 0:1], rgb[:, 1:2], rgb[:, 2:3]
            focus = torch.cat([focus, r - torch.maximum(g, b), g - r], 1)
        return focus


class Heads(nn.Module):
    """All heads; the decoder hands them its query features by group (and the BEV, with a BEV density path)."""

    def __init__(self, dim: int, density_grid: int, density_hidden: int, density_cell_dim: int,
                 gru_hidden: int, density_decoder: str = "cell_mlp", bev: BevDensityHead | None = None,
                 focus_light: FocusLightHead | None = None, light_query: bool = True) -> None:
        super().__init__()
        self.waypoints = WaypointGRU(dim, gru_hidden)
        self.density = DensityHead(dim, density_grid, density_hidden, density_cell_dim, density_decoder)
        self.density_bev = bev
        if not light_query and focus_light is None:
            raise ConfigError("heads: light_query false needs the focus light path")
        self.light = nn.Linear(dim, N_LIGHT_CLASSES) if light_query else None  # None: the focus path decides alone
        self.focus_light = focus_light
        self.stop_sign = nn.Linear(dim, 1)
        self.junction = nn.Linear(dim, 1)

    def forward(self, density_q: torch.Tensor, traffic_q: torch.Tensor, waypoint_q: torch.Tensor,
                speed: torch.Tensor, target_point: torch.Tensor, command: torch.Tensor,
                lidar: torch.Tensor | None = None, focus: torch.Tensor | None = None) -> ModelOutput:
        """density_q (B, Q^2, D), traffic_q (B, D), waypoint_q (B, L, D) [, LiDAR BEV, focus view] -> raw outputs."""
        logit, meta = self.density(density_q, speed)
        if self.density_bev is not None:
            if lidar is None:
                raise ValueError("heads: the BEV density path needs the LiDAR BEV")
            bev_logit, bev_meta = self.density_bev(lidar)
            logit, meta = logit + bev_logit, meta + bev_meta
        light = self.light(traffic_q) if self.light is not None else 0.0
        if self.focus_light is not None:
            if focus is None:
                raise ValueError("heads: the focus light path needs the focus view")
            light = light + self.focus_light(focus)
        return ModelOutput(waypoints=self.waypoints(waypoint_q, target_point, command),
                           traffic_light=light, stop_sign=self.stop_sign(traffic_q)[:, 0],
                           junction=self.junction(traffic_q)[:, 0], density_logit=logit, density_meta=meta)
