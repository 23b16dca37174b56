"""The image-border band (border_band): missing pixels next to the image's edge get no tangent term."""
import types

import numpy as np
import pytest

from depthfill import InputError
from depthfill import core
from depthfill.baselines.smooth import fill_smooth
from depthfill.pipeline import BORDER_BAND, BORDER_BAND_ADAPTED, complete
from depthfill.solve import border_band_scale
from depthfill.types import Cues
from tests.pipeline.test_complete import ExactNetwork
from tests.solve.test_solve_depth import box_room, crease_weight


def _strips(H=12, W=20):
    """Observed ones with the 4 right columns missing and a 2x2 hole in the middle."""
    raw = np.ones((H, W), np.float32)
    raw[:, -4:] = 0
    raw[5:7, 9:11] = 0
    return raw


def test_band_is_zero_exactly_at_missing_pixels_within_the_band():
    raw = _strips()
    f = border_band_scale(raw, 0.1)  # 0.1 x 20 = 2 pixels
    assert f.shape == raw.shape and f.dtype == np.float32 and set(np.unique(f)) == {0.0, 1.0}
    expect = np.ones_like(raw)
    expect[:, -2:] = 0  # the two columns at the right edge
    expect[:2, -4:] = 0  # the missing columns' pixels within 2 rows of the top and bottom edges
    expect[-2:, -4:] = 0
    np.testing.assert_array_equal(f, expect)
    assert (f[raw > 0] == 1).all()  # observed pixels keep their tangent weight
    assert (f[5:7, 9:11] == 1).all()  # a hole away from the edge is untouched


def test_band_off_for_zero_width_and_for_sparse_depth():
    raw = _strips()
    assert (border_band_scale(raw, 0.0) == 1).all()
    sparse = np.zeros((12, 20), np.float32)
    sparse[::4, ::4] = 1.0  # 15 of 240 pixels observed (LiDAR-like; the depth-estimation mode has one)
    assert (border_band_scale(sparse, 0.1) == 1).all()
    assert (border_band_scale(sparse, 0.1, min_observed=0.0)[0, 1:4] == 0).all()  # unless asked


def test_band_is_a_fraction_of_the_width():
    raw = _strips(12, 20)
    big = np.kron(raw, np.ones((2, 2), np.float32))  # the same frame at twice the resolution
    assert (border_band_scale(big, 0.1) == 0).sum() == 4 * (border_band_scale(raw, 0.1) == 0).sum()


@pytest.mark.parametrize("band", [-0.1, 0.5, float("nan")])
def test_bad_band_is_an_input_error(band):
    with pytest.raises(InputError):
        border_band_scale(_strips(), band)


def test_bad_arguments_are_input_errors():
    with pytest.raises(InputError):
        border_band_scale(np.ones((2, 3, 4)), 0.05)
    with pytest.raises(InputError):
        border_band_scale(_strips(), 0.05, min_observed=1.5)
    color = np.zeros((12, 20, 3), np.uint8)
    with pytest.raises(InputError, match="border_band"):
        complete(color, _strips(), (20, 20, 9.5, 5.5), method="smooth", border_band=0.7)


def _border_room():
    """The box room with the sensor's border strips missing: 4 columns at the right, 3 rows at the bottom."""
    depth, normals, ids, K = box_room()
    raw = depth.astype(np.float32).copy()
    raw[:, -4:] = 0
    raw[-3:, :] = 0
    return depth, normals, ids, K, raw


def _rmse(pred, depth, mask):
    return float(np.sqrt(np.mean((pred - depth)[mask] ** 2)))


def test_wrong_normals_in_border_strips_complete_no_worse_than_smooth():
    depth, normals, ids, K, raw = _border_room()
    holes = raw == 0  # every missing pixel lies in the default band (0.05 x 64 = 3.2 px)
    color = np.zeros(depth.shape + (3,), np.uint8)
    p_occ = 1 - crease_weight(ids)
    smooth = _rmse(fill_smooth(color, raw, K), depth, holes)
    exact = complete(color, raw, K, predictor=ExactNetwork(normals, p_occ)).depth
    # the network wrong inside the holes (x and y swapped, ~90 degrees), right on the observed pixels
    wrong_in_holes = ExactNetwork(np.where(holes[..., None], normals[..., [1, 0, 2]], normals), p_occ)
    assert _rmse(complete(color, raw, K, predictor=wrong_in_holes, border_band=0).depth, depth, holes) > 2 * smooth
    banded = complete(color, raw, K, predictor=wrong_in_holes)
    assert (banded.weight[holes] == 0).all() and not banded.underconstrained.any()
    np.testing.assert_allclose(banded.depth, exact, atol=1e-5)  # the strips never see the hole normals
    assert _rmse(banded.depth, depth, holes) < smooth  # flat continuation + the rim's first ring (right normals)
    # wrong everywhere: the rim's first ring follows the wrong rim normals, the rest of the strips is Smooth's
    wrong = ExactNetwork(normals[..., [1, 0, 2]], p_occ)
    assert _rmse(complete(color, raw, K, predictor=wrong, border_band=0).depth, depth, holes) > 2.5 * smooth
    assert _rmse(complete(color, raw, K, predictor=wrong).depth, depth, holes) < 1.1 * smooth


_STUB = types.SimpleNamespace(predict=lambda *a, **k: None)  # a predictor never called (_network_cues is patched)


def test_default_band_and_the_adapted_default(monkeypatch):
    depth, normals, ids, K, raw = _border_room()
    color = np.zeros(depth.shape + (3,), np.uint8)
    cues = Cues(normals=normals.astype(np.float32),
                boundary_probs=np.stack([np.ones(depth.shape), np.zeros(depth.shape), np.zeros(depth.shape)],
                                        -1).astype(np.float32))
    # no network, no adaptation run: "adapted" whenever asked and the threshold lets it (0), skipped otherwise
    monkeypatch.setattr(core, "_network_cues",
                        lambda *a, **k: (cues, bool(k["adapt"]) and k["adapt_threshold"] == 0, None))
    W = depth.shape[1]

    def zero_cols(c):  # row 20: only the right strip is missing
        return int((c.weight[20] == 0).sum())

    assert zero_cols(complete(color, raw, K, predictor=_STUB)) == int(np.ceil(BORDER_BAND * W))  # 4 of 4
    adapted = complete(color, raw, K, predictor=_STUB, adapt=True, adapt_threshold=0)
    assert zero_cols(adapted) == int(np.ceil(BORDER_BAND_ADAPTED * W))
    # a network that knows the room is not adapted, and its frame keeps the unadapted band
    assert zero_cols(complete(color, raw, K, predictor=_STUB, adapt=True)) == int(np.ceil(BORDER_BAND * W))
    assert zero_cols(complete(color, raw, K, predictor=_STUB, border_band=0)) == 0
    # the oracle's cues (no network) take the unadapted default even with adapt set
    assert zero_cols(complete(color, raw, K, cues=cues, adapt=True)) == int(np.ceil(BORDER_BAND * W))


def test_cli_flag_passes_through():
    from depthfill.cli import build_parser
    from depthfill.commands.complete import _options

    base = ["complete", "--color", "c.png", "--depth", "d.png"]
    assert _options(build_parser().parse_args(base))["border_band"] is None  # the library's default
    assert _options(build_parser().parse_args(base + ["--border-band", "0"]))["border_band"] == 0.0


def test_every_solve_flag_reaches_complete():
    # each complete() option the CLI sets, from its flag (hard-wiring any of them left every other test passing)
    from depthfill.cli import build_parser
    from depthfill.commands.complete import _options

    base = ["complete", "--color", "c.png", "--depth", "d.png"]
    default = _options(build_parser().parse_args(base))
    flags = {"--no-occlusion-weight": ("occlusion_weighting", False),
             "--preserve-observed": ("preserve_observed", True),
             "--hole-reliability": ("hole_reliability", True), "--hole-tangent-scale=0.3": ("hole_tangent_scale", 0.3),
             "--max-range=4.5": ("max_range", 4.5), "--anchor-depth=2.5": ("anchor_depth", 2.5),
             "--output-size=64x48": ("output_size", (64, 48)), "--adapt-threshold=12": ("adapt_threshold", 12.0),
             "--method=smooth": ("method", "smooth")}
    for flag, (key, value) in flags.items():
        got = _options(build_parser().parse_args(base + [flag]))
        assert got[key] == value != default[key], flag
        assert {k: v for k, v in got.items() if k != key} == {k: v for k, v in default.items() if k != key}, flag
