"""EventDC (Yan et al., NeurIPS 2025): three encoders, EMA per encoder stage, LDF per decoder stage.

docs/model.md describes the method. Every default the paper states, and each of our choices where it
is silent, is a field of :class:`EventDCConfig`; the presets and the ablation switches are overrides
of it (``build_model("eventdc", ldf=False)``), so that a checkpoint rebuilds its exact variant.
"""

from __future__ import annotations

import dataclasses
import warnings
from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from eventdc.errors import EventDCError
from eventdc.models.event_motion import EventCorrelation, event_time_planes
from eventdc.models.encoders import BasicBlock, Encoder, effb0_encoder, make_norm, resnet_encoder
from eventdc.models.fusion import EMA, LDF
from eventdc.models.heads import GuideStem, ResidualHead, fill_inputs
from eventdc.models.propagation import FILL_LEVELS, FILLS, fill_level
from eventdc.models.registry import register_model
from eventdc.ops.dispatch import tracing

BACKBONES = ("resnet", "effb0")
EVENT_FUSIONS = ("modulate", "early")
HEADS = ("paper", "residual")


@dataclass
class EventDCConfig:
    backbone: str = "resnet"  # "resnet" (stem + basic-block stages) or "effb0"
    channels: tuple[int, ...] = (64, 128, 256, 256, 256)
    strides: tuple[int, ...] = (1, 2, 2, 2, 2)
    blocks: int = 2  # basic blocks per encoder stage
    stem_stride: int = 1  # 2: the stem halves the resolution (real-time variants)
    norm: str = "batch"
    event_channels: int = 5  # 5-bin voxel grid by default; 2 for polarity counts, 3 for event frames
    depth_scale: float = 10.0  # metres per unit inside the network (inputs divided, output multiplied)
    head_blocks: int = 1  # paper head: basic blocks before its 3x3 conv to depth
    # Paper head only. False: when stage 0 is strided, predict at its resolution and upsample the depth
    # bilinearly (cheap, but blurs every edge) instead of upsampling features to full resolution.
    full_resolution_head: bool = True
    # "paper": basic block(s) + conv to depth. "residual" (ours, models/heads.py): a log-depth
    # correction over a closest-depth fill of the sparse input at full resolution, guided by
    # full-resolution features of [RGB, events, sparse, validity, fill]; LiDAR points kept with a
    # learned trust; strictly positive output.
    head: str = "paper"
    # Residual head: the dense initial depth under the correction (models/propagation.depth_fill): "closest"
    # (each cell's closest point) or "mean" (the mean inverse depth of its points).
    fill: str = "closest"
    guide_channels: int = 16  # residual head: width of its guidance (at H/2, from the full-resolution input)
    # Residual head: basic blocks of its width at H/2 after its first conv, where the decoder's context
    # meets the full-resolution guidance (ours; 0: one conv, as the CPU presets; docs/model.md).
    residual_blocks: int = 0
    propagation_steps: int = 0  # residual head: convex propagation steps after the replacement
    # Residual head: n > 0 integrates predicted depth gradients after the propagation (OGNI-DC's depth
    # integration, n conjugate-gradient steps, anchored to the depth so far by a learned weight; ours here).
    integration_steps: int = 0
    # Residual head with integration_steps: predict the gradients as a correction of the propagated depth's
    # own, so that the integration starts as the identity (design round 12; False: round 10's absolute ones).
    integration_residual: bool = False
    # Residual head: step i's neighbours lie propagation_dilations[i % len] px away (ours; (1,) = 3x3 steps).
    propagation_dilations: tuple[int, ...] = (1,)
    lidar_trust: bool = True  # residual head: learn how much to trust each LiDAR point (False: keep all)
    # Residual head: > 0 predicts each point's probability of being misaligned (loss.w_mis trains it) and
    # drops the points above this probability before the fill (ours; docs/model.md, "Misaligned LiDAR points").
    misalignment_gate: float = 0.0
    # Residual head: k > 0 starts a measured pixel's correction from the closest point of its k×k window
    # (odd k), so that a distrusted point takes its nearest neighbour's depth (ours; same section).
    point_fallback: int = 0
    # Residual head: k > 0 predicts each pixel's probability of lying on a moving object (loss.w_moving
    # trains it against the data's motion masks) and, last, blends by it the closest LiDAR point of the
    # pixel's k×k window (odd k) into the depth (ours; docs/model.md, "Motion fill"). Several windows
    # (k1, k2, ...): the head also predicts a per-pixel softmax over them and blends the mixture of
    # their closest points, so that the window can follow how far the object moved. Like guide_channels,
    # unused by the paper's head, so that head="paper" stays a one-override ablation of the CPU presets.
    motion_fill: int | tuple[int, ...] = 0
    # Residual head: m > 0 predicts each pixel's image velocity and moves each LiDAR point by it times the
    # time from its capture to the image, at most m px, before the replacement and the motion fill
    # (loss.w_deskew trains it against the engine's lidar_motion; ours; docs/model.md, "Deskew"). It reads
    # ``sparse_time`` (data.options.point_times: true); without it, every instant is 0 (no deskew; a warning).
    deskew_max_px: float = 0.0
    # Residual head with deskew_max_px: predict the velocity with layers of its own instead of two channels of
    # the output shared with the depth (design round 15: L_deskew weighted 3 in the shared layers bought the
    # moving objects at the expense of the rest).
    velocity_branch: bool = False
    # Residual head with deskew_max_px: k > 0 blends into each pixel's velocity a confidence-weighted mean over
    # its k×k window (heads.pool_velocity), so that points far from events take their object's velocity
    # (ours; design round 18: the learned displacement's slope is 0.10 on moving points without events
    # within 3 px, 0.40 with).
    velocity_pooling: int = 0
    # Residual head: r > 0 adds to the guidance projections of an event correlation volume at H/2 (the early
    # half of the voxel grid's time bins against the late half shifted by up to r cells; models/event_motion.py):
    # the motion cue a convolution cannot form (ours; design round 16). Without events there is none.
    event_correlation: int = 0
    # Residual head: the guidance also sees each pixel's mean event time and event magnitude (models/event_motion.py):
    # the spatial slope of the mean time is an edge's inverse speed (ours; design round 17). None without events.
    guide_event_time: bool = False
    # Residual head: the guidance also sees each pixel's viewing ray ((u - cx) / fx, (v - cy) / fy, from
    # the input's K), so that a translation-invariant network can tell where the ego's flow points
    # (radially out of the principal point) in a crop (ours; for the deskew).
    guide_rays: bool = False
    # Residual head: the guidance also sees how far the fill reached for each pixel (fill_level scaled to
    # [0, 1]; 0 at a point), so that the head knows where it extrapolates into a LiDAR hole (ours; round 8).
    guide_fill_level: bool = False
    # Ablation switches (the paper's variants i-ix) and the early-fusion control.
    use_events: bool = True
    event_fusion: str = "modulate"  # "early": events as extra RGB-encoder input channels, no EMA/LDF
    deformable: bool = True  # False: plain 3x3 convs where EMA and LDF use DCNs
    ema: bool = True
    # EMA at the encoder stages from this one on (0: every stage, the paper's), the plain fusion conv of
    # ema=False at the stages before: EMA's cost is mostly at the finest stages (ours; design round 19).
    ema_first_stage: int = 0
    # EMA aligns the RGB feature too (the paper's); False: the depth only (ours; design round 20, for the latency).
    ema_align_rgb: bool = True
    ldf: bool = True
    encoder_learn_mask: bool = False  # the rebuttal: EMA learns offsets only
    scale_init: float = 1.0  # initial alpha and beta
    dcn_backend: str | None = None  # None: eventdc.ops' default ("numba"); or "torch", "torchvision"

    def validate(self) -> "EventDCConfig":
        if self.backbone not in BACKBONES:
            raise EventDCError(f"unknown backbone {self.backbone!r} (choose from {', '.join(BACKBONES)})")
        if self.event_fusion not in EVENT_FUSIONS:
            raise EventDCError(f"unknown event_fusion {self.event_fusion!r} (choose from {', '.join(EVENT_FUSIONS)})")
        if self.backbone == "resnet" and (len(self.channels) != len(self.strides) or not self.channels):
            raise EventDCError(f"channels {self.channels} and strides {self.strides} must have the same length")
        if any(s not in (1, 2) for s in (*self.strides, self.stem_stride)):
            raise EventDCError(f"strides must be 1 or 2, got {self.strides}, stem_stride {self.stem_stride}")
        if self.head not in HEADS:
            raise EventDCError(f"unknown head {self.head!r} (choose from {', '.join(HEADS)})")
        dilations = self.propagation_dilations
        dilations = (dilations,) if isinstance(dilations, int) else dilations
        self.propagation_dilations = tuple(int(d) for d in dilations)
        if not self.propagation_dilations or min(self.propagation_dilations) < 1:
            raise EventDCError(f"propagation_dilations must be positive integers, got {self.propagation_dilations}")
        if self.fill not in FILLS:
            raise EventDCError(f"unknown fill {self.fill!r} (choose from {', '.join(FILLS)})")
        if not 0.0 <= self.misalignment_gate < 1.0:
            raise EventDCError(f"misalignment_gate must be in [0, 1), got {self.misalignment_gate}")
        if isinstance(self.motion_fill, (list, tuple)):
            self.motion_fill = tuple(int(k) for k in self.motion_fill)
        windows = self.motion_fill if isinstance(self.motion_fill, tuple) else (self.motion_fill,)
        for name, values in (("point_fallback", (self.point_fallback,)), ("motion_fill", windows)):
            if not values or any(k < 0 or (k and k % 2 == 0) for k in values) or (len(values) > 1 and 0 in values):
                raise EventDCError(f"{name} must be 0 or odd window sizes, got {getattr(self, name)}")
        residual_only = ("misalignment_gate", "point_fallback", "deskew_max_px", "guide_rays", "guide_fill_level",
                         "residual_blocks", "integration_steps", "integration_residual", "event_correlation",
                         "guide_event_time", "velocity_pooling")
        if any(getattr(self, name) for name in residual_only) and self.head != "residual":
            raise EventDCError(f"{', '.join(residual_only)} need head='residual'")
        if self.event_correlation < 0 or (self.event_correlation and self.event_channels < 3):
            raise EventDCError(f"event_correlation must be 0 or a radius >= 1 over a voxel grid of >= 3 time bins, got "
                               f"{self.event_correlation} with event_channels={self.event_channels}")
        if self.guide_event_time and self.event_channels < 2:
            raise EventDCError(f"guide_event_time needs a voxel grid of >= 2 time bins, got "
                               f"event_channels={self.event_channels}")
        if self.fill != "closest" and self.head != "residual":
            raise EventDCError(f"fill={self.fill!r} needs head='residual' (the paper's head has no fill)")
        if not (self.deskew_max_px >= 0 and self.deskew_max_px < float("inf")):
            raise EventDCError(f"deskew_max_px must be a finite number >= 0, got {self.deskew_max_px}")
        if self.head == "residual" and (self.guide_channels < 1 or min(self.propagation_steps, self.residual_blocks,
                                                                       self.integration_steps) < 0):
            raise EventDCError(f"residual head needs guide_channels >= 1 and propagation_steps, residual_blocks, "
                               f"integration_steps >= 0, got {self.guide_channels}, {self.propagation_steps}, "
                               f"{self.residual_blocks}, {self.integration_steps}")
        if self.velocity_pooling < 0 or (self.velocity_pooling and (self.velocity_pooling % 2 == 0
                                                                     or not self.deskew_max_px)):
            raise EventDCError(f"velocity_pooling must be 0 or an odd window size, with deskew_max_px > 0; got "
                               f"{self.velocity_pooling} with deskew_max_px={self.deskew_max_px}")
        if self.velocity_branch and not self.deskew_max_px:
            raise EventDCError("velocity_branch=True predicts the deskew's velocity: it needs deskew_max_px > 0")
        if self.integration_residual and not self.integration_steps:
            raise EventDCError("integration_residual=True corrects the integrated gradients: it needs integration_steps > 0")
        if self.ema_first_stage < 0:
            raise EventDCError(f"ema_first_stage must be >= 0, got {self.ema_first_stage}")
        if self.event_fusion == "early" and (self.ema or self.ldf):
            raise EventDCError("event_fusion='early' is the control without EMA/LDF: set ema=False, ldf=False")
        return self

    @property
    def event_time_planes(self) -> bool:
        """Whether the guidance gets guide_event_time's planes (there are none without events)."""
        return self.guide_event_time and self.use_events

    @property
    def modulating(self) -> bool:
        return self.use_events and self.event_fusion == "modulate"


def _upsample(c_in: int, c_out: int, norm, factor: int) -> nn.Sequential:
    conv = (nn.ConvTranspose2d(c_in, c_out, 3, 2, 1, output_padding=1, bias=False) if factor == 2 else
            nn.Conv2d(c_in, c_out, 3, 1, 1, bias=False))
    return nn.Sequential(conv, norm(c_out), nn.ReLU(inplace=True))


class EventDC(nn.Module):
    """Dict in (``rgb`` B×3×H×W, ``sparse`` B×1×H×W m, ``events`` B×Ce×H×W), dict out.

    Output: ``pred`` (B×1×H×W, m); ``aligned_rgb`` / ``aligned_depth`` (Î_j, Ŝ_j per EMA stage) and
    ``motion_masks`` (m_i per LDF stage, coarse to fine), when those blocks are on.
    """

    def __init__(self, config: EventDCConfig):
        super().__init__()
        self.config = cfg = config.validate()
        norm = make_norm(cfg.norm)
        early = cfg.use_events and cfg.event_fusion == "early"
        rgb_in = 3 + (cfg.event_channels if early else 0)
        if cfg.backbone == "effb0":
            make = lambda c_in, stem_norm: effb0_encoder(c_in)  # noqa: E731
        else:
            make = lambda c_in, stem_norm: resnet_encoder(c_in, cfg.channels, cfg.strides, cfg.blocks,  # noqa: E731
                                                          norm, stem_norm, cfg.stem_stride)
        self.rgb_encoder: Encoder = make(rgb_in, True)
        self.depth_encoder: Encoder = make(1, False)
        self.event_encoder: Encoder | None = make(cfg.event_channels, True) if cfg.modulating else None
        chans, strides = self.rgb_encoder.channels, self.rgb_encoder.strides
        self.output_stride = strides[-1]
        # Keyed by stage, so that EMA's parameter names do not depend on ema_first_stage.
        first_ema = cfg.ema_first_stage if cfg.ema else len(chans)
        if first_ema < len(chans):
            self.ema = nn.ModuleDict({str(j): EMA(c, norm, cfg.modulating, cfg.deformable, cfg.encoder_learn_mask,
                                                  cfg.scale_init, cfg.dcn_backend, cfg.ema_align_rgb)
                                      for j, c in enumerate(chans) if j >= first_ema})
        if first_ema > 0:
            self.fuse = nn.ModuleDict({str(j): nn.Sequential(nn.Conv2d(c, c, 3, padding=1, bias=False), norm(c),
                                                             nn.ReLU(inplace=True))
                                       for j, c in enumerate(chans) if j < first_ema})
        # Decoder: stage j+1 -> j, then a final upsampling to full resolution when stage 0 is strided.
        self.up = nn.ModuleList(_upsample(chans[j + 1], chans[j], norm, strides[j + 1] // strides[j])
                                for j in range(len(chans) - 1))
        if cfg.ldf:
            self.ldf = nn.ModuleList(LDF(chans[j], chans[j] if cfg.modulating else None, cfg.deformable,
                                         cfg.dcn_backend) for j in range(len(chans) - 1))
        if cfg.head == "residual":
            if strides[0] > 4:
                raise EventDCError(f"the residual head needs the first stage at stride <= 4, got {strides[0]}")
            # + sparse, validity, fill [, the two ray coordinates] [, the fill level] [, mean event time, magnitude]
            guide_in = (3 + (cfg.event_channels if cfg.use_events else 0) + 3 + (2 if cfg.guide_rays else 0)
                        + int(cfg.guide_fill_level) + (2 if cfg.event_time_planes else 0))
            self.guide = GuideStem(guide_in, cfg.guide_channels)
            self.event_correlation = (EventCorrelation(cfg.event_correlation, cfg.guide_channels)
                                      if cfg.event_correlation and cfg.use_events else None)
            self.residual_head = ResidualHead(chans[0], cfg.guide_channels, cfg.propagation_steps, cfg.lidar_trust,
                                              cfg.misalignment_gate, cfg.point_fallback, cfg.motion_fill,
                                              cfg.deskew_max_px, cfg.fill, cfg.propagation_dilations,
                                              cfg.residual_blocks, norm, cfg.integration_steps,
                                              cfg.integration_residual, cfg.velocity_branch, cfg.velocity_pooling)
        else:
            n_up = _log2(strides[0]) if cfg.full_resolution_head else 0
            self.to_full = nn.ModuleList(_upsample(chans[0], chans[0], norm, 2) for _ in range(n_up))
            self.head = nn.Sequential(*(BasicBlock(chans[0], chans[0], 1, norm) for _ in range(cfg.head_blocks)),
                                      nn.Conv2d(chans[0], 1, 3, padding=1))
        # Channels-last weights make every conv's output channels-last (PyTorch follows the weight), so
        # oneDNN runs its NHWC kernels instead of reordering each NCHW input and output: eventdc-tiny's eager
        # forward 1.11-1.15x faster at 320x256 on a 2-core CPU (BENCHMARKS.md, "Channels-last weights").
        # The same sums; model.to(memory_format=torch.contiguous_format) undoes it, and the inputs follow.
        self.to(memory_format=torch.channels_last)

    @property
    def resolved_options(self) -> dict:
        """Every option of the config (build_model records them, so a checkpoint outlives preset changes)."""
        return dataclasses.asdict(self.config)

    @property
    def memory_format(self) -> torch.memory_format:
        """The conv weights' layout (channels-last unless ``model.to(memory_format=...)`` changed it)."""
        # The first weight whose two layouts differ (a 1x1 kernel's or a single channel's do not).
        weight = next(p for p in self.parameters() if p.dim() == 4 and p.shape[1] > 1 and p.shape[2] * p.shape[3] > 1)
        last = weight.is_contiguous(memory_format=torch.channels_last)
        return torch.channels_last if last else torch.contiguous_format

    def _check(self, sample: dict) -> tuple[Tensor, Tensor, Tensor | None]:
        needed = ("rgb", "sparse") + (("events",) if self.config.use_events else ()) + (
            ("K",) if self.config.guide_rays else ())
        for key in needed:
            if key not in sample:
                hint = " (the guidance's viewing rays need the intrinsics)" if key == "K" else ""
                raise EventDCError(f"EventDC input has no {key!r} (got keys: {', '.join(sorted(sample))}){hint}")
        if self.config.deskew_max_px and "sparse_time" not in sample:
            # Recordings without a sweep model still run: every point as if captured at the image instant.
            warnings.warn("EventDC input has no 'sparse_time' (each LiDAR point's capture instant: "
                          "data.options.point_times: true, with a calib.yaml lidar_sweep): the deskew leaves the "
                          "points where they were measured", stacklevel=3)
        rgb, sparse = sample["rgb"], sample["sparse"]
        events = sample["events"] if self.config.use_events else None
        b, _, h, w = rgb.shape
        expected = {"rgb": (b, 3, h, w), "sparse": (b, 1, h, w)}
        if self.config.deskew_max_px and "sparse_time" in sample:
            expected["sparse_time"] = (b, 1, h, w)
        if events is not None:
            expected["events"] = (b, self.config.event_channels, h, w)
        for key, shape in expected.items():
            if tuple(sample[key].shape) != shape:
                raise EventDCError(f"EventDC input {key!r} has shape {tuple(sample[key].shape)}, expected {shape}")
        multiple = self.output_stride
        if h % multiple or w % multiple:
            raise EventDCError(f"EventDC needs H and W to be multiples of {multiple}, got {h}x{w}; pad the input "
                               f"(eventdc.infer pads and crops back automatically)")
        if not tracing():  # in the weights' layout, so the stems' convs read their input as is
            layout = self.memory_format
            rgb = rgb.contiguous(memory_format=layout)
            events = None if events is None else events.contiguous(memory_format=layout)
        return rgb, sparse, events

    def forward(self, sample: dict) -> dict:
        rgb, sparse, events = self._check(sample)
        cfg = self.config
        x_rgb = torch.cat((rgb, events), 1) if cfg.use_events and cfg.event_fusion == "early" else rgb
        x_depth = sparse / cfg.depth_scale
        x_event = events
        skips, event_feats, aligned_rgb, aligned_depth = [], [], [], []
        for j in range(len(self.rgb_encoder)):
            x_rgb = self.rgb_encoder[j](x_rgb)  # B×C_j×H/s_j×W/s_j
            x_depth = self.depth_encoder[j](x_depth)
            if self.event_encoder is not None:
                x_event = self.event_encoder[j](x_event)
                event_feats.append(x_event)
            if cfg.ema and j >= cfg.ema_first_stage:
                x_depth, a_rgb, a_depth = self.ema[str(j)](x_rgb, x_depth, x_event if self.event_encoder else None)
                aligned_rgb.append(a_rgb)
                aligned_depth.append(a_depth)
            else:
                x_depth = self.fuse[str(j)](x_rgb + x_depth)
            skips.append(x_depth)  # F_j: next depth stage input and decoder skip
        out = {}
        d, masks = skips[-1], []
        for j in reversed(range(len(self.up))):
            d = self.up[j](d) + skips[j]
            if cfg.ldf:
                d, mask = self.ldf[j](d, event_feats[j] if event_feats else None)
                masks.append(mask)
        if cfg.head == "residual":
            s = sparse / cfg.depth_scale
            fill, has_points, validity = fill_inputs(s, cfg.fill)
            guide_in = [rgb] + ([events] if cfg.use_events else []) + [s, validity, fill]
            if cfg.guide_rays:
                guide_in.append(pixel_rays(sample["K"], *rgb.shape[-2:]).to(rgb.dtype))
            if cfg.guide_fill_level:
                guide_in.append(fill_level(s) / (FILL_LEVELS + 1))
            if cfg.event_time_planes:
                guide_in.append(event_time_planes(events))
            guide = self.guide(guide_in)  # B×g×H/2×W/2
            if self.event_correlation is not None:
                guide = guide + self.event_correlation(events)
            times = sample.get("sparse_time")
            if cfg.deskew_max_px and times is None:
                times = torch.zeros_like(s)
            head = self.residual_head(d, guide, s, fill, has_points, times)
            out["pred"] = head["depth"] * cfg.depth_scale
            out["initial"] = head["initial"] * cfg.depth_scale
            out["lidar_trust"] = head["lidar_trust"]
            for key in ("misalignment", "moving", "motion_window_weights", "lidar_displacement"):
                if key in head:
                    out[key] = head[key]
        else:
            for up in self.to_full:
                d = up(d)
            pred = self.head(d) * cfg.depth_scale
            if pred.shape[-2:] != rgb.shape[-2:]:
                pred = F.interpolate(pred, size=rgb.shape[-2:], mode="bilinear", align_corners=False)
            out["pred"] = pred if self.training else pred.clamp_min(0.0)
        if cfg.ema:
            out["aligned_rgb"], out["aligned_depth"] = aligned_rgb, aligned_depth
        if cfg.ldf:
            out["motion_masks"] = masks
        return out


def pixel_rays(K: Tensor, height: int, width: int) -> Tensor:
    """Each pixel's viewing ray on the z = 1 plane, ((u - cx) / fx, (v - cy) / fy): B×2×H×W from K (B×3×3)."""
    K = K.reshape(-1, 3, 3)
    u = torch.arange(width, dtype=K.dtype, device=K.device).view(1, 1, width)
    v = torch.arange(height, dtype=K.dtype, device=K.device).view(1, height, 1)
    x = (u - K[:, 0, 2].view(-1, 1, 1)) / K[:, 0, 0].view(-1, 1, 1)
    y = (v - K[:, 1, 2].view(-1, 1, 1)) / K[:, 1, 1].view(-1, 1, 1)
    return torch.stack([x.expand(-1, height, width), y.expand(-1, height, width)], 1)


def _log2(stride: int) -> int:
    n = stride.bit_length() - 1
    if 1 << n != stride:
        raise EventDCError(f"first-stage stride {stride} is not a power of two")
    return n


def _build(base: dict, overrides: dict) -> EventDC:
    params = {**base, **overrides}  # the registry checked the overrides against EventDCConfig
    for key in ("channels", "strides"):
        if key in params:
            params[key] = tuple(int(v) for v in params[key])
    return EventDC(EventDCConfig(**params))


PRESETS: dict[str, tuple[str, dict]] = {
    "eventdc": ("EventDC at paper size (ResNet encoders 64/128/256/256/256)", {}),
    "eventdc-half": ("EventDC with half the channels", {"channels": (32, 64, 128, 128, 128)}),
    "eventdc-quarter": ("EventDC with a quarter of the channels", {"channels": (16, 32, 64, 64, 64)}),
    "eventdc-effb0": ("EventDC with EfficientNet-B0 encoders (no pretrained weights)", {"backbone": "effb0"}),
    # The CPU variants: encoders from 1/4 resolution (4 stages), and our residual head with
    # event-guided propagation for full-resolution depth (docs/model.md; cpu-bench v2's pilot chose it)
    # the motion fill on moving objects (design round 3, benchmarks/design.py), and the learned deskew
    # with the viewing rays in the guidance (design round 5), each pixel's mean event time and magnitude in the
    # guidance (eventdc-tiny only, design round 17): eventdc-tiny needs ``K`` and reads ``sparse_time``.
    "eventdc-tiny": ("EventDC for real-time CPU inference (encoders from 1/4 resolution, residual head at full "
                     "resolution, learned LiDAR deskew)",
                     {"channels": (16, 32, 48, 64), "strides": (2, 2, 2, 2), "stem_stride": 2, "blocks": 1,
                      "head_blocks": 0, "full_resolution_head": False, "head": "residual", "guide_channels": 24,
                      "propagation_steps": 12, "motion_fill": 5, "deskew_max_px": 16, "guide_rays": True,
                      "guide_event_time": True}),
    # eventdc-small took eventdc-tiny's motion fill, deskew and rays after design round 6, from one
    # validation run (BENCHMARKS.md, "Design rounds 6 to 13"); like tiny it needs ``K`` and reads
    # ``sparse_time``.
    "eventdc-small": ("EventDC, mid-size CPU variant: eventdc-tiny's layout, wider, two blocks per stage",
                      {"channels": (24, 48, 96, 160), "strides": (2, 2, 2, 2), "stem_stride": 2, "blocks": 2,
                       "head_blocks": 0, "full_resolution_head": False, "head": "residual", "guide_channels": 32,
                       "propagation_steps": 12, "motion_fill": 5, "deskew_max_px": 16, "guide_rays": True}),
}
# eventdc-tiny before cpu-bench v2 (the paper's head at 1/4 resolution, upsampled): the overrides that
# rebuild it from today's preset, for checkpoints trained then. Checkpoints of cpu-bench v2's tiny,
# before design round 3, load as they were without help (legacy_overrides).
TINY_V1 = {"channels": (16, 24, 48, 80), "head": "paper", "propagation_steps": 0, "motion_fill": 0}


def legacy_overrides(model: nn.Module, overrides: dict, weights: dict) -> dict:
    """Overrides that rebuild the model a checkpoint's ``weights`` were trained as, when its recorded
    ``overrides`` predate a preset change (checkpoints that record no resolved options):
    - every such checkpoint predates design round 5, so it has no deskew, no viewing rays and no event time;
    - eventdc-tiny checkpoints from before design round 3 have no motion-fill channel (one output
      channel fewer in the residual head) and record no ``motion_fill``."""
    if not isinstance(model, EventDC) or getattr(model, "residual_head", None) is None:
        return {}
    defaults = {f.name: f.default for f in dataclasses.fields(EventDCConfig)}
    legacy = {key: defaults[key] for key in ("deskew_max_px", "guide_rays", "guide_event_time")
              if key not in overrides and getattr(model.config, key) != defaults[key]}
    out = weights.get("residual_head.out.weight")
    if model.config.motion_fill and "motion_fill" not in overrides and out is not None:
        n_out = model.residual_head.n_out - (2 if "deskew_max_px" in legacy else 0)  # the two velocity channels
        if out.shape[1] == n_out - 1:
            legacy["motion_fill"] = 0
    return legacy


def _register(name: str, description: str, base: dict) -> None:
    def factory(**overrides) -> EventDC:
        return _build(base, overrides)
    factory.__doc__ = description
    register_model(name, description, options=EventDCConfig)(factory)


for _name, (_description, _base) in PRESETS.items():
    _register(_name, _description, _base)

