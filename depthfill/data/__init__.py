"""Datasets: posed sequence readers, the on-disk format, the sensor model, builders and a torch-style reader.

Nothing here imports torch at import time (only :class:`depthfill.data.dataset.DepthCompletionDataset`
does, when asked for tensors).
"""
