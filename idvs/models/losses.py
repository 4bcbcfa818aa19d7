"""Training loss (§3.10 Loss Functions, App. A Loss Function Design), default weights from §4.2.

Total (App. A's L = lambda_pt L_pt + lambda_map L_map + lambda_tf L_tf, with the paper's lambda names):

    L = lambda_wp L_wp + lambda_traffic L_map + lambda_cls L_tf,   L_tf = w_l L_light + w_s L_stop + w_j L_junction

Every term is computed per sample and averaged over the batch (B samples). ``LossConfig.waypoint_form`` /
``density_form`` = "interfuser" switch to InterFuser's code (``WaypointL1Loss`` / ``MVTL1Loss``) where it
differs from App. A; "paper" (App. A) is the default.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F

from idvs.data.dataset import Sample
from idvs.data.density import DensityChannel
from idvs.models.config import LossConfig
from idvs.models.outputs import ModelOutput
from idvs.sim.geometry import wrap_angle

# InterFuser's WaypointL1Loss per-step weights (decaying, sum 1), used by waypoint_form "interfuser"
INTERFUSER_WAYPOINT_WEIGHTS = (0.1407, 0.1335, 0.1259, 0.1178, 0.1090, 0.0995, 0.0890, 0.0771, 0.0629, 0.0445)
INTERFUSER_INVALID_WAYPOINT = 1000.0  # [m] InterFuser masks targets >= this as invalid


def waypoint_loss(pred: torch.Tensor, target: torch.Tensor, form: str = "paper") -> torch.Tensor:
    """Waypoint loss L_pt (App. A "Waypoint loss function"), (B, L, 2) each [m].

    paper:      L_pt = (1/B) sum_b sum_{l=1..L} || w_bl - w^p_bl ||_1      (L1 norm summed over L and x, y)
    interfuser: (1/L) sum_l c_l * mean_{b, xy} |w_bl - w^p_bl|, c = INTERFUSER_WAYPOINT_WEIGHTS, targets
                >= 1000 m masked (InterFuser's WaypointL1Loss)
    """
    if form == "paper":
        return (pred - target).abs().sum(dim=(1, 2)).mean()
    valid = target < INTERFUSER_INVALID_WAYPOINT
    err = ((pred - target).abs() * valid).mean(dim=(0, 2))  # (L,)
    c = torch.tensor(INTERFUSER_WAYPOINT_WEIGHTS, dtype=err.dtype, device=err.device)[: err.shape[0]]
    return (err * c).mean()


def _masked_mean(x: torch.Tensor, mask: torch.Tensor, dims: tuple[int, ...]) -> torch.Tensor:
    """sum(x * mask) / count(mask) over `dims`; 0 where the mask is empty (an empty sum contributes nothing)."""
    m = mask.to(x.dtype)
    return (x * m).sum(dim=dims) / m.sum(dim=dims).clamp(min=1.0)


def _cell_error(logit: torch.Tensor, y: torch.Tensor, prob: str) -> torch.Tensor:
    """Per-cell existence error: |y - sigmoid(logit)| (App. A, "l1") or BCE(sigmoid(logit), y) ("bce")."""
    if prob == "bce":
        return F.binary_cross_entropy_with_logits(logit, y, reduction="none")
    return (y - torch.sigmoid(logit)).abs()


def heading_error(pred: torch.Tensor, target: torch.Tensor, heading: str = "direction") -> torch.Tensor:
    """The angle between two headings, |wrap(pred - target)| in [0, pi] (wrap into [-pi, pi)); with
    `heading` "axis" the angle between two box axes, |wrap(2 (pred - target))| / 2 in [0, pi / 2] [rad]."""
    if heading == "axis":
        return wrap_angle(2.0 * (pred - target)).abs() / 2.0
    return wrap_angle(pred - target).abs()


def meta_error(meta: torch.Tensor, target: torch.Tensor, heading: str = "direction") -> torch.Tensor:
    """(B, R, R, 6) per-channel |M_k - M^_k| of the meta channels, the heading's as ``heading_error``."""
    err = (target[..., DensityChannel.OFFSET_X:] - meta).abs()
    h = DensityChannel.HEADING - DensityChannel.OFFSET_X
    return torch.cat([err[..., :h], heading_error(meta[..., h:h + 1], target[..., DensityChannel.HEADING:
                                                                            DensityChannel.HEADING + 1], heading),
                      err[..., h + 1:]], dim=-1)


def density_loss(logit: torch.Tensor, meta: torch.Tensor, target: torch.Tensor, pos_threshold: float = 0.5,
                 prob: str = "l1", balance: str = "per_map", pos_weight: float = 4.0,
                 prob_weight: float = 20.0, heading: str = "direction") -> dict[str, torch.Tensor]:
    """Object density loss L_map = L_prob + L_meta (App. A "Object density loss function"), per map.

    logit (B, R, R), meta (B, R, R, 6) [label units], target (B, R, R, 7) (idvs.data.density layout);
    M_ij0 = sigmoid(logit_ij) the predicted probability, positives = cells whose label prob > pos_threshold
    (App. A's indicator [M_ij0 = 1]; labels are 0 / 1), C_1 / C_0 = positive / negative counts per map:

        L^0_prob = (1/C_0) sum_ij 1[neg] |M_ij0 - M^_ij0|,      L^1_prob = (1/C_1) sum_ij 1[pos] |M_ij0 - M^_ij0|
        L_prob   = (L^0_prob + L^1_prob) / 2
        L_meta   = (1/C_1) sum_ij 1[pos] sum_{k=1..6} |M_ijk - M^_ijk|     (summed over the 6 channels, / C_1)

    The heading channel's |.| is the angle between the two headings, |wrap(M - M^)| with wrap into
    [-pi, pi) (``heading_error``): an oncoming car is labelled +pi or -pi alike, and a plain L1 regresses it
    to their median, a car turned ~40 deg into the ego's lane (measured closed loop, issue 13). `heading`
    "axis" (ours) compares box axes instead (period pi): a car seen from behind or from the front is one
    target, so no circular median between the two turns a box across the lane.

    C_1 = 0 (no object in the map): L^1_prob = L_meta = 0 for that map (empty sums; L_prob = L^0_prob / 2,
    as InterFuser's 0.5 / 0.5 weights stay fixed); likewise L^0_prob = 0 when C_0 = 0. Averaged over the batch.
    `prob` "bce" puts -[y log M + (1 - y) log(1 - M)] in place of |M - M^| in both L^0 and L^1 (ours).

    `balance` "pos_weight" (ours) replaces L_prob by one weighted mean over the R x R cells (w = pos_weight,
    k = prob_weight):

        L_prob = k (1 / R^2) sum_ij (w 1[pos] + 1[neg]) e_ij,      e = |M - M^| ("l1") or BCE ("bce")

    With "bce" the minimiser is M = w P / (w P + 1 - P) for a cell whose object posterior is P (calibrated up
    to w), where the per-map balance's is M = 1 for any P > C_1 / (C_0 + C_1) with "l1". The logged
    prob0 / prob1 stay the per-map means of e.
    """
    y = target[..., DensityChannel.PROB]
    pos = y > pos_threshold
    err = _cell_error(logit, y, prob)  # (B, R, R)
    prob0 = _masked_mean(err, ~pos, (1, 2))  # (B,)
    prob1 = _masked_mean(err, pos, (1, 2))
    if balance == "pos_weight":
        w = torch.where(pos, torch.full_like(err, pos_weight), torch.ones_like(err))
        prob = prob_weight * (w * err).mean(dim=(1, 2))
    else:
        prob = 0.5 * (prob0 + prob1)
    meta_err = meta_error(meta, target, heading).sum(-1)  # (B, R, R) summed over 6 channels
    meta_l = _masked_mean(meta_err, pos, (1, 2))
    return {"map": (prob + meta_l).mean(), "prob": prob.mean(), "prob0": prob0.mean(), "prob1": prob1.mean(),
            "meta": meta_l.mean()}


def density_loss_interfuser(logit: torch.Tensor, meta: torch.Tensor, target: torch.Tensor,
                            pos_threshold: float = 0.01) -> dict[str, torch.Tensor]:
    """InterFuser's MVTL1Loss: cells pooled over the whole batch (not per map), meta as a mean over
    (positive cells x channels 1..5), the speed channel's L1 returned separately:

        L_map = 0.5 * (0.5 L^0 + 0.5 L^1) + 0.5 * mean_{pos, k=1..5} |M_k - M^_k|,  L_speed = mean_pos |M_6 - M^_6|
    """
    p = torch.sigmoid(logit)
    y = target[..., DensityChannel.PROB]
    pos = y > pos_threshold
    err = (y - p).abs()
    all_dims = (0, 1, 2)
    prob0, prob1 = _masked_mean(err, ~pos, all_dims), _masked_mean(err, pos, all_dims)
    prob = 0.5 * prob0 + 0.5 * prob1
    m_err = (target[..., DensityChannel.OFFSET_X:] - meta).abs()  # (B, R, R, 6)
    meta_l = _masked_mean(m_err[..., :-1].mean(-1), pos, all_dims)  # OFFSET_X .. WIDTH
    speed = _masked_mean(m_err[..., -1], pos, all_dims)  # SPEED
    return {"map": 0.5 * prob + 0.5 * meta_l, "prob": prob, "prob0": prob0, "prob1": prob1, "meta": meta_l,
            "speed": speed}


def traffic_loss(out: ModelOutput, batch: Sample, cfg: LossConfig | None = None) -> dict[str, torch.Tensor]:
    """Traffic information terms (App. A "Traffic information loss function"), each a batch mean:

        L_light    = -sum_c y_c log softmax(z)_c           (cross-entropy over red / yellow / green / none,
                                                           y the one-hot label)
        L_stop     = BCE(sigmoid(z_s), y_s),   L_junction = BCE(sigmoid(z_j), y_j)

    With ``cfg.light_standing_class_weight`` (ours) L_light is the weighted mean sum_i w_i CE_i / sum_i w_i, w_i =
    sum_c y_ic W_c for a frame standing (speed < ``light_standing_speed``), 1 otherwise; all W_c = 1 is the plain mean.
    """
    ce = -(batch.traffic_light * F.log_softmax(out.traffic_light, dim=-1)).sum(-1)
    cw = (1.0, 1.0, 1.0, 1.0) if cfg is None else cfg.light_standing_class_weight
    if all(w == 1.0 for w in cw):
        light = ce.mean()
    else:
        standing = batch.speed.reshape(-1) < cfg.light_standing_speed
        w_cls = (batch.traffic_light * ce.new_tensor(cw)).sum(-1)
        w = torch.where(standing, w_cls, torch.ones_like(w_cls))
        light = (w * ce).sum() / w.sum().clamp_min(1e-12)
    stop = F.binary_cross_entropy_with_logits(out.stop_sign, batch.stop_sign.float())
    junction = F.binary_cross_entropy_with_logits(out.junction, batch.junction.float())
    return {"light": light, "stop": stop, "junction": junction}


def compute_losses(out: ModelOutput, batch: Sample, cfg: LossConfig) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
    """The total loss (module docstring) and its detached terms for logging.

    Terms: ``loss`` (total), ``wp``, ``map``, ``prob``, ``prob0``, ``prob1``, ``meta``, ``tf``, ``light``,
    ``stop``, ``junction`` (+ ``speed`` with density_form "interfuser", weighted by ``speed_weight``), and every
    term of ``out.aux_losses`` (added to the total as given).
    """
    wp = waypoint_loss(out.waypoints, batch.waypoints, cfg.waypoint_form)
    if cfg.density_form == "paper":
        dens = density_loss(out.density_logit, out.density_meta, batch.density, cfg.density_pos_threshold,
                            cfg.density_prob, cfg.density_balance, cfg.density_pos_weight, cfg.density_prob_weight,
                            cfg.density_heading)
    else:
        dens = density_loss_interfuser(out.density_logit, out.density_meta, batch.density, cfg.density_pos_threshold)
    tf = traffic_loss(out, batch, cfg)
    l_tf = cfg.light_weight * tf["light"] + cfg.stop_weight * tf["stop"] + cfg.junction_weight * tf["junction"]
    total = cfg.lambda_wp * wp + cfg.lambda_traffic * dens["map"] + cfg.lambda_cls * l_tf
    if "speed" in dens:
        total = total + cfg.speed_weight * dens["speed"]
    aux = out.aux_losses or {}
    for v in aux.values():
        total = total + v
    terms = {"loss": total, "wp": wp, **dens, "tf": l_tf, **tf, **aux}
    return total, {k: v.detach() for k, v in terms.items()}
