"""Camera geometry: intrinsics changes keep projections consistent; normals of planes; frames."""
import numpy as np
import pytest

from depthfill import Intrinsics
from depthfill import InputError
from depthfill.geometry import (angular_error_deg, backproject, crop_with_intrinsics, d2d_channels_to_opencv,
                                depth_jump_mask, fit_intrinsics, scale_intrinsics, shift_intrinsics,
                                flip_with_intrinsics, normals_from_depth, opencv_to_d2d_channels,
                                opencv_to_opengl, pixel_rays, project, resize_with_intrinsics)
from depthfill.samples import SAMPLES

#: The depth2depth reference frame ships with the package (the same files as ../shared/data/depth2depth-reference).
D2D_SAMPLE = SAMPLES / "d2d-reference"


def plane_depth(H, W, K, n, dist):
    """z-depth of the plane n . X = -dist (n camera-facing, unit)."""
    rays = pixel_rays(H, W, K)
    return dist / -(rays @ n)


def test_tilted_plane_yields_constant_normals():
    K = Intrinsics(40.0, 42.0, 15.3, 11.8, 32, 24)
    n = np.array([0.3, -0.4, -0.8])
    n /= np.linalg.norm(n)
    d = plane_depth(24, 32, K, n, 2.0)
    est = normals_from_depth(d, K)
    np.testing.assert_allclose(est, np.broadcast_to(n, est.shape), atol=1e-5)


def test_normals_skip_missing_and_jumps():
    K = Intrinsics(20.0, 20.0, 8.0, 6.0, 16, 12)
    d = np.full((12, 16), 2.0)
    d[:, 8:] = 3.0  # a step: an occlusion, not a surface
    d[0, 0] = 0
    est = normals_from_depth(d, K)
    assert np.all(est[0, 0] == 0)
    # both sides are fronto-parallel planes: normal (0, 0, -1) right up to the step
    np.testing.assert_allclose(est[5, 7], [0, 0, -1], atol=1e-6)
    np.testing.assert_allclose(est[5, 8], [0, 0, -1], atol=1e-6)


def test_backproject_project_round_trip():
    K = Intrinsics(50.0, 48.0, 20.5, 14.5, 40, 30)
    d = np.random.default_rng(0).uniform(1, 3, (30, 40))
    P = backproject(d, K).reshape(-1, 3)
    uv = project(P, K)
    vv, uu = np.mgrid[0:30, 0:40]
    np.testing.assert_allclose(uv, np.stack([uu.ravel(), vv.ravel()], 1), atol=1e-4)


@pytest.mark.parametrize("size", [(80, 60), (20, 15), (64, 48)])
def test_resize_keeps_projection_consistent(size):
    """A 3D point's image position scales with the half-pixel convention: x' + 0.5 = s (x + 0.5)."""
    K = Intrinsics(50.0, 50.0, 19.5, 14.5, 40, 30)
    img = np.zeros((30, 40), np.float32)
    img2, K2 = resize_with_intrinsics(img, K, size)
    assert img2.shape == (size[1], size[0]) and (K2.width, K2.height) == size
    X = np.array([[0.3, -0.2, 2.0]])
    u, v = project(X, K)[0]
    u2, v2 = project(X, K2)[0]
    sx, sy = size[0] / 40, size[1] / 30
    assert u2 == pytest.approx(sx * (u + 0.5) - 0.5) and v2 == pytest.approx(sy * (v + 0.5) - 0.5)


def test_resize_nearest_keeps_zero_holes_and_values():
    d = np.zeros((4, 4), np.float32)
    d[:2, :2] = 1.5
    out, _ = resize_with_intrinsics(d, Intrinsics(4, 4, 1.5, 1.5, 4, 4), (8, 8), interpolation="nearest")
    assert set(np.unique(out)) == {0.0, 1.5} and (out == 1.5).sum() == 16


def test_crop_and_flip():
    K = Intrinsics(10.0, 10.0, 4.0, 3.0, 9, 7)
    img = np.arange(63).reshape(7, 9)
    c, Kc = crop_with_intrinsics(img, K, (2, 1, 5, 4))
    assert c[0, 0] == img[1, 2] and (Kc.cx, Kc.cy, Kc.width, Kc.height) == (2.0, 2.0, 5, 4)
    f, Kf = flip_with_intrinsics(img, K)
    assert f[0, 0] == img[0, 8] and Kf.cx == 4.0
    X = np.array([[0.2, 0.1, 1.0]])
    u, v = project(X, K)[0]
    uf, vf = project(X * [-1, 1, 1], Kf)[0]  # mirrored scene point lands on the mirrored pixel
    assert uf == pytest.approx(8 - u) and vf == pytest.approx(v)


def test_frame_conversions_are_inverse():
    n = np.random.default_rng(4).normal(size=(3, 4, 3))
    np.testing.assert_array_equal(d2d_channels_to_opencv(opencv_to_d2d_channels(n)), n)
    np.testing.assert_array_equal(opencv_to_opengl(opencv_to_opengl(n)), n)


def test_d2d_normals_convention_on_the_reference_frame():
    """Normals from the original's own output depth agree with its input normals read in our frame."""
    from depthfill.io import read_depth, read_normals_h5

    ref = D2D_SAMPLE
    d = read_depth(ref / "expected-output-depth.png", scale=4000)
    n = read_normals_h5(ref / "normals.h5")
    K = Intrinsics(185.0, 185.0, 128.0, 143 - 72.0, 256, 144)
    err = angular_error_deg(n, normals_from_depth(d, K))
    assert np.nanmedian(err) < 15  # with a wrong axis flip this is ~90-180 degrees


def test_angular_error():
    a = np.array([[1.0, 0, 0], [0, 0, 0]])
    b = np.array([[0.0, 1, 0], [1, 0, 0]])
    e = angular_error_deg(a, b)
    assert e[0] == pytest.approx(90) and np.isnan(e[1])


def test_shift_intrinsics_moves_every_projection():
    K = Intrinsics(300.0, 310.0, 159.5, 119.5, 320, 240)
    S = shift_intrinsics(K, 1.5, -2.0)
    assert (S.fx, S.fy, S.cx, S.cy, S.width, S.height) == (300.0, 310.0, 161.0, 117.5, 320, 240)
    pts = np.array([[0.3, -0.2, 2.0], [-1.0, 0.5, 3.5]])
    np.testing.assert_allclose(project(pts, S) - project(pts, K), [[1.5, -2.0], [1.5, -2.0]], atol=1e-12)


def test_depth_jump_mask_marks_both_sides_of_a_jump_only():
    d = np.full((4, 5), 2.0)
    d[:, 3:] = 1.0          # a 1 m step between columns 2 and 3
    d[0, 0] = 0.0           # missing: no jump to its neighbours
    d[3, 1] = 2.05          # 2.5%: under the 5% threshold
    m = depth_jump_mask(d)
    expected = np.zeros((4, 5), bool)
    expected[:, 2:4] = True
    np.testing.assert_array_equal(m, expected)
    assert not depth_jump_mask(d, abs_jump=1.5).any()   # 0.05 * 1 + 1.5 > the 1 m step


# ---- fit_intrinsics: the one rule for intrinsics stated for another image size ----------------------------------

KINECT = Intrinsics(585.0, 585.0, 320.0, 240.0, 640, 480)


def test_fit_intrinsics_same_size_is_unchanged_and_no_size_is_stated():
    assert fit_intrinsics(KINECT, 640, 480) is KINECT
    unsized = Intrinsics(585.0, 585.0, 320.0, 240.0)
    assert fit_intrinsics(unsized, 320, 240) == Intrinsics(585.0, 585.0, 320.0, 240.0, 320, 240)  # not rescaled
    assert fit_intrinsics((585, 585, 320, 240), 640, 480) == KINECT  # any form as_intrinsics takes


@pytest.mark.parametrize("size", [(320, 240), (1280, 960), (64, 48), (1296, 968), (400, 298)])
def test_fit_intrinsics_rescales_a_resized_image_of_the_same_aspect(size):
    """Within 0.02 of the aspect ratio (1296x968 and 400x298 are 0.006 and 0.009 off 4:3): the image is taken to
    be a resized one, and the intrinsics are scaled exactly as resize_with_intrinsics scales them."""
    w, h = size
    K = fit_intrinsics(KINECT, w, h)
    assert K == scale_intrinsics(KINECT, w, h) and (K.width, K.height) == (w, h)
    img = np.zeros((480, 640), np.float32)
    assert K == resize_with_intrinsics(img, KINECT, (w, h))[1]


@pytest.mark.parametrize("size", [(640, 400), (640, 360), (480, 640), (400, 293)])
def test_fit_intrinsics_refuses_another_aspect_ratio(size):
    w, h = size
    with pytest.raises(InputError, match=rf"intrinsics are for 640x480 images but the depth is {w}x{h} \(another "
                                         "aspect ratio\\)"):
        fit_intrinsics(KINECT, w, h, what="the depth")


def test_fit_intrinsics_tolerance_and_partial_sizes():
    assert fit_intrinsics(KINECT, 640, 400, aspect_tol=0.4).width == 640  # a looser rule where asked for
    with pytest.raises(InputError, match="another aspect ratio"):
        fit_intrinsics(KINECT, 320, 238, aspect_tol=0.0)
    half = Intrinsics(585.0, 585.0, 320.0, 240.0, 640, 0)
    assert fit_intrinsics(half, 640, 480) == KINECT
    with pytest.raises(InputError, match="only part of their image size"):
        fit_intrinsics(half, 320, 240)
    with pytest.raises(InputError, match="must be positive"):
        fit_intrinsics(KINECT, 0, 480)


def test_grid_changes_follow_the_intrinsics_stated_size():
    """resize / crop / flip and the rays take intrinsics stated for another size through fit_intrinsics: the
    same answer as the unsized intrinsics of the image itself; another aspect ratio is refused; a size must be two
    whole numbers (a string was read character by character)."""
    from depthfill.errors import InputError
    from depthfill.geometry import (crop_with_intrinsics, fit_intrinsics, flip_with_intrinsics,
                                    normals_from_depth, resize_with_intrinsics)
    from depthfill.geometry.camera import pixel_rays
    from depthfill.types import Intrinsics

    big = Intrinsics(585.0, 585.0, 319.5, 239.5, 640, 480)  # stated for 640x480
    img = np.zeros((240, 320), np.float32)
    own = fit_intrinsics(big, 320, 240)  # the 320x240 image's own
    assert resize_with_intrinsics(img, big, (160, 120))[1] == resize_with_intrinsics(img, own, (160, 120))[1]
    assert resize_with_intrinsics(img, big, (160, 120))[1].fx == pytest.approx(585.0 / 4)
    assert crop_with_intrinsics(img, big, (10, 20, 100, 50))[1] == crop_with_intrinsics(img, own, (10, 20, 100, 50))[1]
    assert flip_with_intrinsics(img, big)[1].cx == pytest.approx(319 - own.cx)
    np.testing.assert_allclose(pixel_rays(240, 320, big), pixel_rays(240, 320, own))
    d = np.full((240, 320), 2.0, np.float32)
    np.testing.assert_allclose(normals_from_depth(d + np.arange(320) * 0.01, big),
                               normals_from_depth(d + np.arange(320) * 0.01, own), atol=1e-6)
    with pytest.raises(InputError, match="another aspect ratio"):
        resize_with_intrinsics(np.zeros((200, 320)), big, (160, 100))
    for bad in ("320x240", (320,), (320, 0), (32.5, 24)):
        with pytest.raises(InputError, match=r"size \(width, height\) must be two whole numbers"):
            resize_with_intrinsics(img, own, bad)
    with pytest.raises(InputError, match="crop box must be"):
        crop_with_intrinsics(img, own, (0, 0, 100))
