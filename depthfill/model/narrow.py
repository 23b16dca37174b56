"""A narrower compact U-Net initialised from a wider one (structured pruning): the start of a cheaper student.

Every convolution + BatchNorm pair of the wider network keeps the output channels whose BatchNorm scale |gamma|
is largest (a channel whose scale is small contributes little after the normalisation); the next layer keeps the
input channels that correspond, including across the U-Net's skip concatenations. The normal head's hidden
channels (no BatchNorm) are ranked by the norm of the output weights that read them. The result computes the
wider network's function approximately (exactly when the width is the same); fine-tuning recovers the rest
(``init_from`` a wider checkpoint with a narrower ``model.width`` in a training config does this).
"""
from __future__ import annotations

import dataclasses

import torch
from torch import nn

from ..errors import InputError
from .config import ModelConfig
from .nets import CompactNet, build_model


def _top(scores: torch.Tensor, k: int) -> torch.Tensor:
    """Indices of the k largest scores, in their original (ascending) order; ties keep the lower index."""
    order = torch.argsort(scores.detach(), descending=True, stable=True)[:k]
    return torch.sort(order).values


def _copy_bn(src: nn.BatchNorm2d, dst: nn.BatchNorm2d, idx: torch.Tensor) -> None:
    for name in ("weight", "bias", "running_mean", "running_var"):
        getattr(dst, name).data.copy_(getattr(src, name).data[idx])
    dst.num_batches_tracked.data.copy_(src.num_batches_tracked.data)


def _copy_block(src: nn.Sequential, dst: nn.Sequential, in_idx: torch.Tensor) -> torch.Tensor:
    """Copy a conv+BN+ReLU block's kept channels; returns the kept output channels' indices."""
    pairs = zip([m for m in src if isinstance(m, nn.Conv2d)], [m for m in src if isinstance(m, nn.BatchNorm2d)],
                [m for m in dst if isinstance(m, nn.Conv2d)], [m for m in dst if isinstance(m, nn.BatchNorm2d)])
    idx = in_idx
    for sc, sb, dc, db in pairs:
        out = _top(sb.weight.abs(), dc.out_channels)
        dc.weight.data.copy_(sc.weight.data[out][:, idx])
        _copy_bn(sb, db, out)
        idx = out
    return idx


@torch.no_grad()
def narrow_compact(model: nn.Module, width: int) -> tuple[nn.Module, ModelConfig]:
    """A compact U-Net of ``width`` channels at its first level, initialised from the wider ``model``.

    Args:
        model: a CompactNet (its ``config`` says its width and levels).
        width: the new first-level width, 1 <= width <= model.config.width.

    Returns:
        (the narrower network in eval mode, its ModelConfig: the same but for ``width``).
    """
    cfg = getattr(model, "config", None)
    if not isinstance(model, CompactNet) or not isinstance(cfg, ModelConfig):
        raise InputError("narrow_compact needs a compact network (model.arch 'compact')")
    if not 1 <= int(width) <= cfg.width:
        raise InputError(f"width must be between 1 and the network's width {cfg.width}, got {width}")
    new_cfg = dataclasses.replace(cfg, width=int(width))
    student = build_model(new_cfg).eval()
    src_ch = [min(cfg.width * 2 ** i, 16 * cfg.width) for i in range(cfg.levels + 1)]
    idx = torch.arange(cfg.in_channels)
    enc_idx = []
    for src, dst in zip(model.enc, student.enc):
        idx = _copy_block(src, dst, idx)
        enc_idx.append(idx)
    for i in reversed(range(cfg.levels)):  # decoder i reads cat(up-sampled level i+1, encoder level i)
        idx = _copy_block(model.dec[i], student.dec[i], torch.cat([idx, src_ch[i + 1] + enc_idx[i]]))
    for name, src in model.heads.items():
        dst = student.heads[name]
        first, last = src[0], [m for m in src if isinstance(m, nn.Conv2d)][-1]
        d_first, d_last = dst[0], [m for m in dst if isinstance(m, nn.Conv2d)][-1]
        if isinstance(src[1], nn.BatchNorm2d):  # the boundary head: conv, BN, ReLU, conv
            hid = _top(src[1].weight.abs(), d_first.out_channels)
            _copy_bn(src[1], dst[1], hid)
        else:  # the normal head: conv (bias), ReLU, conv
            hid = _top(last.weight[:, :, 0, 0].norm(dim=0), d_first.out_channels)
            d_first.bias.data.copy_(first.bias.data[hid])
        d_first.weight.data.copy_(first.weight.data[hid][:, idx])
        d_last.weight.data.copy_(last.weight.data[:, hid])
        d_last.bias.data.copy_(last.bias.data)
    return student, new_cfg
