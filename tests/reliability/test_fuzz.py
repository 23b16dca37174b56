"""Property-based tests (hypothesis) of the readers and of complete()/solve_depth() argument checking: any
bytes, header, dtype, shape or option value gives a correct result or an InputError, never another exception.

The suite runs the "ci" profile (60 examples per property, see conftest.py); benchmarks/fuzz_readers.py runs
the reader properties with the "fuzz" profile (>= 10,000 examples each) and docs/reliability.md has its
numbers.
"""
from __future__ import annotations


import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import given  # noqa: E402
from hypothesis import strategies as st  # noqa: E402
from hypothesis.extra import numpy as hnp  # noqa: E402

from depthfill import InputError, Intrinsics, complete, solve_depth  # noqa: E402
from depthfill._checks import MAX_DEPTH_M, MIN_DEPTH_M  # noqa: E402
from depthfill.io import read_depth, read_intrinsics_json, read_pfm  # noqa: E402


def _check_depth_result(d):
    """What every successful read_depth returns: (H, W) float32 metres obeying the depth rules."""
    assert isinstance(d, np.ndarray) and d.dtype == np.float32 and d.ndim == 2 and d.size > 0
    assert np.all(np.isfinite(d)) and np.all(d >= 0)
    obs = d[d > 0]
    if obs.size:
        assert obs.min() >= np.float32(MIN_DEPTH_M) * 0.999 and obs.max() <= MAX_DEPTH_M * 1.001


def _read(path, **kw):
    try:
        d = read_depth(path, **kw)
    except InputError as exc:
        assert str(exc) and "\n" not in str(exc)
        return None
    _check_depth_result(d)
    return d


# ---- readers -------------------------------------------------------------------------------------------------

@given(data=st.binary(max_size=400), suffix=st.sampled_from([".png", ".pfm", ".npy", ".pgm", ".tif", ".exr"]),
       scale=st.sampled_from([None, 1000.0, 5000.0]))
def test_fuzz_reader_arbitrary_bytes(tmp_path_factory, data, suffix, scale):
    path = tmp_path_factory.mktemp("b") / f"x{suffix}"
    path.write_bytes(data)
    _read(path, scale=scale)


_num = st.one_of(st.integers(-5, 70000).map(str), st.floats(allow_nan=True, allow_infinity=True).map(repr),
                 st.text(max_size=6))


@given(magic=st.sampled_from([b"Pf", b"PF", b"P5", b"pf", b""]), w=_num, h=_num,
       scale=st.one_of(st.sampled_from(["-1.0", "1.0", "0", "nan", "-inf"]), _num),
       body=st.binary(max_size=256), pad=st.integers(0, 3))
def test_fuzz_reader_pfm_headers(tmp_path_factory, magic, w, h, scale, body, pad):
    path = tmp_path_factory.mktemp("p") / "x.pfm"
    header = magic + b"\n" + f"{w} {h}".encode("utf-8", "replace") + b"\n" + scale.encode("utf-8", "replace")
    path.write_bytes(header + b"\n" + body + b"\0" * pad)
    try:
        img = read_pfm(path)
    except InputError:
        pass
    else:
        assert img.dtype == np.float32 and img.ndim in (2, 3)
    _read(path)


@given(w=st.integers(1, 6), h=st.integers(1, 6), channels=st.sampled_from([1, 3]),
       little=st.booleans(), values=st.data())
def test_fuzz_reader_pfm_valid_files_round_trip(tmp_path_factory, w, h, channels, little, values):
    arr = values.draw(hnp.arrays(np.float32, (h, w, channels), elements=st.floats(width=32, allow_nan=True)))
    path = tmp_path_factory.mktemp("v") / "x.pfm"
    raw = np.ascontiguousarray(arr[::-1]).astype("<f4" if little else ">f4").tobytes()
    path.write_bytes(b"%s\n%d %d\n%s\n" % (b"Pf" if channels == 1 else b"PF", w, h, b"-1.0" if little else b"1.0")
                     + raw)
    np.testing.assert_array_equal(read_pfm(path).reshape(h, w, channels), arr)
    d = _read(path)
    if d is not None:  # a valid one-channel depth: exactly the values, NaN -> 0
        np.testing.assert_array_equal(d, np.nan_to_num(arr[..., 0], nan=0.0))


_dtypes = st.sampled_from([np.float16, np.float32, np.float64, np.uint8, np.uint16, np.int16, np.int32, np.int64,
                           np.uint32, np.bool_, np.complex64])


@given(arr=hnp.arrays(_dtypes, hnp.array_shapes(min_dims=0, max_dims=3, min_side=0, max_side=5)),
       scale=st.one_of(st.none(), st.floats(allow_nan=True, allow_infinity=True), st.sampled_from([1000.0, 4000.0])))
def test_fuzz_reader_npy_dtypes_shapes_values(tmp_path_factory, arr, scale):
    path = tmp_path_factory.mktemp("n") / "x.npy"
    np.save(path, arr)
    d = _read(path, scale=scale)
    if d is None:
        return
    assert arr.ndim == 2
    if np.issubdtype(arr.dtype, np.floating):  # float metres: the values themselves, NaN -> 0
        np.testing.assert_array_equal(d, np.nan_to_num(arr.astype(np.float32), nan=0.0))
    else:  # raw units at the scale
        np.testing.assert_allclose(d, (arr.astype(np.float64) / scale).astype(np.float32), rtol=1e-6)


@given(arr=hnp.arrays(st.sampled_from([np.uint8, np.uint16, np.int32, np.float32]),
                      hnp.array_shapes(min_dims=2, max_dims=3, min_side=1, max_side=6)),
       suffix=st.sampled_from([".png", ".tif"]), scale=st.sampled_from([None, 1000.0, 1e9, float("inf"), -1.0]),
       invalid=st.sampled_from([None, 65535]))
def test_fuzz_reader_images(tmp_path_factory, arr, suffix, scale, invalid):
    from PIL import Image

    path = tmp_path_factory.mktemp("i") / f"x{suffix}"
    try:
        Image.fromarray(arr if arr.ndim == 2 or arr.shape[2] in (3, 4) and arr.dtype == np.uint8 else arr[..., 0]
                        ).save(path)
    except (TypeError, ValueError, OSError, KeyError):
        return  # PIL cannot write this combination; nothing to read
    _read(path, scale=scale, invalid_value=invalid)


@given(data=st.one_of(st.binary(max_size=200),
                      st.recursive(st.none() | st.booleans() | st.floats() | st.integers() | st.text(max_size=5),
                                   lambda c: st.lists(c, max_size=10) | st.dictionaries(
                                       st.sampled_from(["width", "height", "intrinsic_matrix", "x"]), c, max_size=4),
                                   max_leaves=15).map(lambda v: __import__("json").dumps(v).encode())))
def test_fuzz_reader_intrinsics_json(tmp_path_factory, data):
    path = tmp_path_factory.mktemp("j") / "k.json"
    path.write_bytes(data)
    try:
        K = read_intrinsics_json(path)
    except InputError:
        return
    assert isinstance(K, Intrinsics) and K.fx > 0 and K.fy > 0


# ---- complete() / solve_depth() argument checking -------------------------------------------------------------

_bad_numbers = st.one_of(st.none(), st.floats(allow_nan=True, allow_infinity=True), st.integers(-3, 3),
                         st.sampled_from(["1", True, [1.0]]))


def _tiny():
    yy, xx = np.mgrid[0:16, 0:20]
    depth = (1.5 + 0.01 * xx + 0.005 * yy).astype(np.float32)
    raw = depth.copy()
    raw[5:10, 6:12] = 0
    return depth, raw, Intrinsics(20.0, 20.0, 9.5, 7.5)


@given(bound_margin=_bad_numbers, max_range=_bad_numbers, anchor_depth=_bad_numbers, data_weight=_bad_numbers,
       smoothness_weight=_bad_numbers, output_size=st.one_of(st.none(), st.tuples(st.integers(-5, 40),
                                                                                    st.integers(-5, 40)),
                                                              st.sampled_from(["20x16", (20.0, 16.0), (20,)])),
       method=st.sampled_from(["smooth", "pde", "nope", None, 3]))
def test_fuzz_complete_options(bound_margin, max_range, anchor_depth, data_weight, smoothness_weight, output_size,
                               method):
    depth, raw, K = _tiny()
    try:
        r = complete(np.zeros((16, 20, 3), np.uint8), raw, K, method=method, bound_margin=bound_margin,
                     max_range=max_range, anchor_depth=anchor_depth, data_weight=data_weight,
                     smoothness_weight=smoothness_weight, output_size=output_size)
    except InputError:
        return
    assert np.all(np.isfinite(r.depth)) and np.all(r.depth >= 0)
    if output_size is None and (max_range is None or max_range >= depth.max()):
        assert np.abs(r.depth - depth).max() < 0.05  # the smooth fills recover the plane


@given(raw=hnp.arrays(st.sampled_from([np.float32, np.float64]), (6, 7),
                      elements=st.one_of(st.just(0.0), st.floats(0.5, 5.0, width=32),
                                         st.sampled_from([np.nan, np.inf, -np.inf, -1.0, 1e31, 1e-9]))),
       normals_scale=st.sampled_from([None, 1.0, 100.0, 0.0, float("nan")]),
       rtol=_bad_numbers, tangent_weight=_bad_numbers,
       weight=st.sampled_from([None, 0.5, 2.0, -1.0]))
def test_fuzz_solve_depth_arguments(raw, normals_scale, rtol, tangent_weight, weight):
    normals = None
    if normals_scale is not None:
        normals = np.zeros(raw.shape + (3,))
        normals[..., 2] = -normals_scale
    w = None if weight is None else np.full(raw.shape, weight)
    kw = {} if rtol is None else {"rtol": rtol}
    if tangent_weight is not None:
        kw["tangent_weight"] = tangent_weight
    try:
        depth, info = solve_depth(raw, normals, w, Intrinsics(6.0, 6.0, 3.0, 2.5), **kw)
    except InputError:
        return
    assert depth.shape == raw.shape and np.all(np.isfinite(depth))


@given(value=st.one_of(st.tuples(*[st.one_of(st.floats(allow_nan=True), st.text(max_size=3), st.none())] * 4),
                       st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=10),
                       st.dictionaries(st.sampled_from(["fx", "fy", "cx", "cy", "width"]),
                                       st.one_of(st.floats(), st.text(max_size=2)), max_size=5),
                       st.text(max_size=10), st.none(), st.binary(max_size=4)))
def test_fuzz_intrinsics_values(value):
    depth, raw, _ = _tiny()
    try:
        complete(np.zeros((16, 20, 3), np.uint8), raw, value, method="smooth")
    except InputError:
        pass


# ---- the same entry points on valid draws only: their answers, not just their refusals ------------------------
# (the properties above draw an invalid field in nearly every example, so their success checks rarely run)

@given(arr=hnp.arrays(st.sampled_from([np.float32, np.float64]), hnp.array_shapes(min_dims=2, max_dims=2, min_side=1,
                                                                                     max_side=6),
                      elements=st.one_of(st.just(0.0), st.just(np.nan), st.floats(0.125, 50.0, width=32))),
       ints=hnp.arrays(np.uint16, (3, 4), elements=st.integers(0, 65535)))
def test_fuzz_reader_npy_valid_depths_read_exactly(tmp_path_factory, arr, ints):
    folder = tmp_path_factory.mktemp("v")
    np.save(folder / "f.npy", arr)
    d = read_depth(folder / "f.npy")
    _check_depth_result(d)
    np.testing.assert_array_equal(d, np.nan_to_num(arr.astype(np.float32), nan=0.0))   # metres as stored
    np.save(folder / "u.npy", ints)
    u = read_depth(folder / "u.npy", scale=1000.0)
    np.testing.assert_allclose(u, np.where(ints == 65535, 0, ints / 1000.0).astype(np.float32), rtol=1e-6)


@given(max_range=st.one_of(st.none(), st.floats(2.0, 20.0)),
       data_weight=st.floats(10.0, 1e4), smoothness_weight=st.floats(1e-4, 1.0),
       method=st.sampled_from(["smooth", "pde"]))
def test_fuzz_complete_valid_options_recover_the_plane(max_range, data_weight, smoothness_weight, method):
    depth, raw, K = _tiny()
    own = dict(data_weight=data_weight, smoothness_weight=smoothness_weight) if method == "smooth" else {}
    r = complete(np.zeros((16, 20, 3), np.uint8), raw, K, method=method, max_range=max_range, method_options=own)
    assert r.depth.shape == depth.shape and np.all(np.isfinite(r.depth))
    assert np.abs(r.depth - depth).max() < 0.05                  # a plane: both smooth fills recover it


@given(raw=hnp.arrays(np.float32, (6, 7), elements=st.one_of(st.just(0.0), st.floats(0.5, 5.0, width=32))),
       rtol=st.floats(1e-12, 1e-4), backend=st.sampled_from(["auto", "superlu", "spsolve"]))
def test_fuzz_solve_depth_valid_arguments_obey_the_maximum_principle(raw, rtol, backend):
    from hypothesis import assume

    assume(np.any(raw > 0))
    depth, info = solve_depth(raw, None, None, Intrinsics(6.0, 6.0, 3.0, 2.5), rtol=rtol, backend=backend)
    obs = raw[raw > 0]
    assert depth.shape == raw.shape and info.n_observed == obs.size
    # data + smoothness only: a harmonic fill, within the observed range (to the data term's softness)
    assert obs.min() - 1e-3 <= depth.min() and depth.max() <= obs.max() + 1e-3
    np.testing.assert_allclose(depth[raw > 0], raw[raw > 0], atol=1e-3)
