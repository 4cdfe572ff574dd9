"""EventDC's losses (docs/model.md, "Losses"): ``L = L_re + w_str·L_str + w_mot·L_mot (+ w_mis·L_mis
+ w_moving·L_moving + w_deskew·L_deskew)``.

``build_loss(config)`` gives a module called as ``loss(output, sample) -> (total, terms)``, where
``output`` is a model's dict and ``sample`` the batch dict (``gt``, optional ``valid``). Terms whose
intermediates a model does not produce (a baseline has no aligned features or motion masks) are
skipped, so one loss config serves every model. A model may add its own terms as ``output["aux_losses"]``
(name -> scalar, already weighted by the model, e.g. SigNet's degradation bridge); they are added to the
total as ``aux_<name>``. Every term is a per-image mean, then averaged over
the batch, so the value does not depend on the batch size.

Units: the paper's ``L_re`` is in metres (``unit_m=1``) over every valid GT pixel. With GT to 200 m
the far field then dominates the loss (pixels beyond 50 m, 7 % of them, carried half the squared
error on fullsyn-cpu) and ``L_str`` is negligible beside it. ``unit_m`` measures the depth errors of
``L_re`` and ``L_mot`` in that unit instead, and ``max_depth_m`` leaves GT beyond it unsupervised
(KITTI's GT stops at 80 m). docs/training.md gives the cpu-bench choice.

``L_mis`` (ours, beyond the paper; off by default) trains a model's ``misalignment`` output (the residual
head's per-point probability that a LiDAR point is off the GT at its pixel, which its misalignment
gate uses) by binary cross-entropy against the GT's answer. It is the probability's only training
signal: the gate is a hard threshold, so no gradient of the depth loss reaches it (docs/model.md).
``L_moving`` (ours; off by default) trains a model's ``moving`` output (the residual head's per-pixel
probability of a moving object, which its motion fill blends by) against the data's motion masks; the
depth loss reaches it too, through the blend. It needs a dataset with masks (the data engine's have).
``L_deskew`` (ours; off by default) trains a model's ``lidar_displacement`` (the residual head's
per-point image motion from the point's capture to the image instant, by which its deskew moves the
point) against the data engine's ``lidar_motion``: the mean end-point error in pixels over the points
(with motion masks, over those of moving objects plus over the others). The deskew moves points by
rounding, so this is its only training signal.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from eventdc.errors import EventDCError


@dataclass
class LossConfig:
    w_re: float = 1.0
    w_str: float = 1.0
    w_mot: float = 0.1
    unit_m: float = 1.0  # depth errors in this unit (m); the paper: metres
    max_depth_m: float = 0.0  # > 0: GT beyond this depth is not supervised; 0: every valid pixel
    w_mis: float = 0.0  # > 0: train output["misalignment"] against each point's misalignment (L_mis)
    w_moving: float = 0.0  # > 0: train output["moving"] against the batch's motion masks (L_moving)
    w_deskew: float = 0.0  # > 0: train output["lidar_displacement"] against the batch's lidar_motion (L_deskew)

    def validate(self) -> "LossConfig":
        for name in ("w_re", "w_str", "w_mot", "max_depth_m", "w_mis", "w_moving", "w_deskew"):
            value = getattr(self, name)
            if not math.isfinite(value) or value < 0:
                raise EventDCError(f"loss.{name} must be a finite number >= 0, got {value}")
        if not math.isfinite(self.unit_m) or self.unit_m <= 0:
            raise EventDCError(f"loss.unit_m must be a finite number > 0, got {self.unit_m}")
        return self


def _per_image_mean(values: Tensor, weights: Tensor) -> Tensor:
    """Mean of ``values`` over the pixels where ``weights`` > 0, per image, then over images with any."""
    dims = tuple(range(1, values.dim()))
    count = weights.sum(dims)
    per_image = (values * weights).sum(dims) / count.clamp_min(1)
    has_pixels = count > 0
    if not bool(has_pixels.any()):
        return values.sum() * 0.0  # keeps the graph; no valid pixel contributes nothing
    return per_image[has_pixels].mean()


def reconstruction_loss(pred: Tensor, gt: Tensor, valid: Tensor) -> Tensor:
    """``L_re``: mean of (D−Z)² + |D−Z| over the valid GT pixels."""
    err = pred - gt
    return _per_image_mean(err * err + err.abs(), valid.float())


def _gradients(x: Tensor) -> tuple[Tensor, Tensor]:
    return x[..., :, 1:] - x[..., :, :-1], x[..., 1:, :] - x[..., :-1, :]


def _structure_map(feature: Tensor) -> Tensor:
    # B×C×h×w -> B×1×h×w, scale-free so that the RGB and depth branches are comparable.
    m = feature.mean(1, keepdim=True)
    return m / m.abs().mean((2, 3), keepdim=True).clamp_min(1e-6)


def structure_loss(aligned_rgb: list[Tensor], aligned_depth: list[Tensor]) -> Tensor:
    """``L_str``: L1 between the x/y gradients of the aligned RGB and depth features, stage mean."""
    if len(aligned_rgb) != len(aligned_depth) or not aligned_rgb:
        raise EventDCError(f"structure loss needs matching non-empty stage lists, got "
                           f"{len(aligned_rgb)} RGB and {len(aligned_depth)} depth features")
    total = aligned_rgb[0].sum() * 0.0
    for rgb_feat, depth_feat in zip(aligned_rgb, aligned_depth):
        rgb_grads = _gradients(_structure_map(rgb_feat))
        depth_grads = _gradients(_structure_map(depth_feat))
        # A stage 1 pixel high or wide has no gradient along that axis: average the axes it has.
        diffs = [(gr - gd).abs().mean() for gr, gd in zip(rgb_grads, depth_grads) if gr.numel()]
        if diffs:
            total = total + sum(diffs) / len(diffs)
    return total / len(aligned_rgb)


def motion_loss(pred: Tensor, gt: Tensor, valid: Tensor, motion_mask: Tensor) -> Tensor:
    """``L_mot``: ``L_re`` on the pixels where the (detached, upsampled) motion mask exceeds its image mean."""
    mask = F.interpolate(motion_mask.detach().float(), size=pred.shape[-2:], mode="bilinear",
                         align_corners=False)
    moving = mask > mask.mean((1, 2, 3), keepdim=True)
    err = pred - gt
    return _per_image_mean(err * err + err.abs(), (valid & moving).float())


# A LiDAR point is misaligned when its depth is off the GT at its pixel by more than this: 0.5 m, or 5 %
# of the depth where that is larger (a moving object's or a depth edge's displaced point, not noise).
MISALIGNED_ABS_M = 0.5
MISALIGNED_REL = 0.05


def misaligned_points(sparse: Tensor, gt: Tensor) -> Tensor:
    """Sparse points (metres, 0 = none) with GT whose depth is off the GT at their pixel by more than
    max(0.5 m, 5 %), as a bool map of ``sparse``'s shape."""
    has = (sparse > 0) & (gt > 0)
    return has & ((sparse - gt).abs() > torch.clamp(MISALIGNED_REL * gt, min=MISALIGNED_ABS_M))


def misalignment_loss(prob: Tensor, sparse: Tensor, gt: Tensor, valid: Tensor) -> Tensor:
    """``L_mis``: binary cross-entropy of the per-point misalignment probability against
    :func:`misaligned_points`, over the sparse points with valid GT; per image, then over the batch.
    Depths in metres."""
    points = (sparse > 0) & valid
    target = misaligned_points(sparse, gt).to(prob.dtype)
    p = prob.clamp(1e-6, 1 - 1e-6)  # log(0) at a point the model is certain about
    bce = -(target * torch.log(p) + (1 - target) * torch.log(1 - p))
    return _per_image_mean(bce, points.float())


def moving_loss(prob: Tensor, motion: Tensor) -> Tensor:
    """``L_moving``: binary cross-entropy of a per-pixel "on a moving object" probability against the
    motion mask (> 0: moving), over every pixel; per image, then over the batch."""
    target = (motion > 0).to(prob.dtype)
    p = prob.clamp(1e-6, 1 - 1e-6)
    bce = -(target * torch.log(p) + (1 - target) * torch.log(1 - p))
    return _per_image_mean(bce, torch.ones_like(bce))


def deskew_loss(displacement: Tensor, target: Tensor, sparse: Tensor, motion: Tensor | None = None) -> Tensor:
    """``L_deskew``: end-point error (px) of each LiDAR point's predicted image motion (B×2×H×W)
    against the recorded one, over the points; per image, then over the batch. With ``motion`` masks,
    the mean over the points on moving objects plus the mean over the others, so that their few points
    (13 % on cpu-bench) are not drowned by the ego's flow on the rest."""
    error = torch.linalg.vector_norm(displacement - target, dim=1, keepdim=True)
    points = sparse > 0
    if motion is None:
        return _per_image_mean(error, points.float())
    moving = motion > 0
    return _per_image_mean(error, (points & moving).float()) + _per_image_mean(error, (points & ~moving).float())


class EventDCLoss(nn.Module):
    def __init__(self, config: LossConfig):
        super().__init__()
        self.config = config

    def forward(self, output: dict, sample: dict) -> tuple[Tensor, dict[str, Tensor]]:
        pred, gt = output["pred"], sample["gt"]
        if pred.shape != gt.shape:
            raise EventDCError(f"prediction {tuple(pred.shape)} and GT {tuple(gt.shape)} differ in shape")
        valid = sample.get("valid")
        valid = gt > 0 if valid is None else valid.bool()
        cfg = self.config
        if cfg.max_depth_m > 0:
            valid = valid & (gt <= cfg.max_depth_m)
        terms: dict[str, Tensor] = {}
        if cfg.w_mis and output.get("misalignment") is not None:
            if "sparse" not in sample:
                raise EventDCError("loss.w_mis needs the batch's 'sparse' depth")
            terms["mis"] = misalignment_loss(output["misalignment"], sample["sparse"], gt, valid)
        if cfg.w_moving and output.get("moving") is not None:
            if "motion" not in sample:
                raise EventDCError("loss.w_moving needs the batch's 'motion' masks (a dataset with motion/)")
            terms["moving"] = moving_loss(output["moving"], sample["motion"])
        if cfg.w_deskew and output.get("lidar_displacement") is not None:
            if "lidar_motion" not in sample:
                raise EventDCError("loss.w_deskew needs the batch's 'lidar_motion' (data.options.lidar_motion: true, "
                                   "on data the engine wrote)")
            terms["deskew"] = deskew_loss(output["lidar_displacement"], sample["lidar_motion"], sample["sparse"],
                                          sample.get("motion"))
        if cfg.unit_m != 1.0:
            pred, gt = pred / cfg.unit_m, gt / cfg.unit_m
        if cfg.w_re:
            terms["re"] = reconstruction_loss(pred, gt, valid)
        if cfg.w_str and output.get("aligned_rgb"):
            terms["str"] = structure_loss(output["aligned_rgb"], output["aligned_depth"])
        if cfg.w_mot and output.get("motion_masks"):
            terms["mot"] = motion_loss(pred, gt, valid, output["motion_masks"][-1])
        if not terms:
            raise EventDCError("every loss term is off or inapplicable to this model's output")
        for name, value in (output.get("aux_losses") or {}).items():
            terms[f"aux_{name}"] = value
        weights = {"re": cfg.w_re, "str": cfg.w_str, "mot": cfg.w_mot, "mis": cfg.w_mis, "moving": cfg.w_moving,
                   "deskew": cfg.w_deskew}
        total = sum(weights.get(k, 1.0) * v for k, v in terms.items())
        return total, {k: v.detach() for k, v in terms.items()}


def build_loss(config: dict | LossConfig | None = None) -> EventDCLoss:
    """Loss from a config dict (``{w_re, w_str, w_mot, w_mis, w_moving, w_deskew, unit_m, max_depth_m}``;
    a weight of 0 turns that term off)."""
    if isinstance(config, LossConfig):
        return EventDCLoss(config.validate())
    config = dict(config or {})
    known = {f.name for f in fields(LossConfig)}
    unknown = sorted(set(config) - known)
    if unknown:
        raise EventDCError(f"unknown loss key(s) {unknown}; known: {sorted(known)}")
    try:
        values = {k: float(v) for k, v in config.items()}
    except (TypeError, ValueError):
        raise EventDCError(f"loss values must be numbers, got {config}") from None
    return EventDCLoss(LossConfig(**values).validate())


__all__ = ["LossConfig", "build_loss", "reconstruction_loss", "structure_loss", "motion_loss", "misalignment_loss",
           "misaligned_points", "moving_loss", "deskew_loss"]
