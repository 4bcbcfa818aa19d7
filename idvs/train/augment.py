"""Training augmentation of a collated `Sample` batch: one physical perturbation per frame, applied
SYNCHRONOUSLY to every sensor and every label it affects (§4.2 "Data Augmentation").

Ego frame (docs/coordinates.md): x forward, y left [m], angles counter-clockwise [rad]. Camera images:
column u grows to the right, u = 0 is the left border. LiDAR BEV (``idvs.sensors.lidar.bev_histogram``):
row 0 = farthest ahead, column 0 = LEFTMOST, ego at row ``(S / ppm - back) * ppm``, column S / 2.
Density map (``idvs.data.density``): row i = x, column j = y, column 0 RIGHTMOST.

What each augmentation means physically, and what it changes:

1. Horizontal flip, p = ``flip_p``: the whole world mirrored about the ego's x axis (y -> -y). Exact:
   every camera image mirrored left-right, and the LEFT view of the mirrored world is the mirrored RIGHT
   view (rig cameras at yaw +-a, y = 0: swapped and mirrored, RGB and DVS alike); the focus view (a centre
   crop of the front) mirrored; LiDAR BEV columns reversed (column 0 = leftmost, symmetric about y = 0);
   waypoints and target point y -> -y; density columns reversed with OFFSET_Y and HEADING negated (LENGTH,
   WIDTH, SPEED are unchanged); command LEFT <-> RIGHT and CHANGELANELEFT <-> CHANGELANERIGHT. Traffic
   light, stop sign, junction and speed are unchanged. DVS polarity is unchanged by a mirror. (A mirrored
   right-hand-traffic town is a left-hand-traffic town: the one non-physical aspect, as in the paper.)

2. Rotation, ``theta ~ U(-rotation_deg, +rotation_deg)``: the world rotated about the ego's vertical axis by
   theta (an ego-yaw perturbation of -theta), the expert's future PATH kept (the waypoints are the same
   world path seen from the rotated ego, not a recovery manoeuvre). Applied to everything that is
   measured in the ego frame: waypoints and target point ``p' = R(theta) p``; the density label
   re-rasterised (object centre rotated, heading + theta, re-binned into its new cell, later cell index
   wins a collision as in ``objects_to_density``; objects leaving the map are dropped and objects that
   would have rotated in from outside it are unknown, hence absent); the LiDAR BEV rotated about the ego
   (nearest-cell resampling, so values stay multiples of 1 / max_per_cell). And the cameras: a yaw of the
   rig is a pure rotation of each camera about its own vertical axis (pitch = roll = 0), whose image is
   the exact homography ``H = K R_y K^-1`` of the stored image (a pan, not an image-plane rotation -- an
   image-plane rotation would be a camera ROLL, which does not rotate the ego-frame labels). Approximate
   only in (a) the lever arm: the cameras and the LiDAR sit 1.3 m ahead of the ego centre, so a rotation
   about the ego also shifts them sideways by 1.3 m * sin(theta) <= 0.23 m (parallax ignored), and (b) the
   borders: content rotated in from outside a view is unknown and filled with black (RGB) / no events
   (DVS) / no points (LiDAR) -- the narrow focus view loses up to ~30 % of its width at 10 deg.

3. Scale, ``s ~ U(scale)``: a camera ZOOM (focal length f -> s f about the principal point), for every
   camera view (RGB and DVS, one s per frame). A zoom changes no ego-frame quantity, so no label, the
   LiDAR and the measurements are untouched. Scaling the metric BEV and labels instead would claim a
   world 10 % larger (lane widths, car sizes, speeds) than the one the planner drives in; we do not.

4. Colour jitter (RGB only, one draw per frame shared by its four views: one exposure change):
   brightness x b, contrast (blend with the image's mean grey) c, saturation (blend with the pixel's
   grey, ITU-R 601 luma) s, each factor ``U(1 - v, 1 + v)``, applied in that order on the un-normalised
   image in [0, 1] (clamped after each step) and normalised again with the dataset's ``Normalizer``
   constants.

5. DVS polarity masking: each DVS view independently, with p = ``polarity_mask_p``, loses its OFF or its
   ON channel (equally likely), simulating sparse or polarity-biased sensors.

Camera warps use ``grid_sample`` (align_corners=False): bilinear for RGB, nearest for DVS counts and the
LiDAR BEV. Events binned in time (``Sample.dvs_bins``, view -> (B, T, 2, H, W), an event model's
``prepare_batch``) get exactly what their view's event frame gets: the same flip, warp (each bin a channel) and
polarity mask. Raw events (``Sample.events``) are not transformed: a batch still carrying them is refused.

Randomness: every frame's parameters come from 12 uniforms ``U[0, 1)``, drawn either from one
``torch.Generator`` (``generator=``: (B, 12) in one call) or from one generator per frame seeded by
``seeds=`` (the trainer seeds frame ``index`` of epoch e by (seed, e, index), so a frame's augmentation
does not depend on the batch it lands in, the DDP world size or a resume). Everything else is vectorised
over the batch and runs on the batch's device.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import torch
import torch.nn.functional as F

from idvs.configio import ConfigError, require
from idvs.data.dataset import NormConfig, Sample
from idvs.data.density import CELL, DENSITY_R, DensityChannel
from idvs.sensors.spec import DVS, RGB
from idvs.sim.geometry import wrap_angle
from idvs.sim.types import RoadOption
from idvs.train.config import AugmentConfig

RGB_FIELDS = ("rgb_front", "rgb_left", "rgb_right", "rgb_focus")
DVS_FIELDS = ("dvs_front", "dvs_left", "dvs_right")
N_UNIFORMS = 12  # per frame: flip, yaw, zoom, brightness, contrast, saturation, 3 x mask?, 3 x which
_LUMA = (0.299, 0.587, 0.114)


@dataclass(frozen=True)
class ViewGeometry:
    """What the geometric augmentations need to know about the stored images (from the manifest's rig)."""

    tan_half_fov: dict[str, float]  # Sample field -> tan(horizontal fov / 2) of the stored image
    bev_size: int  # S [cells]
    bev_px_per_m: float  # [cells / m]
    bev_back_m: float  # [m] BEV extent behind the ego

    def __post_init__(self) -> None:
        missing = [f for f in (*RGB_FIELDS, *DVS_FIELDS) if f not in self.tan_half_fov]
        require(not missing, f"view geometry: no field of view for {missing}")
        require(all(t > 0 for t in self.tan_half_fov.values()), "view geometry: tan_half_fov must be > 0")
        require(self.bev_size >= 1 and self.bev_px_per_m > 0, "view geometry: need bev_size >= 1, px_per_m > 0")

    @property
    def bev_x_far(self) -> float:
        """[m] x of the BEV's top edge (row 0): S / ppm - back."""
        return self.bev_size / self.bev_px_per_m - self.bev_back_m

    @staticmethod
    def from_rig(rig: dict) -> ViewGeometry:
        """From a manifest's ``rig`` dict (``idvs.sensors.views.make_views`` made the RGB views).

        Camera intrinsics ``f = (W / 2) / tan(fov / 2)`` (horizontal fov, square pixels). RGB front / side
        views are centre squares of the shorter side: ``tan = min(W, H) / (2 f)``; the focus view is the
        ``focus_crop`` centre of the raw front: ``tan = focus_crop / (2 f)``, or, with a focus camera
        (``views.focus_camera``), that camera's centre square; DVS frames are at sensor resolution:
        ``tan = tan(fov / 2)``.
        """
        try:
            cams: dict[str, dict] = {}
            fc = rig["views"].get("focus_camera", "")
            for s in rig["sensors"]:
                if s["type"] not in (RGB, DVS):
                    continue
                if fc and s["id"] == fc:
                    cams["rgb_focus"] = s
                    continue
                role = "front" if abs(float(s["yaw"])) < 1e-6 else ("left" if float(s["yaw"]) > 0 else "right")
                cams[f"{'rgb' if s['type'] == RGB else 'dvs'}_{role}"] = s
            out = {}
            for key, s in cams.items():
                w, h, t = float(s["width"]), float(s["height"]), math.tan(math.radians(float(s["fov"])) / 2)
                out[key] = t if key.startswith("dvs") else min(w, h) / w * t
            if not fc:
                front = cams["rgb_front"]
                out["rgb_focus"] = float(rig["views"]["focus_crop"]) / float(front["width"]) \
                    * math.tan(math.radians(float(front["fov"])) / 2)
            lid = rig["lidar"]
            return ViewGeometry(out, int(lid["bev_size"]), float(lid["bev_px_per_m"]), float(lid["bev_back_m"]))
        except (KeyError, TypeError, ValueError) as e:
            raise ConfigError(f"rig '{rig.get('name', '?')}': cannot derive the view geometry ({e!r})") from None


@dataclass(frozen=True)
class AugmentParams:
    """Per-frame augmentation parameters of a batch of B frames."""

    flip: torch.Tensor  # (B,) bool
    yaw: torch.Tensor  # (B,) float32 [rad] world rotation about the ego (CCW)
    zoom: torch.Tensor  # (B,) float32 camera focal-length factor
    brightness: torch.Tensor  # (B,) float32 factor
    contrast: torch.Tensor  # (B,) float32 factor
    saturation: torch.Tensor  # (B,) float32 factor
    drop_polarity: torch.Tensor  # (B, 3) int64 per DVS_FIELDS view: -1 keep both, 0 drop OFF, 1 drop ON


def uniforms_from_generator(n: int, generator: torch.Generator | None = None) -> torch.Tensor:
    """(n, N_UNIFORMS) float64 U[0, 1) from one generator (CPU)."""
    return torch.rand((n, N_UNIFORMS), generator=generator, dtype=torch.float64)


def uniforms_from_seeds(seeds: Sequence[int]) -> torch.Tensor:
    """(n, N_UNIFORMS) float64 U[0, 1): frame k's row from its own generator seeded with seeds[k]."""
    rows = [torch.rand(N_UNIFORMS, generator=torch.Generator().manual_seed(int(s)), dtype=torch.float64)
            for s in seeds]
    return torch.stack(rows) if rows else torch.zeros((0, N_UNIFORMS), dtype=torch.float64)


def frame_seeds(seed: int, epoch: int, index: torch.Tensor) -> list[int]:
    """Per-frame augmentation seeds from (run seed, epoch, dataset index): independent of batching."""
    return [((seed * 1_000_003 + epoch) * 1_000_033 + int(i)) % (2**63 - 1) for i in index.tolist()]


def draw_params(cfg: AugmentConfig, u: torch.Tensor) -> AugmentParams:
    """Map uniforms (B, N_UNIFORMS) to parameters (module docstring: the distributions)."""
    require(u.ndim == 2 and u.shape[1] == N_UNIFORMS, f"augment: need uniforms (B, {N_UNIFORMS}), got {tuple(u.shape)}")
    r = math.radians(cfg.rotation_deg)

    def span(x: torch.Tensor, lo: float, hi: float) -> torch.Tensor:
        return (lo + (hi - lo) * x).float()

    which = (u[:, 9:12] >= 0.5).long()
    drop = torch.where(u[:, 6:9] < cfg.polarity_mask_p, which, torch.full_like(which, -1))
    return AugmentParams(
        flip=u[:, 0] < cfg.flip_p, yaw=span(u[:, 1], -r, r), zoom=span(u[:, 2], *cfg.scale),
        brightness=span(u[:, 3], 1 - cfg.brightness, 1 + cfg.brightness),
        contrast=span(u[:, 4], 1 - cfg.contrast, 1 + cfg.contrast),
        saturation=span(u[:, 5], 1 - cfg.saturation, 1 + cfg.saturation), drop_polarity=drop)


# ------------------------------------------------------------------------------------------- flip
_FLIP_COMMAND = {RoadOption.LEFT: RoadOption.RIGHT, RoadOption.RIGHT: RoadOption.LEFT,
                 RoadOption.CHANGELANELEFT: RoadOption.CHANGELANERIGHT,
                 RoadOption.CHANGELANERIGHT: RoadOption.CHANGELANELEFT}


def flip_command(command: torch.Tensor) -> torch.Tensor:
    """RoadOption of the mirrored world: LEFT <-> RIGHT, CHANGELANELEFT <-> CHANGELANERIGHT, others kept."""
    out = command.clone()
    for a, b in _FLIP_COMMAND.items():
        out[command == a] = b
    return out


def _negate_angle(h: torch.Tensor) -> torch.Tensor:
    """-h kept in [-pi, pi) (exactly invertible: flipping twice is the identity)."""
    n = -h
    return torch.where(n >= math.pi, n - 2 * math.pi, n)


def flip_density(d: torch.Tensor) -> torch.Tensor:
    """(..., R, R, 7) density mirrored y -> -y: columns reversed, OFFSET_Y and HEADING negated."""
    out = d.flip(-2).clone()
    out[..., DensityChannel.OFFSET_Y] = -out[..., DensityChannel.OFFSET_Y]
    out[..., DensityChannel.HEADING] = _negate_angle(out[..., DensityChannel.HEADING])
    return out


def _mirror_y(p: torch.Tensor) -> torch.Tensor:
    out = p.clone()
    out[..., 1] = -out[..., 1]
    return out


def flip_batch(b: Sample, mask: torch.Tensor) -> Sample:
    """Mirror the frames where `mask` (B,) is True (module docstring, item 1); the others are unchanged."""
    if not bool(mask.any()):
        return b
    for left, right in (("rgb_left", "rgb_right"), ("dvs_left", "dvs_right")):
        if getattr(b, left).shape != getattr(b, right).shape:
            raise ConfigError(f"augment: flip needs mirror-symmetric side views; {left} and {right} differ in shape")

    def sel(t: torch.Tensor, flipped: torch.Tensor) -> torch.Tensor:
        m = mask.view(-1, *([1] * (t.ndim - 1))).to(t.device)
        return torch.where(m, flipped, t)

    def hf(t: torch.Tensor) -> torch.Tensor:
        return t.flip(-1)

    return replace(
        b,
        rgb_front=sel(b.rgb_front, hf(b.rgb_front)), rgb_focus=sel(b.rgb_focus, hf(b.rgb_focus)),
        rgb_left=sel(b.rgb_left, hf(b.rgb_right)), rgb_right=sel(b.rgb_right, hf(b.rgb_left)),
        dvs_front=sel(b.dvs_front, hf(b.dvs_front)),
        dvs_left=sel(b.dvs_left, hf(b.dvs_right)), dvs_right=sel(b.dvs_right, hf(b.dvs_left)),
        lidar=sel(b.lidar, hf(b.lidar)),
        command=sel(b.command, flip_command(b.command)),
        target_point=sel(b.target_point, _mirror_y(b.target_point)),
        waypoints=sel(b.waypoints, _mirror_y(b.waypoints)),
        density=sel(b.density, flip_density(b.density)),
        dvs_bins=None if b.dvs_bins is None else {
            "front": sel(b.dvs_bins["front"], hf(b.dvs_bins["front"])),
            "left": sel(b.dvs_bins["left"], hf(b.dvs_bins["right"])),
            "right": sel(b.dvs_bins["right"], hf(b.dvs_bins["left"]))},
    )


def _per_bin(bins: torch.Tensor, fn) -> torch.Tensor:
    """Apply an image op `fn` ((B, C, H, W) -> same) to (B, T, 2, H, W) binned events, each bin x polarity a
    channel."""
    bsz, t, c, h, w = bins.shape
    return fn(bins.reshape(bsz, t * c, h, w)).reshape(bsz, t, c, h, w)


# ------------------------------------------------------------------------------------------- rotation / zoom
def rotate_points(p: torch.Tensor, yaw: torch.Tensor) -> torch.Tensor:
    """(B, ..., 2) ego points [m] rotated CCW by yaw (B,) [rad] about the ego: p' = R(yaw) p."""
    c = torch.cos(yaw).view(-1, *([1] * (p.ndim - 2)))
    s = torch.sin(yaw).view(-1, *([1] * (p.ndim - 2)))
    x, y = p[..., 0], p[..., 1]
    return torch.stack([c * x - s * y, s * x + c * y], -1)


def rotate_density(d: torch.Tensor, yaw: torch.Tensor) -> torch.Tensor:
    """(B, R, R, 7) label density re-rasterised after rotating the world by yaw (B,) [rad] about the ego.

    Object cells (PROB > 0) move with their centre; heading + yaw (wrapped to [-pi, pi)); objects leaving
    the map are dropped; when two land in one cell the one with the larger source cell index wins.
    """
    bsz, r = d.shape[0], DENSITY_R
    b, i, j = torch.nonzero(d[..., DensityChannel.PROB] > 0, as_tuple=True)
    out = torch.zeros_like(d)
    if len(b) == 0:
        return out
    v = d[b, i, j]  # (N, 7)
    x = (i.to(d.dtype) + 0.5) * CELL + v[:, DensityChannel.OFFSET_X]
    y = (j.to(d.dtype) + 0.5) * CELL - r * CELL / 2 + v[:, DensityChannel.OFFSET_Y]
    c, s = torch.cos(yaw[b]).to(d.dtype), torch.sin(yaw[b]).to(d.dtype)
    x2, y2 = c * x - s * y, s * x + c * y
    i2 = torch.floor(x2 / CELL).long()
    j2 = torch.floor((y2 + r * CELL / 2) / CELL).long()
    ok = (i2 >= 0) & (i2 < r) & (j2 >= 0) & (j2 < r)
    src = (b * r + i) * r + j  # row-major source cell index: larger = "later"
    b, i2, j2, v, x2, y2, src, yaw_b = b[ok], i2[ok], j2[ok], v[ok], x2[ok], y2[ok], src[ok], yaw[b][ok]
    dst = (b * r + i2) * r + j2
    winner = torch.full((bsz * r * r,), -1, dtype=torch.long, device=d.device)
    winner.scatter_reduce_(0, dst, src, reduce="amax")
    keep = winner[dst] == src
    b, i2, j2, v, x2, y2, yaw_b = b[keep], i2[keep], j2[keep], v[keep], x2[keep], y2[keep], yaw_b[keep]
    v = v.clone()
    v[:, DensityChannel.OFFSET_X] = x2 - (i2.to(d.dtype) + 0.5) * CELL
    v[:, DensityChannel.OFFSET_Y] = y2 - ((j2.to(d.dtype) + 0.5) * CELL - r * CELL / 2)
    h = v[:, DensityChannel.HEADING] + yaw_b
    v[:, DensityChannel.HEADING] = wrap_angle(h)
    out[b, i2, j2] = v
    return out


def _base_grid(bsz: int, h: int, w: int, device: torch.device) -> tuple[torch.Tensor, torch.Tensor]:
    """(B, H, W) normalised pixel-centre coordinates gx (columns), gy (rows) in (-1, 1), align_corners=False."""
    gx = (torch.arange(w, device=device, dtype=torch.float32) + 0.5) * (2.0 / w) - 1.0
    gy = (torch.arange(h, device=device, dtype=torch.float32) + 0.5) * (2.0 / h) - 1.0
    return gx.view(1, 1, w).expand(bsz, h, w), gy.view(1, h, 1).expand(bsz, h, w)


def camera_warp(img: torch.Tensor, yaw: torch.Tensor, zoom: torch.Tensor, tan_half_fov: float,
                mode: str = "bilinear", fill: torch.Tensor | None = None) -> torch.Tensor:
    """(B, C, H, W) pinhole image seen after rotating the world by yaw (B,) [rad] about the camera's
    vertical axis (CCW from above) and zooming by zoom (B,) (f -> zoom f). Square pixels, principal point at
    the centre; `tan_half_fov` = tan(horizontal fov / 2) of `img`. Out-of-view pixels get `fill` (C,)
    (default 0).

    Output ray (camera x right, y down, z forward) d' = (gx a / zoom, gy b / zoom, 1), a = tan_half_fov,
    b = a H / W; source ray d = R(-yaw) d': x = d'x cos + sin, z = -d'x sin + cos; source pixel
    (x / z / a, d'y / z / b).
    """
    bsz, _, h, w = img.shape
    gx, gy = _base_grid(bsz, h, w, img.device)
    a = tan_half_fov
    bt = a * h / w
    z = zoom.to(img.device, torch.float32).view(-1, 1, 1)
    c = torch.cos(yaw).to(img.device, torch.float32).view(-1, 1, 1)
    s = torch.sin(yaw).to(img.device, torch.float32).view(-1, 1, 1)
    xr, yr = gx * a / z, gy * bt / z
    xs, zs = xr * c + s, -xr * s + c
    grid = torch.stack([xs / zs / a, yr / zs / bt], -1)
    if fill is None:
        return F.grid_sample(img, grid.to(img.dtype), mode=mode, padding_mode="zeros", align_corners=False)
    f = fill.to(img.device, img.dtype).view(1, -1, 1, 1)
    return F.grid_sample(img - f, grid.to(img.dtype), mode=mode, padding_mode="zeros", align_corners=False) + f


def bev_rotate(bev: torch.Tensor, yaw: torch.Tensor, geo: ViewGeometry) -> torch.Tensor:
    """(B, C, S, S) LiDAR BEV of the world rotated by yaw (B,) [rad] about the ego (nearest cell).

    Cell (gx, gy) (normalised) is ego point y = -gx S / (2 ppm), x = x_far - (gy + 1) S / (2 ppm); its source is
    R(-yaw) (x, y).
    """
    bsz, _, h, w = bev.shape
    gx, gy = _base_grid(bsz, h, w, bev.device)
    half = geo.bev_size / (2.0 * geo.bev_px_per_m)
    x, y = geo.bev_x_far - (gy + 1.0) * half, -gx * half
    c = torch.cos(yaw).to(bev.device, torch.float32).view(-1, 1, 1)
    s = torch.sin(yaw).to(bev.device, torch.float32).view(-1, 1, 1)
    xs, ys = c * x + s * y, -s * x + c * y
    grid = torch.stack([-ys / half, (geo.bev_x_far - xs) / half - 1.0], -1)
    return F.grid_sample(bev, grid.to(bev.dtype), mode="nearest", padding_mode="zeros", align_corners=False)


# ------------------------------------------------------------------------------------------- photometric
def colour_jitter(x: torch.Tensor, brightness: torch.Tensor, contrast: torch.Tensor, saturation: torch.Tensor,
                  mean: torch.Tensor, std: torch.Tensor) -> torch.Tensor:
    """(B, 3, H, W) normalised RGB -> jittered, normalised again (module docstring, item 4)."""
    m, sd = mean.to(x).view(1, 3, 1, 1), std.to(x).view(1, 3, 1, 1)
    luma = torch.tensor(_LUMA, dtype=x.dtype, device=x.device).view(1, 3, 1, 1)
    y = (x * sd + m).clamp(0, 1)
    y = (y * brightness.to(x).view(-1, 1, 1, 1)).clamp(0, 1)
    grey = (y * luma).sum(1, keepdim=True).mean((2, 3), keepdim=True)
    y = ((y - grey) * contrast.to(x).view(-1, 1, 1, 1) + grey).clamp(0, 1)
    grey = (y * luma).sum(1, keepdim=True)
    y = ((y - grey) * saturation.to(x).view(-1, 1, 1, 1) + grey).clamp(0, 1)
    return (y - m) / sd


def mask_polarity(dvs: torch.Tensor, drop: torch.Tensor) -> torch.Tensor:
    """(B, 2, H, W) (OFF, ON) frames with channel drop[k] zeroed where drop[k] >= 0."""
    ch = torch.arange(2, device=dvs.device).view(1, 2)
    keep = (ch != drop.to(dvs.device).view(-1, 1)).to(dvs.dtype)
    return dvs * keep.view(-1, 2, 1, 1)


# ------------------------------------------------------------------------------------------- the augmenter
class Augmenter:
    """``Augmenter(cfg, geometry, norm)(batch, seeds=...)`` -> augmented batch (a new Sample)."""

    def __init__(self, cfg: AugmentConfig, geometry: ViewGeometry, norm: NormConfig | None = None) -> None:
        self.cfg, self.geo = cfg, geometry
        norm = norm or NormConfig()
        self.mean = torch.tensor(norm.rgb_mean, dtype=torch.float32)
        self.std = torch.tensor(norm.rgb_std, dtype=torch.float32)

    def __call__(self, batch: Sample, generator: torch.Generator | None = None,
                 seeds: Sequence[int] | None = None) -> Sample:
        if not self.cfg.enabled:
            return batch
        n = int(batch.waypoints.shape[0])
        u = uniforms_from_seeds(seeds) if seeds is not None else uniforms_from_generator(n, generator)
        require(u.shape[0] == n, f"augment: {u.shape[0]} seeds for a batch of {n}")
        return self.apply(batch, draw_params(self.cfg, u))

    def apply(self, b: Sample, p: AugmentParams) -> Sample:
        """Flip, then rotation + zoom, then colour jitter and polarity masking."""
        if b.events is not None:
            raise ConfigError("augment: raw events are not augmented; bin them first (the model's prepare_batch, "
                              "Sample.dvs_bins) or load the training data without with_events")
        dev = b.waypoints.device
        b = flip_batch(b, p.flip.to(dev))
        cfg = self.cfg
        if cfg.rotation_deg > 0 or cfg.scale != (1.0, 1.0):
            yaw, zoom = p.yaw.to(dev), p.zoom.to(dev)
            black = -self.mean / self.std  # normalised value of a black pixel
            kw = {f: camera_warp(getattr(b, f), yaw, zoom, self.geo.tan_half_fov[f], "bilinear", black)
                  for f in RGB_FIELDS}
            kw.update({f: camera_warp(getattr(b, f), yaw, zoom, self.geo.tan_half_fov[f], "nearest")
                       for f in DVS_FIELDS})
            if b.dvs_bins is not None:
                kw["dvs_bins"] = {v: _per_bin(x, lambda y, f=f"dvs_{v}": camera_warp(
                    y, yaw, zoom, self.geo.tan_half_fov[f], "nearest")) for v, x in b.dvs_bins.items()}
            if cfg.rotation_deg > 0:
                kw.update(lidar=bev_rotate(b.lidar, yaw, self.geo), waypoints=rotate_points(b.waypoints, yaw),
                          target_point=rotate_points(b.target_point, yaw), density=rotate_density(b.density, yaw))
            b = replace(b, **kw)
        if cfg.brightness > 0 or cfg.contrast > 0 or cfg.saturation > 0:
            args = (p.brightness.to(dev), p.contrast.to(dev), p.saturation.to(dev), self.mean, self.std)
            b = replace(b, **{f: colour_jitter(getattr(b, f), *args) for f in RGB_FIELDS})
        if cfg.polarity_mask_p > 0:
            drop = {f: p.drop_polarity[:, k] for k, f in enumerate(DVS_FIELDS)}
            kw = {f: mask_polarity(getattr(b, f), drop[f]) for f in DVS_FIELDS}
            if b.dvs_bins is not None:
                kw["dvs_bins"] = {v: mask_polarity(x.transpose(1, 2).flatten(2, 3), drop[f"dvs_{v}"]).unflatten(
                    2, (x.shape[1], x.shape[3])).transpose(1, 2) for v, x in b.dvs_bins.items()}
            b = replace(b, **kw)
        return b
