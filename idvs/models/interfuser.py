"""InterFuser / InterFuserDVS (§3.1 Overall Architecture, §3.7 Feature Extraction and Fusion, §3.8 Decoding):
one code path for both models; the configured views decide which branches exist.

    Sample --backbones (RGB shared by its views, LiDAR, DVS)--> feature maps          (B, C_m, h_s, w_s)
           --Tokenizer (1x1 conv, 2-D sine PE, source embeddings, global tokens)--> (B, N, D)
           --TransformerEncoder--> memory (B, N, D)
           --TransformerDecoder(learned queries: Q^2 density, 1 traffic, L waypoint)--> (B, Nq, D)
           --Heads--> ModelOutput (raw logits / values; ``idvs.models.decode`` activates them)

N (tokens) and the query indices are derived from the config and the real feature-map sizes
(``TokenLayout``, ``QueryDecoder.groups``); ``nominal_layout`` is the layout at the config rig's sizes.
Views of one backbone that share a size go through it as one batch.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping

import torch
import torch.nn.functional as F
from torch import nn
from torch.fx.experimental.optimization import fuse as fx_fuse_conv_bn

from idvs.data.dataset import Sample, load_norm_config
from idvs.data.labels import N_WAYPOINTS
from idvs.models.backbones import (
    DVS_CHANNELS,
    LIDAR_CHANNELS,
    RGB_CHANNELS,
    Backbone,
    load_pretrained,
    transfer_rgb_to_dvs,
)
from idvs.models.config import ModelConfig
from idvs.models.heads import BevDensityHead, FocusLightHead, Heads
from idvs.models.inputs import input_shapes
from idvs.models.outputs import ModelOutput
from idvs.models.tokens import Tokenizer, TokenLayout, modality, sine_position_encoding
from idvs.sensors.rig import RigConfig, load_rig


def square_view(x: torch.Tensor, size: int) -> torch.Tensor:
    """(B, C, H, W) -> (B, C, size, size): the shorter side resized to `size` (area average when shrinking,
    bilinear when growing), then the centre square, as ``idvs.sensors.views`` makes the RGB views. On DVS
    frames the area average keeps the event density per pixel; a 1:1 case is an exact crop."""
    h, w = int(x.shape[-2]), int(x.shape[-1])
    k = size / min(h, w)
    nh, nw = max(size, round(h * k)), max(size, round(w * k))
    if (nh, nw) != (h, w):
        x = F.interpolate(x, size=(nh, nw), mode="area") if k < 1 else \
            F.interpolate(x, size=(nh, nw), mode="bilinear", align_corners=False)
    y0, x0 = (nh - size) // 2, (nw - size) // 2
    return x[..., y0:y0 + size, x0:x0 + size]


class TokenEncoder(nn.Module):
    """Post-norm transformer encoder over the token sequence (§3.3 / §3.7), (B, N, D) -> (B, N, D)."""

    def __init__(self, dim: int, heads: int, layers: int, ffn_mult: int, dropout: float) -> None:
        super().__init__()
        layer = nn.TransformerEncoderLayer(dim, heads, dim * ffn_mult, dropout, activation="gelu", batch_first=True)
        self.layers = nn.TransformerEncoder(layer, layers, enable_nested_tensor=False)

    def forward(self, x: torch.Tensor, return_attention: bool = False) -> tuple[torch.Tensor, torch.Tensor | None]:
        if not return_attention:
            return self.layers(x), None
        *first, last = self.layers.layers
        for layer in first:
            x = layer(x)
        with torch.no_grad():  # diagnostics only: the last layer's self-attention, mean over heads
            q = last.norm1(x) if last.norm_first else x
            attn = last.self_attn(q, q, q, need_weights=True, average_attn_weights=True)[1]  # (B, N, N)
        return last(x), attn


class QueryDecoder(nn.Module):
    """Learned queries attending to the encoder memory: Q^2 density, 1 traffic, L waypoint queries.

    Query embedding = learned vector + (density queries only) the 2-D sine encoding of its grid cell.
    """

    def __init__(self, dim: int, heads: int, layers: int, ffn_mult: int, dropout: float, density_grid: int,
                 n_waypoints: int = N_WAYPOINTS) -> None:
        super().__init__()
        nd = density_grid * density_grid
        self.groups = {"density": slice(0, nd), "traffic": slice(nd, nd + 1),
                       "waypoints": slice(nd + 1, nd + 1 + n_waypoints)}
        self.n_queries = nd + 1 + n_waypoints
        self.query = nn.Parameter(torch.zeros(self.n_queries, dim))
        nn.init.trunc_normal_(self.query, std=0.02)
        pos = torch.zeros(self.n_queries, dim)
        pos[:nd] = sine_position_encoding(density_grid, density_grid, dim)
        self.register_buffer("query_pos", pos, persistent=False)
        layer = nn.TransformerDecoderLayer(dim, heads, dim * ffn_mult, dropout, activation="gelu", batch_first=True)
        self.layers = nn.TransformerDecoder(layer, layers, norm=nn.LayerNorm(dim))

    def forward(self, memory: torch.Tensor, return_attention: bool = False,
                ) -> tuple[torch.Tensor, torch.Tensor | None]:
        """memory (B, N, D) -> query features (B, Nq, D) [, last layer's cross-attention (B, Nq, N)]."""
        tgt = (self.query + self.query_pos).expand(memory.shape[0], -1, -1)  # (B, Nq, D)
        if not return_attention:
            return self.layers(tgt, memory), None
        *first, last = self.layers.layers
        x = tgt
        for layer in first:
            x = layer(x, memory)
        with torch.no_grad():  # diagnostics only: the input of the last cross-attention, as the layer computes it
            if last.norm_first:
                q = last.norm2(x + last._sa_block(last.norm1(x), None, None))
            else:
                q = last.norm1(x + last._sa_block(x, None, None))
            attn = last.multihead_attn(q, memory, memory, need_weights=True, average_attn_weights=True)[1]
        return self.layers.norm(last(x, memory)), attn


def attention_summary(layout: TokenLayout, enc: torch.Tensor, dec: torch.Tensor,
                      groups: Mapping[str, slice]) -> dict[str, torch.Tensor]:
    """Attention mass per sensor (source) from the last encoder / decoder layer (heads averaged).

    ``encoder`` (B, N): attention each token receives, mean over all query tokens; ``encoder/<source>`` (B,):
    its sum over the source's tokens. ``decoder/<group>`` (B, N): cross-attention of the group's queries
    (density / traffic / waypoints), mean over them; ``decoder/<group>/<source>`` (B,): its sum per source.
    Per-source values of one map sum to 1.
    """
    out: dict[str, torch.Tensor] = {}
    maps = {"encoder": enc.mean(1)} | {f"decoder/{g}": dec[:, sl].mean(1) for g, sl in groups.items()}
    for key, m in maps.items():
        out[key] = m
        for s in layout.sources:
            out[f"{key}/{s.name}"] = m[:, s.start:s.stop].sum(-1)
    return out


def build_heads(cfg: ModelConfig, rig: RigConfig | None) -> Heads:
    """The output heads of `cfg` (with the LiDAR-BEV density path when ``cfg.density_bev``, sized by `rig`)."""
    bev = None
    if cfg.density_bev:
        lid = rig.lidar
        bev = BevDensityHead(LIDAR_CHANNELS, cfg.density_bev, lid.bev_size, lid.bev_px_per_m, lid.bev_back_m)
    focus = None
    if cfg.light_focus:
        opponent = None
        if cfg.light_focus_opponent:  # the view's normalisation, from its one source (configs/data/collect.yaml)
            norm = load_norm_config()
            opponent = (tuple(norm.rgb_mean), tuple(norm.rgb_std))
        focus = FocusLightHead(RGB_CHANNELS, cfg.light_focus, cfg.light_focus_window, cfg.light_focus_pool, opponent)
    return Heads(cfg.embed_dim, cfg.density_grid, cfg.density_hidden, cfg.density_cell_dim, cfg.gru_hidden,
                 cfg.density_decoder, bev, focus, cfg.light_query)


def head_inputs(cfg: ModelConfig, batch: Sample) -> dict[str, torch.Tensor | None]:
    """The image inputs the heads read beside the query features: the LiDAR BEV (``density_bev``) and the focus
    view (``light_focus``), None where not configured."""
    return {"lidar": batch.lidar if cfg.density_bev else None, "focus": batch.rgb_focus if cfg.light_focus else None}


def dvs_view_sizes(cfg: ModelConfig, rig: RigConfig | None) -> dict[str, int]:
    """DVS source -> the RGB view square its event input is mapped to (``dvs_geometry: view``; else empty)."""
    if not (cfg.dvs_views and cfg.dvs_geometry == "view"):
        return {}
    v = rig.views
    return {f"dvs_{d}": v.front if d == "front" else v.side for d in cfg.dvs_views}


class InterFuser(nn.Module):
    """The driving model: ``forward(batch: Sample) -> ModelOutput`` (module docstring has the data path)."""

    def __init__(self, cfg: ModelConfig) -> None:
        super().__init__()
        self.cfg = cfg
        widths = dict(channels_last=cfg.channels_last, stem_width=cfg.backbone_stem_width,
                      channels=cfg.backbone_channels)
        self.rgb_backbone = Backbone(cfg.rgb_backbone, RGB_CHANNELS, cfg.rgb_stage, **widths) \
            if cfg.rgb_views else None
        self.lidar_backbone = Backbone(cfg.lidar_backbone, LIDAR_CHANNELS, cfg.lidar_stage, **widths) \
            if cfg.lidar else None
        self.dvs_backbone = Backbone(cfg.dvs_backbone, DVS_CHANNELS, cfg.dvs_stage, **widths) \
            if cfg.dvs_views else None
        self.init_log: list[str] = []  # what was loaded / transferred at construction
        if cfg.pretrained is not None:
            keys = load_pretrained(self.rgb_backbone, cfg.pretrained)
            self.init_log.append(f"rgb_backbone: {len(keys)} tensors from {cfg.pretrained}")
        if self.dvs_backbone is not None and cfg.dvs_init == "rgb":
            keys = transfer_rgb_to_dvs(self.rgb_backbone.state_dict(), self.dvs_backbone)
            self.init_log.append(f"dvs_backbone: {len(keys)} tensors transferred from rgb_backbone")
        channels = {m: b.out_channels for m, b in self.backbones().items()}
        self.tokenizer = Tokenizer(cfg.sources, channels, cfg.embed_dim)
        self.encoder = TokenEncoder(cfg.embed_dim, cfg.heads, cfg.enc_layers, cfg.ffn_mult, cfg.dropout)
        self.decoder = QueryDecoder(cfg.embed_dim, cfg.heads, cfg.dec_layers, cfg.ffn_mult, cfg.dropout,
                                    cfg.density_grid)
        rig = load_rig(cfg.rig) if cfg.density_bev or cfg.dvs_views else None
        self.heads = build_heads(cfg, rig)
        self.view_size = dvs_view_sizes(cfg, rig)  # source -> square size its input is mapped to
        self.nominal_layout = self.token_layout(input_shapes(cfg.rig))  # at the config rig's input sizes

    def backbones(self) -> dict[str, Backbone]:
        """Modality (``rgb`` / ``lidar`` / ``dvs``) -> its backbone, for the configured modalities."""
        out = {"rgb": self.rgb_backbone, "lidar": self.lidar_backbone, "dvs": self.dvs_backbone}
        return {k: v for k, v in out.items() if v is not None}

    def token_layout(self, shapes: Mapping[str, tuple[int, ...]]) -> TokenLayout:
        """The token layout for inputs of `shapes` (Sample field -> (C, H, W)), without running the model."""
        bb = self.backbones()
        size = {s: (self.view_size[s],) * 2 if s in self.view_size else tuple(shapes[s][-2:]) for s in self.cfg.sources}
        grids = {s: bb[modality(s)].grid(size[s]) for s in self.cfg.sources}
        return TokenLayout.from_grids(grids)

    def source_input(self, batch: Sample, source: str) -> torch.Tensor:
        """The tensor `source`'s backbone sees: the batch field, mapped to its view square if configured."""
        x = getattr(batch, source)
        return square_view(x, self.view_size[source]) if source in self.view_size else x

    def feature_maps(self, batch: Sample) -> dict[str, torch.Tensor]:
        """Source -> backbone feature map (B, C_m, h, w); same-size views of one backbone run as one batch."""
        out: dict[str, torch.Tensor] = {}
        for m, backbone in self.backbones().items():
            groups: dict[tuple[int, ...], list[torch.Tensor]] = {}
            names_of: dict[tuple[int, ...], list[str]] = {}
            for s in self.cfg.sources:
                if modality(s) == m:
                    x = self.source_input(batch, s)
                    groups.setdefault(tuple(x.shape[1:]), []).append(x)
                    names_of.setdefault(tuple(x.shape[1:]), []).append(s)
            for shape, xs in groups.items():
                names = names_of[shape]
                x = xs[0] if len(xs) == 1 else torch.cat(xs, dim=0)  # (G B, C, H, W)
                f = backbone(x.float())  # (G B, C_m, h, w)
                out.update(zip(names, f.split(xs[0].shape[0], dim=0), strict=True))
        return out

    def forward(self, batch: Sample, return_attention: bool = False) -> ModelOutput:
        """Raw head outputs for a collated batch; `return_attention` adds per-sensor attention diagnostics
        (``attention_summary``) at the cost of recomputing the last layers' attention weights."""
        tokens, layout = self.tokenizer(self.feature_maps(batch))  # (B, N, D)
        memory, enc_attn = self.encoder(tokens, return_attention)
        hs, dec_attn = self.decoder(memory, return_attention)  # (B, Nq, D)
        g = self.decoder.groups
        out = self.heads(hs[:, g["density"]], hs[:, g["traffic"].start], hs[:, g["waypoints"]], batch.speed,
                         batch.target_point, batch.command, **head_inputs(self.cfg, batch))
        if return_attention:
            out.attention = attention_summary(layout, enc_attn, dec_attn, g)
        return out


def build_model(cfg: ModelConfig) -> InterFuser:
    """The model for `cfg`: timm backbones built with ``pretrained=False``; the RGB backbone loaded from
    ``cfg.pretrained`` (a local file) when set; the DVS backbone transferred from the RGB one when
    ``cfg.dvs_init == "rgb"`` (``model.init_log`` says what happened)."""
    return InterFuser(cfg)


def fuse_for_inference(model: InterFuser) -> InterFuser:
    """An eval-only copy of `model` with every backbone's Conv2d -> BatchNorm2d pairs folded into one conv
    (``torch.fx`` conv-bn fusion): the same outputs up to float rounding with fewer ops per forward (the
    closed-loop agent's batch-1 case). Not for training (BatchNorm is gone) nor for checkpoints (its
    backbones' state-dict keys differ); keep and save the original."""
    fused = copy.deepcopy(model).eval()
    for backbone in fused.backbones().values():
        backbone.body = fx_fuse_conv_bn(backbone.body)
    extra = getattr(fused, "fuse_inference_extra", None)  # a family's own folding (idvs_snn: its SNN's BNs)
    if extra is not None:
        extra()
    return fused
