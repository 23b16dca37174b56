"""The normal losses, shared by training (depthfill.train.losses) and scene adaptation (depthfill.model.adapt):
functions over masked pixel sets, so the inference side needs no training code.

Shapes: B batch, H x W pixels. Masks are (B, H, W) bool; a loss over an empty mask is 0 (with a gradient
path), so a batch without valid pixels does not produce NaN.
"""
from __future__ import annotations

import torch
import torch.nn.functional as F


def masked_mean(values: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """Mean of ``values`` over ``mask`` (bool or 0/1 of the same shape); 0 for an empty mask."""
    m = mask.to(values.dtype)
    return (values * m).sum() / m.sum().clamp_min(1.0)


def weighted_mean(values: torch.Tensor, mask: torch.Tensor, weight: torch.Tensor | None) -> torch.Tensor:
    """Mean of ``values`` over ``mask``, each pixel weighted by ``weight`` (None = all 1); 0 for an empty mask."""
    if weight is None:
        return masked_mean(values, mask)
    w = weight.float() * mask.float()
    return (values * w).sum() / w.sum().clamp_min(1e-6)


def cosine_normal_loss(pred: torch.Tensor, target: torch.Tensor, mask: torch.Tensor,
                       weight: torch.Tensor | None = None) -> torch.Tensor:
    """Mean of 1 - cos(angle) between (B, 3, H, W) predicted and target normals over mask (B, H, W),
    optionally weighted per pixel by ``weight`` (B, H, W).

    The cosine embedding loss of the original (target label 1). ``pred`` need not be unit length."""
    cos = F.cosine_similarity(pred.float(), target.float(), dim=1, eps=1e-6)
    return weighted_mean(1.0 - cos, mask, weight)


def angular_normal_loss(pred: torch.Tensor, target: torch.Tensor, mask: torch.Tensor,
                        weight: torch.Tensor | None = None) -> torch.Tensor:
    """Mean angle in radians between (B, 3, H, W) predicted and target normals over mask (B, H, W),
    optionally weighted per pixel by ``weight`` (B, H, W).

    An L1 loss on the angle: where a pixel's target is one of two surfaces (the two sides of an occluding
    edge), its minimiser takes the likelier side, where 1 - cos takes their blend, which is far from both;
    the median angle error, the metric, favours the former. The cosine is clamped to [-1 + 1e-6, 1 - 1e-6],
    so the gradient is finite (and 0 for a pixel already within ~0.08 degrees)."""
    cos = F.cosine_similarity(pred.float(), target.float(), dim=1, eps=1e-6)
    return weighted_mean(torch.acos(cos.clamp(-1.0 + 1e-6, 1.0 - 1e-6)), mask, weight)


NORMAL_LOSSES = {"cosine": cosine_normal_loss, "angular": angular_normal_loss}
