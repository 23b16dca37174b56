"""Evaluation: the paper's depth metrics (pooled medians), the later protocol's means, normal and boundary
metrics. Pure numpy; see depthfill.eval.metrics for the exact definitions."""
from .metrics import (BOUNDARY_CLASSES, DELTA_THRESHOLDS, NORMAL_THRESHOLDS_DEG, ORIGINAL_DELTA_THRESHOLDS,
                      SUBSETS, BoundaryScores, DepthMetrics, DepthMetricsAccumulator, NormalMetrics,
                      NormalMetricsAccumulator, boundary_precision_recall, depth_metrics, normal_metrics,
                      subset_mask)

__all__ = ["depth_metrics", "DepthMetrics", "DepthMetricsAccumulator", "subset_mask", "normal_metrics",
           "NormalMetrics", "NormalMetricsAccumulator", "boundary_precision_recall", "BoundaryScores",
           "ORIGINAL_DELTA_THRESHOLDS", "DELTA_THRESHOLDS", "NORMAL_THRESHOLDS_DEG", "SUBSETS",
           "BOUNDARY_CLASSES"]
