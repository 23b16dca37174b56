"""Training of the normal / boundary networks (depthfill.model): losses, data, loop, configs, evaluation.

The inference side (depthfill.model) never imports this package."""
from .config import DEFAULTS, config_from_dict, load_config
from .losses import (BoundaryLoss, CosineNormalLoss, MultiTaskLoss, boundary_loss, cosine_normal_loss,
                     pixel_set_mask, smooth_l1_loss)
from .loop import train

__all__ = ["train", "load_config", "config_from_dict", "DEFAULTS", "MultiTaskLoss", "cosine_normal_loss",
           "CosineNormalLoss", "boundary_loss", "BoundaryLoss", "smooth_l1_loss", "pixel_set_mask"]
