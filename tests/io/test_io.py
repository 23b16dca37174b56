"""File formats: depth scales, float formats, normals (HDF5 / PNG), boundaries, weights, intrinsics."""
import json

import numpy as np
import pytest

from depthfill import InputError, Intrinsics
from depthfill.io import (decode_normals_png, encode_normals_png, parse_intrinsics, read_boundary_labels,
                          read_color, read_depth, read_intrinsics_json, read_intrinsics_txt, read_normals_h5,
                          read_normals_png, read_occlusion_weight, write_boundary_labels, write_color,
                          write_depth, write_intrinsics_json, write_normals_h5, write_normals_png,
                          write_occlusion_weight)
from tests.conftest import shared_data


@pytest.mark.parametrize("scale", [1000.0, 4000.0, 5000.0])
def test_png_depth_round_trip_at_scale(tmp_path, scale):
    d = np.array([[0.0, 1.0, 2.5], [0.001, 3.2, 0.0]], np.float32)
    write_depth(tmp_path / "d.png", d, scale=scale)
    back = read_depth(tmp_path / "d.png", scale=scale)
    assert back.dtype == np.float32
    np.testing.assert_allclose(back, np.rint(d * scale) / scale, atol=1e-7)
    assert (back == 0).sum() == 2


@pytest.mark.parametrize("suffix", [".npy", ".pfm", ".exr"])
def test_float_depth_round_trip(tmp_path, suffix):
    if suffix == ".exr":
        pytest.importorskip("OpenEXR")
    d = np.random.default_rng(0).uniform(0, 5, (7, 9)).astype(np.float32)
    d[2, 3] = 0
    write_depth(tmp_path / f"d{suffix}", d)
    np.testing.assert_array_equal(read_depth(tmp_path / f"d{suffix}"), d)


def test_integer_depth_needs_scale_and_8bit_is_refused(tmp_path):
    write_depth(tmp_path / "d.png", np.ones((3, 3)), scale=1000)
    with pytest.raises(InputError, match="explicit scale"):
        read_depth(tmp_path / "d.png")
    from PIL import Image

    Image.fromarray(np.full((3, 3), 7, np.uint8)).save(tmp_path / "v.png")
    with pytest.raises(InputError, match="8-bit"):
        read_depth(tmp_path / "v.png", scale=1000)


def test_unreadable_and_missing_files(tmp_path):
    (tmp_path / "bad.png").write_bytes(b"\x89PNG\r\n\x1a\n garbage")
    with pytest.raises(InputError, match="unreadable"):
        read_depth(tmp_path / "bad.png", scale=1000)
    with pytest.raises(InputError, match="no such file"):
        read_depth(tmp_path / "none.png", scale=1000)
    with pytest.raises(InputError, match="unknown depth format"):
        (tmp_path / "x.bmpx").write_bytes(b"1")
        read_depth(tmp_path / "x.bmpx", scale=1000)


def test_sun_rgbd_bit_rotation(tmp_path):
    from PIL import Image

    mm = np.array([[1234, 0], [4000, 65535 >> 3]], np.uint16)
    stored = ((mm << 3) | (mm >> 13)).astype(np.uint16)  # SUN RGB-D's rotation
    Image.fromarray(stored).save(tmp_path / "s.png")
    np.testing.assert_allclose(read_depth(tmp_path / "s.png", encoding="sun-rgbd"), mm / 1000.0, rtol=1e-6)
    # a 16-bit PGM (PIL reads it as int32) holds 16-bit values too: read as its values say, not refused by dtype
    (tmp_path / "s.pgm").write_bytes(b"P5\n2 2\n65535\n" + stored.astype(">u2").tobytes())
    np.testing.assert_allclose(read_depth(tmp_path / "s.pgm", encoding="sun-rgbd"), mm / 1000.0, rtol=1e-6)
    Image.fromarray(np.full((4, 4), 100, np.uint8)).save(tmp_path / "v.png")  # a visualisation
    with pytest.raises(InputError, match="8-bit image; SUN RGB-D depth is 16-bit"):
        read_depth(tmp_path / "v.png", encoding="sun-rgbd")
    with pytest.raises(InputError, match=r"not a binary PGM \(P5\): encoding 'nyu-raw' .*--depth-encoding linear"):
        read_depth(tmp_path / "s.png", encoding="nyu-raw")


def test_nyu_raw_disparity_little_endian(tmp_path):
    raw = np.array([[2047, 700], [1000, 500]], "<u2")
    (tmp_path / "n.pgm").write_bytes(b"P5\n2 2\n65535\n" + raw.tobytes())
    d = read_depth(tmp_path / "n.pgm", encoding="nyu-raw")
    expected = np.where(raw == 2047, 0, 351.3 / (1092.5 - raw.astype(float)))
    np.testing.assert_allclose(d, expected, rtol=1e-6)
    # the same disparities in a standard (big-endian) PGM: the byte order whose values are disparities
    (tmp_path / "b.pgm").write_bytes(b"P5\n2 2\n65535\n" + raw.astype(">u2").tobytes())
    np.testing.assert_array_equal(read_depth(tmp_path / "b.pgm", encoding="nyu-raw"), d)
    # one byte too many or too few: an error, not every pixel shifted by a byte
    for body in (raw.tobytes() + b"\0", raw.tobytes()[:-2]):
        (tmp_path / "x.pgm").write_bytes(b"P5\n2 2\n65535\n" + body)
        with pytest.raises(InputError, match="not an intact NYU raw depth"):
            read_depth(tmp_path / "x.pgm", encoding="nyu-raw")
    # beyond the Kinect's 10 m (disparity 1058-1092 decodes to 10-700 m): missing, not a far wall
    far = np.array([[1070, 700], [1000, 500]], "<u2")
    (tmp_path / "f.pgm").write_bytes(b"P5\n2 2\n65535\n" + far.tobytes())
    assert read_depth(tmp_path / "f.pgm", encoding="nyu-raw")[0, 0] == 0


def test_depth_scale_warning_names_the_likely_fix(tmp_path):
    from depthfill.io import depth_scale_warning

    rng = np.random.default_rng(3)
    metres = rng.uniform(1.0, 4.0, (20, 30)).astype(np.float32)
    metres[:5] = 0
    assert depth_scale_warning(metres, scale=1000, path="d.png") is None  # plausible
    assert depth_scale_warning(np.zeros((4, 4), np.float32), scale=1000, path="d.png") is None  # nothing observed
    tum_at_mm = np.rint(metres * 5000) / 1000  # a TUM file (5000 per metre) read as mm: 5x too far
    msg = depth_scale_warning(tum_at_mm, scale=1000, path="d.png")
    assert msg.startswith("d.png: the median observed depth is 1") and "--depth-scale 5000" in msg
    assert "millimetres" in depth_scale_warning(tum_at_mm * 1000, scale=1, path="d.exr")  # float files: metres
    assert depth_scale_warning(metres, scale=1, path="d.exr") is None
    # a file of another encoding read as sun-rgbd: the encoding fixed the units, so the file is not in it
    assert "read as 'sun-rgbd'" in depth_scale_warning(tum_at_mm, scale=1000, path="d.png", encoding="sun-rgbd")
    assert depth_scale_warning(metres, scale=1000, path="d.png", encoding="sun-rgbd") is None
    sun_at_mm = (np.rint(metres * 1000).astype(np.int64) << 3) / 1000  # SUN's rotation, read linearly
    assert "sun-rgbd" in depth_scale_warning(sun_at_mm, scale=1000, path="d.png")
    assert "sun-rgbd" not in depth_scale_warning(tum_at_mm, scale=1000, path="d.png")  # 1/8 multiples of 8
    assert "nyu-raw" in depth_scale_warning(tum_at_mm, scale=1000, path="d.pgm")
    mm_at_tum = np.rint(metres * 400) / 5000            # a desk at 0.4-1.6 m in mm read at TUM's 5000: 5x too near
    assert "--depth-scale 1000" in depth_scale_warning(mm_at_tum, scale=5000, path="d.png")
    assert depth_scale_warning(metres * 0.3, scale=5000, path="d.png") is None   # a near scene (0.3-1.2 m): fine
    assert depth_scale_warning(mm_at_tum, scale=1, path="d.exr") is None          # metres as stored
    assert "check the depth scale" in depth_scale_warning(tum_at_mm * 100, scale=1000, path="d.png")
    # a real TUM file: the Kinect's millimetres times 5, so every stored value is a multiple of 5; read as mm it is
    # a room 5x too far, yet within 10 m (a desk at 1-1.6 m reads 5-8 m)
    desk = metres * 0.4
    tum_file = 5 * np.rint(desk * 1000)                   # stored values
    msg = depth_scale_warning(tum_file / 1000, scale=1000, path="d.png")
    assert "multiples of 5" in msg and "--depth-scale 5000" in msg and f"{np.median(desk[desk > 0]):.2f} m" in msg
    assert depth_scale_warning(tum_file / 5000, scale=5000, path="d.png") is None   # read right
    assert depth_scale_warning(np.rint(desk * 1000) / 1000, scale=1000, path="d.png") is None  # mm: 1/5 multiples
    assert depth_scale_warning(tum_file / 1000, scale=1, path="d.exr") is None      # float files hold metres
    # an NPY of integers was read with the scale: the scale's hints, not "read as metres"
    np.save(tmp_path / "u16.npy", tum_file.astype(np.uint16))
    np.save(tmp_path / "f32.npy", desk.astype(np.float32))
    from depthfill.io.depth import stores_integers

    assert stores_integers(tmp_path / "u16.npy") and not stores_integers(tmp_path / "f32.npy")
    assert stores_integers("d.png") and not stores_integers("d.exr")
    msg = depth_scale_warning(tum_file / 1000, scale=1000, path=tmp_path / "u16.npy", integer=True)
    assert "--depth-scale 5000" in msg and "read as metres" not in msg


def test_real_samples_decode_to_plausible_metres():
    base = shared_data("rgbd-samples") / "other_formats"
    tum = read_depth(base / "TUM_depth.png", scale=5000)
    sun = read_depth(base / "SUN_depth.png", encoding="sun-rgbd")
    nyu = read_depth(base / "NYU_depth.pgm", encoding="nyu-raw")
    # medians from SOURCE.txt: TUM 2.415, SUN 2.723, NYU 3.268 m
    for d, med in ((tum, 2.415), (sun, 2.723), (nyu, 3.268)):
        assert abs(np.median(d[d > 0]) - med) < 0.01
    assert read_color(base / "NYU_color.ppm").shape == (480, 640, 3)


def test_normals_h5_round_trip_and_original_channel_order(tmp_path):
    rng = np.random.default_rng(1)
    n = rng.normal(size=(4, 5, 3)).astype(np.float32)
    write_normals_h5(tmp_path / "n.h5", n)
    np.testing.assert_array_equal(read_normals_h5(tmp_path / "n.h5"), n)
    import h5py

    with h5py.File(tmp_path / "n.h5") as f:  # channels (c0, c1, c2) with OpenCV n = (c0, -c2, c1)
        c = f["result"][:]
    np.testing.assert_array_equal(c[0], n[..., 0])
    np.testing.assert_array_equal(c[2], -n[..., 1])
    np.testing.assert_array_equal(c[1], n[..., 2])


def test_normal_png_round_trip_and_invalid(tmp_path):
    rng = np.random.default_rng(2)
    n = rng.normal(size=(6, 7, 3))
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    n[0, 0] = 0
    write_normals_png(tmp_path / "n.png", n)
    back = read_normals_png(tmp_path / "n.png")
    assert np.all(back[0, 0] == 0)
    np.testing.assert_allclose(back[1:], n[1:], atol=5e-5)
    q = encode_normals_png(n)
    assert np.all(q[0, 0] == 0)
    # on disk the paper's OpenGL frame: y and z flipped
    np.testing.assert_allclose(q[1, 1] / 65535 * 2 - 1, n[1, 1] * [1, -1, -1], atol=5e-5)
    np.testing.assert_allclose(decode_normals_png(q, frame="opencv"), n * [1, -1, -1] * (q.any(-1)[..., None]),
                               atol=5e-5)


def test_boundaries_and_weights(tmp_path):
    labels = np.array([[0, 1], [2, 0]], np.uint8)
    write_boundary_labels(tmp_path / "b.png", labels)
    np.testing.assert_array_equal(read_boundary_labels(tmp_path / "b.png"), labels)
    w = np.array([[0.0, 0.25], [0.999, 1.0]])
    write_occlusion_weight(tmp_path / "w.png", w)
    np.testing.assert_allclose(read_occlusion_weight(tmp_path / "w.png"), w, atol=5e-4)


def test_color_round_trip(tmp_path):
    rgb = np.random.default_rng(3).integers(0, 255, (5, 6, 3), dtype=np.uint8)
    write_color(tmp_path / "c.png", rgb)
    np.testing.assert_array_equal(read_color(tmp_path / "c.png"), rgb)


def test_intrinsics_readers(tmp_path):
    K = parse_intrinsics("585,585,320,240", width=640, height=480)
    assert K == Intrinsics(585, 585, 320, 240, 640, 480)
    write_intrinsics_json(tmp_path / "k.json", K)
    data = json.loads((tmp_path / "k.json").read_text())
    assert data["intrinsic_matrix"][6:8] == [320, 240]  # Open3D stores the matrix column-major
    assert read_intrinsics_json(tmp_path / "k.json") == K
    with pytest.raises(InputError, match="fx,fy,cx,cy"):
        parse_intrinsics("1,2,3")
    with pytest.raises(InputError, match="positive"):
        parse_intrinsics("0,1,2,3")
    kit = read_intrinsics_txt(shared_data("7scenes-redkitchen") / "camera-intrinsics.txt")
    assert (kit.fx, kit.fy, kit.cx, kit.cy) == (585, 585, 320, 240)


def test_invalid_value_is_missing(tmp_path):
    from PIL import Image

    Image.fromarray(np.array([[65535, 1500], [0, 2000]], np.uint16)).save(tmp_path / "k.png")
    np.testing.assert_array_equal(read_depth(tmp_path / "k.png", scale=1000, invalid_value=65535),
                                  np.array([[0, 1.5], [0, 2.0]], np.float32))
    assert read_depth(tmp_path / "k.png", scale=1000)[0, 0] == 0              # the default, as in arrays
    assert read_depth(tmp_path / "k.png", scale=1000, invalid_value=None)[0, 0] == np.float32(65.535)


def test_an_exif_rotated_color_is_read_as_stored_with_a_warning(tmp_path):
    from PIL import Image

    from depthfill.errors import InputWarning
    from depthfill.io import read_color

    rgb = np.zeros((4, 6, 3), np.uint8)
    rgb[0, 0] = 255
    exif = Image.Exif()
    exif[0x0112] = 6
    Image.fromarray(rgb).save(tmp_path / "r.jpg", exif=exif, quality=100)
    with pytest.warns(InputWarning, match="EXIF orientation 6"):
        assert read_color(tmp_path / "r.jpg").shape == (4, 6, 3)
    Image.fromarray(rgb).save(tmp_path / "p.jpg", quality=100)
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        read_color(tmp_path / "p.jpg")


def test_a_depth_that_would_be_stored_as_65535_is_never_written_as_a_value(tmp_path):
    """65535 is the 16-bit files' missing marker: write_depth refuses a depth that rounds to it, and a dataset
    sample writes it as missing (it would read back as missing anyway, silently)."""
    from depthfill.data.format import DEPTH_SCALE, read_sample, write_sample

    with pytest.raises(InputError, match="65535 means missing"):
        write_depth(tmp_path / "d.png", np.array([[65.535, 1.0]], np.float32), scale=1000)
    write_depth(tmp_path / "ok.png", np.array([[65.534, 1.0]], np.float32), scale=1000)
    assert read_depth(tmp_path / "ok.png", scale=1000)[0, 0] == pytest.approx(65.534)
    d = np.full((2, 2), 2.0, np.float32)
    d[0, 0] = 65535 / DEPTH_SCALE  # 16.38375 m: rounds to 65535
    n = np.zeros((2, 2, 3), np.float32)
    n[..., 2] = -1
    _, depth = write_sample(tmp_path / "ds", "a", color=np.zeros((2, 2, 3), np.uint8), raw=d, depth=d, normals=n,
                            boundary=np.zeros((2, 2), np.uint8), color_ext="png")
    assert depth[0, 0] == 0 and read_sample(tmp_path / "ds", "a", color_ext="png")["depth"][0, 0] == 0
