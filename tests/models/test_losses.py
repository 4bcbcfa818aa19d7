"""Loss equations (App. A) against hand-computed values on a small synthetic batch."""

from __future__ import annotations

import math

import pytest
import torch

from idvs.data.density import DENSITY_R
from idvs.models.config import LossConfig
from idvs.models.inputs import random_batch
from idvs.models.losses import (
    INTERFUSER_WAYPOINT_WEIGHTS,
    compute_losses,
    density_loss,
    density_loss_interfuser,
    traffic_loss,
    waypoint_loss,
)
from idvs.models.outputs import ModelOutput
from tests.models.conftest import MICRO_SHAPES

A, B = (3, 4), (10, 17)  # the two object cells of map 0; map 1 has none (C_1 = 0)
META_A = [0.1, -0.2, 0.5, 4.0, 2.0, 3.0]  # |.| sum 9.8, offsets may be negative
META_B = [-0.3, 0.4, -1.0, 0.8, 0.8, 1.5]  # |.| sum 4.8


def _logit(p: float) -> float:
    return math.log(p / (1 - p))


def _example() -> tuple[ModelOutput, object]:
    batch = random_batch(MICRO_SHAPES, 2)
    dens = torch.zeros(2, DENSITY_R, DENSITY_R, 7)
    dens[0, A[0], A[1]] = torch.tensor([1.0, *META_A])
    dens[0, B[0], B[1]] = torch.tensor([1.0, *META_B])
    batch.density = dens
    logit = torch.full((2, DENSITY_R, DENSITY_R), _logit(0.2))  # negatives predicted at p = 0.2
    logit[0, A[0], A[1]], logit[0, B[0], B[1]] = _logit(0.6), _logit(0.9)
    meta = torch.full((2, DENSITY_R, DENSITY_R, 6), 100.0)  # garbage on negative cells: must not count
    meta[0, A[0], A[1]] = 0.0
    meta[0, B[0], B[1]] = 0.0
    wp = torch.zeros(2, 10, 2)
    batch.waypoints = wp.clone()
    wp[0, 0] = torch.tensor([1.0, -2.0])  # map 0: one waypoint off by (1, -2): L1 = 3
    wp[1] += 0.5  # map 1: every waypoint off by (0.5, 0.5): L1 = 10
    batch.traffic_light = torch.tensor([[1.0, 0, 0, 0], [0, 0, 1.0, 0]])
    batch.stop_sign = torch.tensor([1.0, 1.0])
    batch.junction = torch.tensor([0.0, 0.0])
    out = ModelOutput(waypoints=wp, traffic_light=torch.zeros(2, 4), stop_sign=torch.zeros(2),
                      junction=torch.full((2,), math.log(3.0)), density_logit=logit, density_meta=meta)
    return out, batch


def test_waypoint_l1_sum_over_steps_mean_over_batch():
    out, batch = _example()
    assert waypoint_loss(out.waypoints, batch.waypoints).item() == pytest.approx((3.0 + 10.0) / 2)


def test_waypoint_interfuser_form():
    out, batch = _example()
    step = torch.tensor([1.0] + [0.25] * 9)  # mean over (batch, x, y) of |error| per step
    expect = (step * torch.tensor(INTERFUSER_WAYPOINT_WEIGHTS)).mean().item()
    assert waypoint_loss(out.waypoints, batch.waypoints, "interfuser").item() == pytest.approx(expect)
    target = batch.waypoints.clone()
    target[1, 5:] = 2000.0  # invalid targets (>= 1000 m) are masked
    assert torch.isfinite(waypoint_loss(out.waypoints, target, "interfuser"))


def test_balanced_density_loss():
    out, batch = _example()
    d = density_loss(out.density_logit, out.density_meta, batch.density)
    # map 0: L0 = 0.2 (398 negatives at 0.2), L1 = (0.4 + 0.1) / 2 = 0.25 -> L_prob = 0.225
    # map 1: L0 = 0.2, no positives: L1 = 0 -> L_prob = 0.1  (an unbalanced mean would give ~0.2)
    assert d["prob0"].item() == pytest.approx(0.2)
    assert d["prob1"].item() == pytest.approx(0.25 / 2)
    assert d["prob"].item() == pytest.approx((0.225 + 0.1) / 2)
    # meta on positives only, summed over 6 channels, / C_1: map 0 (9.8 + 4.8) / 2 = 7.3, map 1 (C_1 = 0): 0
    assert d["meta"].item() == pytest.approx(7.3 / 2)
    assert d["map"].item() == pytest.approx(((0.225 + 7.3) + (0.1 + 0.0)) / 2)


def test_balanced_density_loss_bce_form():
    out, batch = _example()
    d = density_loss(out.density_logit, out.density_meta, batch.density, prob="bce")
    # negatives at M = 0.2: -log(0.8); the two positives at M = 0.6 and 0.9: -log 0.6, -log 0.9
    neg, pos = -math.log(0.8), (-math.log(0.6) - math.log(0.9)) / 2
    assert d["prob0"].item() == pytest.approx(neg, rel=1e-5)
    assert d["prob1"].item() == pytest.approx(pos / 2, rel=1e-5)  # map 1 has no positives: 0
    assert d["prob"].item() == pytest.approx((0.5 * (neg + pos) + 0.5 * neg) / 2, rel=1e-5)
    assert d["meta"].item() == pytest.approx(7.3 / 2)  # meta term unchanged


def test_density_loss_without_any_object_is_finite():
    out, batch = _example()
    batch.density.zero_()
    d = density_loss(out.density_logit, out.density_meta, batch.density)
    assert d["prob1"].item() == 0.0 and d["meta"].item() == 0.0
    map0 = 0.5 * (398 * 0.2 + 0.6 + 0.9) / 400  # the former positives are now negatives
    assert d["prob"].item() == pytest.approx((map0 + 0.1) / 2)


def test_density_interfuser_form_pools_the_batch():
    out, batch = _example()
    d = density_loss_interfuser(out.density_logit, out.density_meta, batch.density)
    assert d["prob"].item() == pytest.approx(0.5 * 0.2 + 0.5 * 0.25)
    assert d["meta"].item() == pytest.approx((1.36 + 0.66) / 2)  # mean over 5 channels, then cells
    assert d["speed"].item() == pytest.approx((3.0 + 1.5) / 2)
    assert d["map"].item() == pytest.approx(0.5 * 0.225 + 0.5 * 1.01)


def test_total_and_logged_terms():
    out, batch = _example()
    total, terms = compute_losses(out, batch, LossConfig())
    light, stop, junction = math.log(4), math.log(2), math.log(4)  # CE of uniform logits, BCE(0.5, 1), BCE(0.75, 0)
    assert terms["light"].item() == pytest.approx(light)
    assert terms["stop"].item() == pytest.approx(stop)
    assert terms["junction"].item() == pytest.approx(junction)
    expect = 0.2 * 6.5 + 0.5 * 3.8125 + 0.1 * (light + stop + junction)  # lambda_wp, lambda_traffic, lambda_cls
    assert total.item() == pytest.approx(expect)
    assert terms["loss"].item() == pytest.approx(expect)
    assert all(not t.requires_grad for t in terms.values())
    cfg = LossConfig(light_weight=2.0, stop_weight=0.0, junction_weight=0.5)
    total2, _ = compute_losses(out, batch, cfg)
    assert total2.item() == pytest.approx(0.2 * 6.5 + 0.5 * 3.8125 + 0.1 * (2 * light + 0.5 * junction))


def test_gradient_flows_to_logits():
    out, batch = _example()
    out.density_logit.requires_grad_(True)
    out.density_meta.requires_grad_(True)
    total, _ = compute_losses(out, batch, LossConfig())
    total.backward()
    g = out.density_meta.grad
    assert g[1].abs().sum() == 0 and g[0, A[0], A[1]].abs().sum() > 0  # meta gradient only on positives
    assert out.density_logit.grad[0, A[0], A[1]] < 0  # push the positive's probability up


def test_patch_linear_density_decoder_places_each_patch_under_its_query():
    from idvs.models.heads import DensityHead

    q, dim = 5, 8
    head = DensityHead(dim, q, hidden=4, cell_dim=0, decoder="patch_linear")
    p = DENSITY_R // q
    with torch.no_grad():
        head.patch_out.weight.zero_()
        head.patch_out.bias.zero_()
        w = head.patch_out.weight.view(p, p, 7, dim + 1)
        b = head.patch_out.bias.view(p, p, 7)
        w[:, :, 0, 0] = 100.0  # logit = 100 * (query index) + 10 * a + b for cell (a, b) of the patch
        b[:, :, 0] = torch.arange(p)[:, None] * 10.0 + torch.arange(p)[None, :]
    feats = torch.zeros(1, q * q, dim)
    feats[0, :, 0] = torch.arange(q * q, dtype=torch.float32)
    logit, meta = head(feats, torch.zeros(1))
    assert logit.shape == (1, DENSITY_R, DENSITY_R) and meta.shape == (1, DENSITY_R, DENSITY_R, 6)
    i, j = torch.meshgrid(torch.arange(DENSITY_R), torch.arange(DENSITY_R), indexing="ij")
    expect = 100.0 * ((i // p) * q + (j // p)) + 10.0 * (i % p) + (j % p)
    assert torch.equal(logit[0], expect.float())


def test_pos_weight_density_loss_by_hand():
    out, batch = _example()
    d = density_loss(out.density_logit, out.density_meta, batch.density, prob="bce", balance="pos_weight",
                     pos_weight=4.0, prob_weight=20.0)
    # map 0: 398 negatives at M = 0.2, positives at 0.6 and 0.9 weighted 4; map 1: 400 negatives at 0.2
    map0 = 20.0 * (398 * -math.log(0.8) + 4 * (-math.log(0.6) - math.log(0.9))) / 400
    map1 = 20.0 * -math.log(0.8)
    assert d["prob"].item() == pytest.approx((map0 + map1) / 2, rel=1e-5)
    assert d["meta"].item() == pytest.approx(7.3 / 2)  # meta term unchanged
    assert d["prob0"].item() == pytest.approx(-math.log(0.8), rel=1e-5)  # logged per-map means as before


@pytest.mark.parametrize("balance,expected", [("pos_weight", 4 * 0.05 / (4 * 0.05 + 0.95)), ("per_map", None)])
def test_density_existence_minimiser(balance, expected):
    """One cell seen in 40 maps, an object in 2 of them (P = 0.05), the rest of each map empty and predicted
    empty: with pos_weight the BCE minimiser is w P / (w P + 1 - P); with the per-map balance and L1 it is 1."""
    maps, r = 40, 20
    target = torch.zeros(maps, r, r, 7)
    target[:2, 3, 4, 0] = 1.0
    logit = torch.full((maps, r, r), -12.0)
    z = torch.zeros(1, requires_grad=True)
    opt = torch.optim.Adam([z], lr=0.05)
    for _ in range(1500):
        lg = logit.clone()
        lg[:, 3, 4] = z
        if balance == "pos_weight":
            loss = density_loss(lg, torch.zeros(maps, r, r, 6), target, prob="bce", balance=balance)["prob"]
        else:
            loss = density_loss(lg, torch.zeros(maps, r, r, 6), target, prob="l1")["prob"]
        opt.zero_grad()
        loss.backward()
        opt.step()
    m = torch.sigmoid(z).item()
    if expected is None:
        assert m > 0.99  # the per-map L1 balance calls a 5 % cell an object
    else:
        assert m == pytest.approx(expected, abs=0.01)


def test_heading_error_is_the_angle_between_headings():
    from idvs.models.losses import heading_error

    p = torch.tensor([3.0, -3.0, 0.1, -2.5, 7.0])
    t = torch.tensor([-3.0, 3.0, -0.1, math.pi, 0.5])
    expected = [2 * math.pi - 6.0, 2 * math.pi - 6.0, 0.2, 2 * math.pi - 2.5 - math.pi, abs(7.0 - 2 * math.pi - 0.5)]
    assert heading_error(p, t).tolist() == pytest.approx(expected, abs=1e-5)


def test_oncoming_heading_is_not_regressed_to_the_median_of_pi_and_minus_pi():
    """Labels +pi and -pi (the same oncoming car): the wrapped L_meta is minimised near +-pi, not at 0."""
    r = 20
    target = torch.zeros(2, r, r, 7)
    target[:, 5, 5, 0] = 1.0
    target[0, 5, 5, 3], target[1, 5, 5, 3] = math.pi - 1e-3, -math.pi
    h = torch.full((1,), -2.0, requires_grad=True)
    opt = torch.optim.Adam([h], lr=0.05)
    for _ in range(400):
        meta = torch.zeros(2, r, r, 6)
        meta[:, 5, 5, 2] = h
        loss = density_loss(torch.zeros(2, r, r), meta, target)["meta"]
        opt.zero_grad()
        loss.backward()
        opt.step()
    assert abs(abs(h.item()) - math.pi) < 0.1


def test_axis_heading_error_by_hand():
    from idvs.models.losses import heading_error

    p = torch.tensor([0.0, 3.0, 0.1, 1.5, -1.5])
    t = torch.tensor([math.pi, 0.0, -0.1, -1.5, 0.0])
    expected = [0.0, math.pi - 3.0, 0.2, math.pi - 3.0, 1.5]  # axes: 0 and pi are one; at most pi / 2 apart
    assert heading_error(p, t, "axis").tolist() == pytest.approx(expected, abs=1e-5)


@pytest.mark.parametrize("heading", ["direction", "axis"])
def test_a_car_and_its_oncoming_twin_turn_the_box_across_only_as_directions(heading):
    """Two maps label one cell 0 and pi (the same-looking car, both ways round). As directions L_meta is flat
    between the two (the circular median): a box started at 1.2 rad stays across the lane. As axes both
    labels are one target and the box turns along the road (0 or pi)."""
    r = 20
    target = torch.zeros(2, r, r, 7)
    target[:, 5, 5, 0] = 1.0
    target[1, 5, 5, 3] = math.pi
    h = torch.full((1,), 1.2, requires_grad=True)
    opt = torch.optim.Adam([h], lr=0.05)
    for _ in range(300):
        meta = torch.zeros(2, r, r, 6)
        meta[:, 5, 5, 2] = h
        loss = density_loss(torch.zeros(2, r, r), meta, target, heading=heading)["meta"]
        opt.zero_grad()
        loss.backward()
        opt.step()
    across = abs(math.remainder(h.item(), math.pi))  # the box axis' angle to the road
    assert (across < 0.05) if heading == "axis" else (across > 1.0)


def test_light_loss_weighs_standing_frames_by_class():
    """Frame 0 stands at a red, frame 1 at a green, frame 2 moves at a green; logits give CE log 4 (uniform) on
    frames 0 and 2 and CE 0.5 on frame 1. Standing green weighted 3: (log4 + 3 * 0.5 + log4) / 5."""
    out, batch = _example()
    batch.traffic_light = torch.tensor([[1.0, 0, 0, 0], [0, 0, 1.0, 0], [0, 0, 1.0, 0]])
    batch.speed = torch.tensor([0.0, 0.2, 5.0])
    batch.stop_sign, batch.junction = torch.zeros(3), torch.zeros(3)
    z = torch.zeros(3, 4)
    z[1, 2] = math.log(3 / (math.exp(0.5) - 1))  # softmax(z)[2] = e^-0.5: CE 0.5
    out = ModelOutput(waypoints=out.waypoints, traffic_light=z, stop_sign=torch.zeros(3),
                      junction=torch.zeros(3), density_logit=out.density_logit, density_meta=out.density_meta)
    plain = traffic_loss(out, batch)["light"].item()
    assert plain == pytest.approx((2 * math.log(4) + 0.5) / 3, rel=1e-5)
    assert traffic_loss(out, batch, LossConfig())["light"].item() == pytest.approx(plain)
    cfg = LossConfig(light_standing_class_weight=(1.0, 1.0, 3.0, 1.0), light_standing_speed=0.5)
    assert traffic_loss(out, batch, cfg)["light"].item() == pytest.approx((2 * math.log(4) + 3 * 0.5) / 5, rel=1e-5)
    cfg_fast = LossConfig(light_standing_class_weight=(1.0, 1.0, 3.0, 1.0), light_standing_speed=0.1)
    assert traffic_loss(out, batch, cfg_fast)["light"].item() == pytest.approx(plain, rel=1e-5)  # 0.2 m/s moves


@pytest.mark.parametrize("bad", [(1.0, 1.0, 0.0, 1.0), (1.0, 1.0, 2.0)])
def test_light_standing_class_weight_must_be_four_positive_weights(bad):
    with pytest.raises(ValueError, match="light_standing_class_weight"):
        LossConfig(light_standing_class_weight=bad)
