"""The sensor model: failure modes with exact answers on tiny depth maps."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from depthfill.data.sensor import SENSOR_PRESETS, SensorModel, projector_shadow, simulate_raw_depth
from depthfill.errors import InputError
from depthfill.types import Intrinsics

K = Intrinsics(100.0, 100.0, 29.5, 19.5, 60, 40)
#: every failure mode and all noise off: raw == exact depth unless a test switches something on
CLEAN = SensorModel(name="clean", min_depth=0.0, max_depth=100.0, far_falloff=0.0, baseline=0.0, grazing_deg=1e3,
                    signal_threshold=0.0, specular_dropout=0.0, transparent_dropout=0.0, thin_px=0, edge_px=0,
                    blob_fraction=0.0, speckle=0.0, noise_a=0.0, noise_b=0.0, disparity_step=0.0, depth_unit=0.0,
                    native_width=60)


def step_scene():
    """A wall at 2 m with a square 1 m away in columns 20-29, rows 10-29."""
    d = np.full((40, 60), 2.0, np.float32)
    d[10:30, 20:30] = 1.0
    return d


def test_clean_sensor_is_identity():
    d = step_scene()
    raw = simulate_raw_depth(d, K, sensor=CLEAN, rng=np.random.default_rng(0))
    np.testing.assert_array_equal(raw, d)


@pytest.mark.parametrize("baseline, cols", [(0.075, [17, 18, 19]), (-0.075, [30, 31, 32])])
def test_projector_shadow_side_and_width(baseline, cols):
    """Projector at +7.5 cm (right): shadow LEFT of the near square, fx b (1/1 - 1/2) = 3.75 px wide; mirrored for
    a projector on the left. Derivation: a wall pixel u is lit iff u - fx b / 2 < 29.5 ... see projector_shadow."""
    d = step_scene()
    expect = np.zeros(d.shape, bool)
    expect[10:30, cols] = True
    np.testing.assert_array_equal(projector_shadow(d, K.fx, baseline), expect)
    S = dataclasses.replace(CLEAN, baseline=baseline)
    raw, reasons = simulate_raw_depth(d, K, sensor=S, rng=np.random.default_rng(0), return_reasons=True)
    np.testing.assert_array_equal(raw == 0, expect)
    np.testing.assert_array_equal(reasons["shadow"], expect)


def test_kinect_preset_shadow_is_on_the_left():
    d = step_scene()
    sh = projector_shadow(d, K.fx, SENSOR_PRESETS["kinect-v1"].baseline)
    assert sh[:, :20].sum() > 0 and sh[:, 30:].sum() == 0


def test_range_limits_and_quantisation():
    d = np.tile(np.linspace(0.2, 8.0, 60, dtype=np.float32), (40, 1))
    S = dataclasses.replace(CLEAN, min_depth=0.5, max_depth=4.5, depth_unit=0.001)
    raw = simulate_raw_depth(d, K, sensor=S, rng=np.random.default_rng(0))
    np.testing.assert_array_equal(raw == 0, (d < 0.5) | (d > 4.5))
    kept = raw[raw > 0]
    np.testing.assert_allclose(kept * 1000, np.round(kept * 1000), atol=1e-3)  # millimetre steps
    np.testing.assert_allclose(raw[raw > 0], d[raw > 0], atol=0.0005 + 1e-6)


def test_disparity_quantisation_steps_grow_with_depth():
    """Kinect v1: disparity in 1/8 px at f b = 580 * 0.075: depth steps z^2 / (8 f b)."""
    S = dataclasses.replace(CLEAN, baseline=0.0, disparity_step=0.125, focal_native=580.0)
    for z in (1.0, 3.0):
        d = np.linspace(z, z + 0.1, 2400, dtype=np.float32).reshape(40, 60)  # far finer than the steps
        raw = simulate_raw_depth(d, K, sensor=S, rng=np.random.default_rng(0))
        levels = np.unique(raw)
        step = np.median(np.diff(levels))
        expected = (z + 0.05) ** 2 * 0.125 / (580 * 0.075)
        assert abs(step - expected) < 0.15 * expected


def test_noise_grows_with_distance():
    S = dataclasses.replace(CLEAN, noise_a=0.0012, noise_b=0.0019, noise_z0=0.4, noise_correlated=0.0)
    stds = []
    for z in (1.0, 3.0):
        d = np.full((200, 300), z, np.float32)
        raw = simulate_raw_depth(d, Intrinsics(300, 300, 149.5, 99.5, 300, 200), sensor=S,
                                 rng=np.random.default_rng(1))
        stds.append(float(np.std(raw - z)))
    for z, s in zip((1.0, 3.0), stds):
        expected = 0.0012 + 0.0019 * (z - 0.4) ** 2
        assert abs(s - expected) < 0.05 * expected


def test_dark_far_grazing_and_transparent_dropouts():
    d = np.full((40, 60), 2.0, np.float32)
    alb = np.full(d.shape, 0.8, np.float32)
    alb[:, :10] = 0.01  # black stripe
    trans = np.zeros(d.shape, bool)
    trans[:, 50:] = True
    S = dataclasses.replace(CLEAN, signal_threshold=0.01, signal_jitter=0.0, transparent_dropout=1.0)
    normals = np.zeros((40, 60, 3), np.float32)
    normals[..., 2] = -1
    raw = simulate_raw_depth(d, K, sensor=S, rng=np.random.default_rng(0), normals=normals, ir_albedo=alb,
                             transparent=trans)
    assert np.all(raw[:, :10] == 0) and np.all(raw[:, 50:] == 0) and np.all(raw[:, 10:50] == 2.0)
    # grazing: a surface seen at 85 degrees is lost, frontal is kept
    S = dataclasses.replace(CLEAN, grazing_deg=80.0, grazing_width_deg=0.5)
    n = np.zeros((40, 60, 3), np.float32)
    n[..., 2] = -1
    t = np.radians(85)
    n[:, 30:] = [np.sin(t), 0, -np.cos(t)]  # nearly perpendicular to the ray
    raw = simulate_raw_depth(d, K, sensor=S, rng=np.random.default_rng(0), normals=n)
    assert np.mean(raw[:, 30:] == 0) > 0.95 and np.all(raw[:, :25] > 0)


def test_thin_structure_dropout():
    d = np.full((40, 60), 2.0, np.float32)
    ids = np.zeros((40, 60), int)
    d[:, 30] = 1.0  # a one-pixel-wide pole in front
    ids[:, 30] = 1
    S = dataclasses.replace(CLEAN, thin_px=1, thin_prob=1.0)
    raw = simulate_raw_depth(d, K, sensor=S, rng=np.random.default_rng(0), object_ids=ids)
    assert np.all(raw[:, 30] == 0) and np.all(raw[:, :30] > 0) and np.all(raw[:, 31:] > 0)


def test_deterministic_for_a_seed_and_presets_differ():
    d = step_scene()
    a = simulate_raw_depth(d, K, sensor="kinect-v1", rng=np.random.default_rng(5))
    b = simulate_raw_depth(d, K, sensor="kinect-v1", rng=np.random.default_rng(5))
    c = simulate_raw_depth(d, K, sensor="realsense-d4xx", rng=np.random.default_rng(5))
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    assert set(SENSOR_PRESETS) == {"kinect-v1", "realsense-d4xx", "structure"}


def test_bad_input():
    with pytest.raises(InputError, match="unknown sensor"):
        simulate_raw_depth(step_scene(), K, sensor="kinect-v9", rng=np.random.default_rng(0))
    with pytest.raises(InputError, match="ir_albedo"):
        simulate_raw_depth(step_scene(), K, rng=np.random.default_rng(0), ir_albedo=np.ones((3, 3)))


def _runs(mask_1d: np.ndarray) -> list[int]:
    """Lengths of the runs of True in a 1-D bool array."""
    m = np.r_[False, mask_1d, False].astype(int)
    starts, ends = np.flatnonzero(np.diff(m) == 1), np.flatnonzero(np.diff(m) == -1)
    return list(ends - starts)


def test_edge_dropout_in_stretches_along_the_edge():
    """edge_segment_px > 0 drops whole stretches of an edge band (long runs down a vertical edge); 0 drops
    pixels independently (runs of ~1-2)."""
    d = np.full((400, 60), 2.0, np.float32)
    d[:, 30:] = 1.0  # a vertical occluding edge between columns 29 and 30
    base = dataclasses.replace(CLEAN, edge_px=1, edge_prob=0.5)
    K400 = Intrinsics(K.fx, K.fy, 29.5, 199.5)  # this 60x400 image's (K is of 60x40 images)
    iid = simulate_raw_depth(d, K400, sensor=base, rng=np.random.default_rng(1)) == 0
    seg = simulate_raw_depth(d, K400, sensor=dataclasses.replace(base, edge_segment_px=20.0),
                             rng=np.random.default_rng(1)) == 0
    assert not iid[:, :29].any() and not iid[:, 31:].any()  # only the two edge columns
    assert 0.3 < iid[:, 29].mean() < 0.7 and 0.2 < seg[:, 29].mean() < 0.8
    assert np.mean(_runs(iid[:, 29])) < 3 and np.mean(_runs(seg[:, 29])) > 8
    # both sides of the edge fail together in a stretch
    assert np.mean(seg[:, 29] == seg[:, 30]) > 0.95


@pytest.mark.parametrize("min_px, lost", [(3.0, True), (4.0, False)])
def test_narrow_shadows_are_filled(min_px, lost):
    """The step's shadow is 3 px wide (columns 17-19): kept at shadow_min_px = 3, filled at 4."""
    S = dataclasses.replace(CLEAN, baseline=0.075, shadow_min_px=min_px)
    raw = simulate_raw_depth(step_scene(), K, sensor=S, rng=np.random.default_rng(0))
    assert np.all(raw[10:30, 17:20] == 0) == lost and np.all(raw[10:30, 17:20] > 0) == (not lost)
    assert np.all(raw[:, 20:] > 0) and np.all(raw[:, :17] > 0)


def test_tiny_holes_are_measured_after_all():
    d = np.full((40, 60), 2.0, np.float32)
    S = dataclasses.replace(CLEAN, speckle=0.05)
    many = simulate_raw_depth(d, K, sensor=S, rng=np.random.default_rng(0)) == 0
    few = simulate_raw_depth(d, K, sensor=dataclasses.replace(S, min_hole_px=3.0), rng=np.random.default_rng(0)) == 0
    assert many.mean() > 0.03
    import cv2

    n, _, st, _ = cv2.connectedComponentsWithStats(few.astype(np.uint8), connectivity=8)
    assert np.all(st[1:, cv2.CC_STAT_AREA] >= 3) and few.sum() < many.sum() and not (few & ~many).any()


def test_kinect_preset_holes_are_few_and_not_speckle():
    """Calibration regression (docs/dataset.md): on a room corner with a box at 320x240, kinect-v1 leaves under
    3% of its hole pixels in components of <= 3 pixels (7-Scenes' real holes: 0.7%; the previous preset: 12%)."""
    import cv2

    Kq = Intrinsics(292.5, 292.5, 159.5, 119.5, 320, 240)
    u = (np.arange(320) - Kq.cx) / Kq.fx
    d = np.tile((3.0 / (1 + 0.4 * np.abs(u))).astype(np.float32), (240, 1))  # two walls meeting ahead
    d[80:200, 100:180] = 1.4  # a box in front
    shares = []
    for seed in range(4):
        hole = simulate_raw_depth(d, Kq, sensor="kinect-v1", rng=np.random.default_rng(seed)) == 0
        n, lab, st, _ = cv2.connectedComponentsWithStats(hole.astype(np.uint8), connectivity=8)
        small = st[1:, cv2.CC_STAT_AREA] <= 3
        shares.append(st[1:, cv2.CC_STAT_AREA][small].sum() / max(hole.sum(), 1))
        assert 0.005 < hole.mean() < 0.4
    assert np.mean(shares) < 0.03, shares


def test_edge_dropout_on_the_near_side_only():
    d = step_scene()  # square at 1 m (columns 20-29) on a wall at 2 m
    S = dataclasses.replace(CLEAN, edge_px=2, edge_prob=1.0)
    both = simulate_raw_depth(d, K, sensor=S, rng=np.random.default_rng(0)) == 0
    near = simulate_raw_depth(d, K, sensor=dataclasses.replace(S, edge_foreground_only=True),
                              rng=np.random.default_rng(0)) == 0
    assert both[20, 18:20].all() and both[20, 30:32].all() and both[20, 20:22].all()
    assert not near[:, :20].any() and not near[:, 30:].any()  # nothing on the wall
    assert near[20, 20:22].all() and near[20, 28:30].all()  # the square's rim is lost


def test_random_patches_elongated_along_rows():
    """blob_aspect > 1 stretches the random patches horizontally: their bounding boxes are wider than tall."""
    import cv2

    d = np.full((240, 320), 2.0, np.float32)
    Kw = Intrinsics(292.5, 292.5, 159.5, 119.5, 320, 240)
    ratio = {}
    for aspect in (1.0, 6.0):
        S = dataclasses.replace(CLEAN, blob_fraction=0.08, blob_px=48.0, blob_aspect=aspect, native_width=640)
        hole = (simulate_raw_depth(d, Kw, sensor=S, rng=np.random.default_rng(3)) == 0).astype(np.uint8)
        n, lab, st, _ = cv2.connectedComponentsWithStats(hole, connectivity=8)
        big = st[1:][st[1:, cv2.CC_STAT_AREA] >= 20]
        ratio[aspect] = float(np.median(big[:, cv2.CC_STAT_WIDTH] / big[:, cv2.CC_STAT_HEIGHT]))
        assert 0.04 < hole.mean() < 0.12  # the fraction is the asked-for one either way
    assert ratio[1.0] < 1.6 and ratio[6.0] > 2.5, ratio
