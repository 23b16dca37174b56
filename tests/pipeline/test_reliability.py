"""The reliability-weighted tangent term (hole_reliability): wrong normals around a hole are not trusted in it."""
import numpy as np
import pytest

from depthfill import InputError
from depthfill.baselines.smooth import fill_smooth
from depthfill.geometry import normals_from_depth
from depthfill.pipeline import complete
from depthfill.solve import hole_tangent_scale, rim_agreement
from tests.pipeline.test_complete import ExactNetwork
from tests.solve.test_solve_depth import blob_holes, box_room, crease_weight, isolated


def _room(seed=11):
    depth, normals, ids, K = box_room()
    holes = blob_holes(*depth.shape, 0.3, seed)
    holes &= ~isolated(ids, crease_weight(ids))
    raw = np.where(holes, 0.0, depth).astype(np.float32)
    return depth, normals, ids, K, holes, raw


def _rotated(normals, deg):
    """Normals turned by ``deg`` about the camera's y axis (deliberately wrong)."""
    a = np.radians(deg)
    R = np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]], np.float32)
    return normals @ R.T


def test_rim_agreement_is_zero_for_exact_and_the_rotation_for_rotated_normals():
    depth, normals, ids, K, holes, raw = _room()
    raw_n = normals_from_depth(raw, K)
    labels, ang = rim_agreement(raw, normals, raw_n)
    assert labels.max() >= 1 and (labels > 0).sum() == holes.sum()
    assert np.nanmax(ang[1:]) < 2.0  # exact normals vs the raw depth's normals (creases aside)
    _, ang40 = rim_agreement(raw, _rotated(normals, 40), raw_n)
    assert np.nanmedian(ang40[1:]) == pytest.approx(40, abs=2.0)


def test_hole_scale_is_one_outside_holes_and_zero_for_distrusted_holes():
    depth, normals, ids, K, holes, raw = _room()
    raw_n = normals_from_depth(raw, K)
    good = hole_tangent_scale(raw, normals, raw_n)
    assert good.min() == 1.0
    bad = hole_tangent_scale(raw, normals[..., [1, 0, 2]], raw_n)  # x, y swapped: ~90 degrees off
    assert (bad[holes] == 0).all() and bad.mean() > 0.5  # observed pixels keep their weight but at the rim
    assert (hole_tangent_scale(raw, normals, None, base=0.1, trust_deg=None)[holes] == np.float32(0.1)).all()
    with pytest.raises(InputError):
        hole_tangent_scale(raw, normals, raw_n, base=-1)
    with pytest.raises(InputError):
        hole_tangent_scale(raw, normals, raw_n, trust_deg=50, distrust_deg=40)


def _hole_rmse(pred, depth, holes):
    return float(np.sqrt(np.mean((pred - depth)[holes] ** 2)))


def test_wrong_normals_with_reliability_are_no_worse_than_smooth():
    depth, normals, ids, K, holes, raw = _room()
    color = np.zeros(depth.shape + (3,), np.uint8)
    p_occ = 1 - crease_weight(ids)
    wrong = ExactNetwork(normals[..., [1, 0, 2]], p_occ)  # x and y swapped: wrong everywhere
    smooth = _hole_rmse(fill_smooth(color, raw, K), depth, holes)
    # border_band=0 throughout: the rim rule alone (the band is tested in tests/pipeline/test_border_band.py)
    paper = _hole_rmse(complete(color, raw, K, predictor=wrong, border_band=0).depth, depth, holes)
    reliable = complete(color, raw, K, predictor=wrong, hole_reliability=True, border_band=0)
    assert paper > 2 * smooth  # the paper's energy trusts the wrong normals
    assert _hole_rmse(reliable.depth, depth, holes) <= smooth * 1.01
    assert not reliable.underconstrained.any()  # switched-off holes are held by smoothness, not "cut off"
    # with exact normals the rule keeps the tangent term: as good as without it
    exact = ExactNetwork(normals, p_occ)
    a = complete(color, raw, K, predictor=exact, hole_reliability=True, border_band=0).depth
    b = complete(color, raw, K, predictor=exact, border_band=0).depth
    assert _hole_rmse(a, depth, holes) < 0.1 * smooth and np.abs(a - b).max() < 1e-4

