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
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from idvs.data.density import DENSITY_CHANNELS, DENSITY_R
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


class Heads(nn.Module):
    """All heads; the decoder hands them its query features by group."""

    def __init__(self, dim: int, density_grid: int, density_hidden: int, density_cell_dim: int,
                 gru_hidden: int, density_decoder: str = "cell_mlp") -> None:
        super().__init__()
        self.waypoints = WaypointGRU(dim, gru_hidden)
        self.density = DensityHead(dim, density_grid, density_hidden, density_cell_dim, density_decoder)
        self.light = nn.Linear(dim, N_LIGHT_CLASSES)
        self.stop_sign = nn.Linear(dim, 1)
        self.junction = nn.Linear(dim, 1)

    def forward(self, density_q: torch.Tensor, traffic_q: torch.Tensor, waypoint_q: torch.Tensor,
                speed: torch.Tensor, target_point: torch.Tensor, command: torch.Tensor,
                ) -> ModelOutput:
        """density_q (B, Q^2, D), traffic_q (B, D), waypoint_q (B, L, D) -> raw outputs."""
        logit, meta = self.density(density_q, speed)
        return ModelOutput(waypoints=self.waypoints(waypoint_q, target_point, command),
                           traffic_light=self.light(traffic_q), stop_sign=self.stop_sign(traffic_q)[:, 0],
                           junction=self.junction(traffic_q)[:, 0], density_logit=logit, density_meta=meta)
