"""depthfill.train.evaluate.hole_breakdown on a hand-made frame with known errors per pixel set."""
import numpy as np
import pytest

from depthfill.train.evaluate import hole_breakdown


class _Fixed:
    """A predictor that returns the same normals for every frame."""

    def __init__(self, normals):
        self.normals = normals

    def predict(self, color, depth=None):
        return {"normals": self.normals}


def test_hole_breakdown_sets():
    H, W = 40, 40
    target = np.zeros((H, W, 3), np.float32)
    target[..., 2] = -1.0
    boundaries = np.zeros((H, W), np.uint8)
    boundaries[:, 20] = 1                              # an occluding edge down column 20
    raw = np.ones((H, W), np.float32)
    # hole pixels (row 20): on the edge (col 20, 21), 3 px away (col 23), far (col 30), in the border (col 2)
    for c in (20, 21, 23, 30, 2):
        raw[20, c] = 0.0
    pred = target.copy()
    err = {20: 90.0, 21: 60.0, 23: 30.0, 30: 10.0, 2: 5.0}   # degrees, rotation about the y axis
    for c, deg in err.items():
        t = np.radians(deg)
        pred[20, c] = [np.sin(t), 0.0, -np.cos(t)]
    frame = {"color": np.zeros((H, W, 3), np.uint8), "raw_depth": raw, "normals": target,
             "boundaries": boundaries}
    res = hole_breakdown(_Fixed(pred), [frame])
    assert res["on_edge"]["n"] == 2 and res["on_edge"]["median"] == pytest.approx(75.0, abs=1e-3)
    assert res["near_boundary"]["n"] == 1 and res["near_boundary"]["median"] == pytest.approx(30.0, abs=1e-3)
    assert res["elsewhere"]["n"] == 1 and res["elsewhere"]["median"] == pytest.approx(10.0, abs=1e-3)
    assert res["image_border"]["n"] == 1 and res["image_border"]["median"] == pytest.approx(5.0, abs=1e-3)
