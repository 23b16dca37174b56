"""Training losses (functions plus thin nn.Module wrappers), all over masked pixel sets. The normal losses live
in depthfill.model.losses (scene adaptation uses them too) and are re-exported here.

Shapes: B batch, H x W pixels. Masks are (B, H, W) bool; a loss over an empty mask is 0 (with a gradient
path), so a batch without valid pixels does not produce NaN.
"""
from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from ..errors import InputError
from ..model.losses import NORMAL_LOSSES, angular_normal_loss, cosine_normal_loss, masked_mean

__all__ = ["PIXEL_SETS", "NORMAL_LOSSES", "pixel_set_mask", "cosine_normal_loss", "angular_normal_loss",
           "boundary_loss", "smooth_l1_loss", "CosineNormalLoss", "BoundaryLoss", "depth_derivatives",
           "MultiTaskLoss"]

PIXEL_SETS = ("observed", "unobserved", "both")


def pixel_set_mask(target_valid: torch.Tensor, raw_depth: torch.Tensor, pixel_set: str = "both") -> torch.Tensor:
    """Pixels a loss is computed on.

    Args:
        target_valid: (B, H, W) bool, where the target (rendered/completed) exists.
        raw_depth: (B, H, W) metres, 0 = missing in the raw sensor depth.
        pixel_set: "observed" (target and raw both present), "unobserved" (target only), "both" (all targets:
            the paper's best).
    """
    if pixel_set not in PIXEL_SETS:
        raise InputError(f"pixel_set must be one of {PIXEL_SETS}, got {pixel_set!r}")
    if pixel_set == "both":
        return target_valid
    observed = raw_depth > 0
    return target_valid & (observed if pixel_set == "observed" else ~observed)


def boundary_loss(logits: torch.Tensor, labels: torch.Tensor, mask: torch.Tensor,
                  class_weights=(1.0, 100.0, 100.0)) -> torch.Tensor:
    """Weighted cross-entropy for (B, 3, H, W) logits against (B, H, W) int labels (0 none / 1 occlusion /
    2 crease); pixels outside mask are ignored. Normalised by the summed weights of the counted pixels (as
    torch's weighted ``mean``); the original's weights are 1 / 100 / 100."""
    w = torch.as_tensor(class_weights, dtype=torch.float32, device=logits.device)
    labels = labels.long()
    ce = F.cross_entropy(logits.float(), labels.clamp(0, 2), reduction="none")
    pw = w[labels.clamp(0, 2)] * mask.float()
    return (ce * pw).sum() / pw.sum().clamp_min(1e-6)


def smooth_l1_loss(pred: torch.Tensor, target: torch.Tensor, mask: torch.Tensor, *, beta: float = 1.0) -> torch.Tensor:
    """Mean SmoothL1 over masked elements; pred/target (B, C, H, W), mask (B, H, W) or (B, C, H, W).
    Non-finite targets are excluded (derivatives across missing pixels are NaN)."""
    if mask.ndim == 3:
        mask = mask[:, None].expand_as(target)
    mask = mask & torch.isfinite(target)
    t = torch.where(mask, target, torch.zeros_like(target))
    per = F.smooth_l1_loss(pred.float(), t.float(), reduction="none", beta=beta)
    return masked_mean(per, mask)


class CosineNormalLoss(nn.Module):
    def forward(self, pred, target, mask):
        return cosine_normal_loss(pred, target, mask)


class BoundaryLoss(nn.Module):
    def __init__(self, class_weights=(1.0, 100.0, 100.0)) -> None:
        super().__init__()
        self.class_weights = tuple(float(c) for c in class_weights)

    def forward(self, logits, labels, mask):
        return boundary_loss(logits, labels, mask, self.class_weights)


def depth_derivatives(depth: torch.Tensor, offsets) -> torch.Tensor:
    """(B, 1, H, W) depth (0 = missing) to (B, 8, H, W) D(p) - D(p + o_k) for offsets (dv, du); NaN where
    either pixel is missing or outside the image."""
    B, _, H, W = depth.shape
    d = torch.where(depth > 0, depth, torch.full_like(depth, float("nan")))
    padded = F.pad(d, (1, 1, 1, 1), value=float("nan"))
    out = [d - padded[:, :, 1 + dv:1 + dv + H, 1 + du:1 + du + W] for dv, du in offsets]
    return torch.cat(out, 1)


class MultiTaskLoss(nn.Module):
    """The weighted sum of the head losses for one batch.

    Args:
        weights: {head: weight} for heads among normals, boundaries, depth, derivatives.
        class_weights: boundary cross-entropy class weights (none, occlusion, crease).
        pixel_set: pixels of the normal / depth / derivative losses ("observed", "unobserved", "both");
            the boundary loss uses every pixel with a valid target.
        unobserved_weight: weight of unobserved pixels (target present, raw depth missing) relative to
            observed ones in the normal loss (1 = the original's plain mean).
        normal_loss: "cosine" (1 - cos, the original's) or "angular" (the angle in radians).

    forward(outputs, batch) takes the network's output dict and a batch dict with ``normals`` (B, 3, H, W),
    ``target_valid`` (B, H, W) bool, ``raw_depth`` (B, H, W), ``boundaries`` (B, H, W), ``depth`` (B, H, W)
    and returns (total, {head: value}).
    """

    def __init__(self, weights: dict, *, class_weights=(1.0, 100.0, 100.0), pixel_set: str = "both",
                 offsets=None, unobserved_weight: float = 1.0, normal_loss: str = "cosine") -> None:
        super().__init__()
        if normal_loss not in NORMAL_LOSSES:
            raise InputError(f"normal_loss must be one of {tuple(NORMAL_LOSSES)}, got {normal_loss!r}")
        self.normal_loss = NORMAL_LOSSES[normal_loss]
        self.unobserved_weight = float(unobserved_weight)
        self.weights = {k: float(v) for k, v in weights.items()}
        self.class_weights = tuple(float(c) for c in class_weights)
        self.pixel_set = pixel_set
        pixel_set_mask(torch.zeros(1, 1, 1, dtype=torch.bool), torch.zeros(1, 1, 1), pixel_set)  # validates
        self.offsets = offsets

    def forward(self, outputs: dict, batch: dict):
        valid = batch["target_valid"]
        mask = pixel_set_mask(valid, batch["raw_depth"], self.pixel_set)
        parts = {}
        if "normals" in outputs:
            nmask = mask & batch["normal_valid"] if "normal_valid" in batch else mask
            w = None
            if self.unobserved_weight != 1.0:
                w = 1.0 + (self.unobserved_weight - 1.0) * (batch["raw_depth"] <= 0).float()
            parts["normals"] = self.normal_loss(outputs["normals"], batch["normals"], nmask, w)
        if "boundaries" in outputs:
            parts["boundaries"] = boundary_loss(outputs["boundaries"], batch["boundaries"], valid, self.class_weights)
        if "depth" in outputs:
            parts["depth"] = smooth_l1_loss(outputs["depth"], batch["depth"][:, None], mask)
        if "derivatives" in outputs:
            if self.offsets is None:
                raise ValueError("derivative targets need the offsets (depthfill.solve.OFFSETS8)")
            target = depth_derivatives(batch["depth"][:, None], self.offsets)
            parts["derivatives"] = smooth_l1_loss(outputs["derivatives"], target, mask, beta=0.05)
        total = sum(self.weights.get(k, 1.0) * v for k, v in parts.items())
        return total, parts
