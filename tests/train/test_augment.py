"""Synchronous augmentation: the flip turns a left turn into a right turn (and twice is the identity),
the ego-yaw rotation moves labels, BEV and camera content consistently, zoom and photometric jitter
leave the labels alone, and the randomness is reproducible per frame."""

from __future__ import annotations

import math
from dataclasses import fields, replace

import numpy as np
import pytest
import torch

from idvs.configio import ConfigError
from idvs.control.perception import density_to_objects
from idvs.data.density import OBJ_HEADING, OBJ_X, OBJ_Y, DensityChannel, objects_to_density
from idvs.sim.types import RoadOption
from idvs.train.augment import (
    DVS_FIELDS,
    RGB_FIELDS,
    Augmenter,
    AugmentParams,
    ViewGeometry,
    bev_rotate,
    camera_warp,
    draw_params,
    flip_command,
    frame_seeds,
    uniforms_from_generator,
)
from idvs.train.config import AugmentConfig
from tests.train.standin import random_batch, take

GEO = ViewGeometry({f: 0.9 for f in (*RGB_FIELDS, *DVS_FIELDS)}, bev_size=16, bev_px_per_m=0.5, bev_back_m=0.0)
ONLY_FLIP = AugmentConfig(flip_p=1.0, scale=(1.0, 1.0), rotation_deg=0.0, brightness=0.0, contrast=0.0,
                          saturation=0.0, polarity_mask_p=0.0)


def _params(n: int, **kw) -> AugmentParams:
    base = {"flip": torch.zeros(n, dtype=torch.bool), "yaw": torch.zeros(n), "zoom": torch.ones(n),
            "brightness": torch.ones(n), "contrast": torch.ones(n), "saturation": torch.ones(n),
            "drop_polarity": torch.full((n, 3), -1)}
    return AugmentParams(**{**base, **kw})


def _left_turn_batch() -> torch.Tensor:
    b = random_batch(2, seed=3)
    k = torch.arange(1, 11, dtype=torch.float32)
    wp = torch.stack([k, 0.05 * k**2], -1)  # curving to +y (left)
    obj = np.array([[8.3, 4.2, 0.5, 4.5, 1.8, 3.0, 1.0],   # a car on the left, heading left
                    [12.6, -3.3, -0.2, 0.8, 0.8, 1.0, 1.0]])  # a pedestrian on the right
    dens = torch.from_numpy(objects_to_density(obj))
    cmd = torch.tensor([RoadOption.LEFT, RoadOption.CHANGELANELEFT])
    return replace(b, waypoints=wp.expand(2, 10, 2).clone(), command=cmd,
                   target_point=torch.tensor([[15.0, 5.0], [15.0, 5.0]]), density=dens.expand(2, 20, 20, 7).clone())


def test_flip_turns_a_left_turn_into_a_right_turn():
    b = _left_turn_batch()
    f = Augmenter(ONLY_FLIP, GEO)(b, generator=torch.Generator().manual_seed(0))
    assert torch.equal(f.waypoints[..., 0], b.waypoints[..., 0]) and torch.all(f.waypoints[:, -1, 1] < 0)
    assert torch.equal(f.waypoints[..., 1], -b.waypoints[..., 1])
    assert f.command.tolist() == [RoadOption.RIGHT, RoadOption.CHANGELANERIGHT]
    assert f.target_point[0].tolist() == [15.0, -5.0]
    objs = density_to_objects(f.density[0].numpy(), 0.3)
    car = objs[np.argmin(np.abs(objs[:, OBJ_X] - 8.3))]
    ped = objs[np.argmin(np.abs(objs[:, OBJ_X] - 12.6))]
    assert car[OBJ_Y] == pytest.approx(-4.2, abs=1e-5) and car[OBJ_HEADING] == pytest.approx(-0.5, abs=1e-6)
    assert ped[OBJ_Y] == pytest.approx(3.3, abs=1e-5) and ped[OBJ_HEADING] == pytest.approx(0.2, abs=1e-6)
    assert f.density[0, 8, 5, DensityChannel.PROB] == 1 and f.density[0, 8, 14, DensityChannel.PROB] == 0
    # side views swap and mirror; the front, focus, DVS and LiDAR mirror
    assert torch.equal(f.rgb_left, b.rgb_right.flip(-1)) and torch.equal(f.rgb_right, b.rgb_left.flip(-1))
    assert torch.equal(f.dvs_left, b.dvs_right.flip(-1)) and torch.equal(f.dvs_front, b.dvs_front.flip(-1))
    assert torch.equal(f.rgb_focus, b.rgb_focus.flip(-1)) and torch.equal(f.lidar, b.lidar.flip(-1))
    # unchanged by a mirror
    for k in ("speed", "traffic_light", "stop_sign", "junction", "lighting", "index"):
        assert torch.equal(getattr(f, k), getattr(b, k))


def test_flip_twice_is_identity_and_command_table():
    b = _left_turn_batch()
    b.density[0, 3, 3, :] = torch.tensor([1.0, 0.1, 0.2, -math.pi, 4.0, 2.0, 1.0])  # heading at the wrap point
    aug = Augmenter(ONLY_FLIP, GEO)
    ff = aug(aug(b))
    for f in fields(b):
        v = getattr(b, f.name)
        if isinstance(v, torch.Tensor):
            assert torch.equal(getattr(ff, f.name), v), f.name
    cmds = torch.tensor([-1, 1, 2, 3, 4, 5, 6])
    assert flip_command(cmds).tolist() == [-1, 2, 1, 3, 4, 6, 5]
    assert torch.equal(flip_command(flip_command(cmds)), cmds)


def test_flip_only_where_drawn():
    b = random_batch(4, seed=1)
    out = Augmenter(ONLY_FLIP, GEO).apply(b, _params(4, flip=torch.tensor([True, False, True, False])))
    assert torch.equal(out.rgb_front[1], b.rgb_front[1]) and torch.equal(out.rgb_front[0], b.rgb_front[0].flip(-1))
    assert torch.equal(out.command[1::2], b.command[1::2])


def test_bev_flip_matches_the_histogram_convention():
    """Column 0 of the BEV is leftmost: a point at +y mirrored to -y lands in the reversed column."""
    from idvs.sensors.lidar import bev_histogram

    pts = np.array([[5.3, 2.7, 0.2], [9.1, -4.4, 1.0]])
    mirrored = pts * np.array([1.0, -1.0, 1.0])
    h = torch.from_numpy(bev_histogram(pts, 32, 2.0, 5))
    hm = torch.from_numpy(bev_histogram(mirrored, 32, 2.0, 5))
    assert torch.equal(h.flip(-1), hm)


def test_rotation_moves_labels_bev_and_cameras_consistently():
    yaw = math.radians(10.0)
    b = random_batch(1, seed=2, side=96)
    obj = np.array([[10.2, 0.3, 0.0, 4.5, 1.8, 2.0, 1.0]])
    b = replace(b, density=torch.from_numpy(objects_to_density(obj))[None],
                waypoints=torch.stack([torch.arange(1, 11.0), torch.zeros(10)], -1)[None],
                target_point=torch.tensor([[20.0, 0.0]]))
    geo = ViewGeometry({f: 0.8938 for f in (*RGB_FIELDS, *DVS_FIELDS)}, bev_size=96, bev_px_per_m=4.0, bev_back_m=0.0)
    cfg = AugmentConfig(flip_p=0.0, scale=(1.0, 1.0), rotation_deg=10.0, brightness=0.0, contrast=0.0,
                        saturation=0.0, polarity_mask_p=0.0)
    out = Augmenter(cfg, geo).apply(b, _params(1, yaw=torch.tensor([yaw])))
    c, s = math.cos(yaw), math.sin(yaw)
    assert out.target_point[0].tolist() == pytest.approx([20 * c, 20 * s], abs=1e-5)
    assert out.waypoints[0, 9].tolist() == pytest.approx([10 * c, 10 * s], abs=1e-5)
    (o,) = density_to_objects(out.density[0].numpy(), 0.3)
    assert o[OBJ_X] == pytest.approx(10.2 * c - 0.3 * s, abs=1e-5)
    assert o[OBJ_Y] == pytest.approx(10.2 * s + 0.3 * c, abs=1e-5) and o[OBJ_HEADING] == pytest.approx(yaw, abs=1e-6)
    # LiDAR: a 3 x 3 block of points around ego (10, 0) moves to R(yaw) (10, 0)
    bev = torch.zeros(1, 2, 96, 96)
    bev[0, 0, 55:58, 47:50] = 1.0  # rows / cols around x = 24 - 56.5 / 4 = 9.875, y = 12 - 48.5 / 4 = -0.125
    rb = bev_rotate(bev, torch.tensor([yaw]), geo)[0, 0]
    rr, cc = torch.nonzero(rb, as_tuple=True)
    x, y = 24 - (rr.float().mean() + 0.5) / 4, 12 - (cc.float().mean() + 0.5) / 4
    assert float(x) == pytest.approx(9.875 * c + 0.125 * s, abs=0.15)
    assert float(y) == pytest.approx(9.875 * s - 0.125 * c, abs=0.15)
    assert set(rb.unique().tolist()) <= {0.0, 1.0}  # nearest: values stay on the count grid
    # camera: what is straight ahead appears at azimuth +yaw (to the left): x_n = -tan(yaw) / tan(hfov / 2)
    img = torch.zeros(1, 1, 96, 96)
    img[..., 47:49] = 1.0
    w = camera_warp(img, torch.tensor([yaw]), torch.ones(1), 0.8938)[0, 0]
    col = (w.sum(0) * torch.arange(96)).sum() / w.sum()
    assert float(col) == pytest.approx((1 - math.tan(yaw) / 0.8938) * 48 - 0.5, abs=0.3)


def test_zoom_and_jitter_leave_labels_and_lidar_alone():
    b = random_batch(3, seed=4)
    m, sd = torch.tensor([0.485, 0.456, 0.406]).view(1, 3, 1, 1), torch.tensor([0.229, 0.224, 0.225]).view(1, 3, 1, 1)
    rgb = (torch.randint(0, 256, (3, 3, 16, 16)).float() / 255 - m) / sd
    b = replace(b, rgb_front=rgb)
    cfg = AugmentConfig(flip_p=0.0, scale=(0.9, 1.1), rotation_deg=0.0, polarity_mask_p=0.0)
    out = Augmenter(cfg, GEO)(b, generator=torch.Generator().manual_seed(5))
    for k in ("waypoints", "target_point", "density", "lidar", "command", "speed"):
        assert torch.equal(getattr(out, k), getattr(b, k)), k
    assert not torch.equal(out.rgb_front, b.rgb_front) and not torch.equal(out.dvs_front, b.dvs_front)
    # identity factors give the image back (un-normalise, clamp, normalise)
    same = Augmenter(replace(cfg, scale=(1.0, 1.0)), GEO).apply(b, _params(3))
    assert torch.allclose(same.rgb_front, b.rgb_front, atol=1e-5) and torch.equal(same.dvs_left, b.dvs_left)
    # brightness 0.5 halves the un-normalised image
    dark = Augmenter(replace(cfg, scale=(1.0, 1.0)), GEO).apply(b, _params(3, brightness=torch.full((3,), 0.5)))
    assert torch.allclose(dark.rgb_front * sd + m, (b.rgb_front * sd + m) * 0.5, atol=1e-5)


def test_polarity_masking_drops_one_channel_per_view():
    b = random_batch(4, seed=6)
    cfg = replace(ONLY_FLIP, flip_p=0.0, polarity_mask_p=1.0)
    p = draw_params(cfg, uniforms_from_generator(4, torch.Generator().manual_seed(1)))
    assert torch.all(p.drop_polarity >= 0)
    out = Augmenter(cfg, GEO).apply(b, p)
    for k, f in enumerate(DVS_FIELDS):
        for i in range(4):
            d = int(p.drop_polarity[i, k])
            o = getattr(out, f)[i]
            assert torch.all(o[d] == 0) and torch.equal(o[1 - d], getattr(b, f)[i, 1 - d])
    assert torch.equal(out.rgb_front, b.rgb_front)


def test_deterministic_per_generator_and_per_frame_seed():
    b = random_batch(4, seed=7)
    aug = Augmenter(AugmentConfig(), GEO)
    a1 = aug(b, generator=torch.Generator().manual_seed(3))
    a2 = aug(b, generator=torch.Generator().manual_seed(3))
    assert torch.equal(a1.rgb_front, a2.rgb_front) and torch.equal(a1.density, a2.density)
    seeds = frame_seeds(0, 1, b.index)
    whole = aug(b, seeds=seeds)
    part = aug(take(b, [2, 3]), seeds=seeds[2:])  # a frame's augmentation does not depend on its batch
    assert torch.allclose(whole.rgb_front[2:], part.rgb_front, atol=1e-6) and torch.equal(whole.lidar[2:], part.lidar)
    assert torch.equal(whole.waypoints[2:], part.waypoints) and torch.equal(whole.command[2:], part.command)
    assert frame_seeds(0, 1, b.index) != frame_seeds(0, 2, b.index)


def test_geometry_from_the_tiny_rig(routes_data):
    from idvs.data.shards import read_manifest

    g = ViewGeometry.from_rig(read_manifest(routes_data)["rig"])
    t = math.tan(math.radians(50))
    tan = g.tan_half_fov
    assert tan["rgb_front"] == pytest.approx(96 / 128 * t) and tan["dvs_front"] == pytest.approx(t)
    assert tan["rgb_focus"] == pytest.approx(32 / 128 * t) and tan["rgb_left"] == pytest.approx(72 / 96 * t)
    assert (g.bev_size, g.bev_px_per_m, g.bev_x_far) == (96, 4.0, 24.0)


def test_raw_events_are_refused():
    b = replace(random_batch(1), events={"front": [torch.zeros((0, 4), dtype=torch.int64)]})
    with pytest.raises(ConfigError, match="raw events"):
        Augmenter(AugmentConfig(), GEO)(b, generator=torch.Generator())
