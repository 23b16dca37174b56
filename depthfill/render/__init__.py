"""Rendering: mesh ray casting, boundary labels, TSDF fusion, procedural scenes and shading (optional extra).

Needs Open3D (``pip install 'depthfill[render]'``); :mod:`depthfill.render.boundaries` is numpy only.
"""
from .boundaries import CREASE, NONE, OCCLUSION, boundary_labels

__all__ = ["boundary_labels", "NONE", "OCCLUSION", "CREASE"]
