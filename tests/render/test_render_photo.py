"""Photo textures (depthfill.render.photo): patches cut from real frames, their tri-planar mapping, and the
photo-textured synthetic rooms."""
from __future__ import annotations

import cv2
import numpy as np
import pytest

from depthfill.errors import InputError
from depthfill.render.photo import assign_photos, cut_patches, load_patches, photo_albedo, texture_images


def _images(seed=0):
    rng = np.random.default_rng(seed)
    return [rng.integers(0, 255, (48, 64, 3), dtype=np.uint8) for _ in range(3)]


def test_cut_patches_shape_range_and_seed():
    a = cut_patches(_images(), n=5, size=16, rng=np.random.default_rng(1))
    b = cut_patches(_images(), n=5, size=16, rng=np.random.default_rng(1))
    assert a.shape == (5, 16, 16, 3) and a.dtype == np.float32
    np.testing.assert_array_equal(a, b)
    assert a.min() >= 0 and a.max() <= 1
    means = a.reshape(5, -1).mean(1)
    assert np.all(means > 0.05) and np.all(means < 0.65)
    # a uniform image gives a uniform patch of its linearised value (mean inside [0.1, 0.6] keeps its level)
    flat = cut_patches([np.full((40, 40, 3), 150, np.uint8)], n=1, size=8, rng=np.random.default_rng(0))
    np.testing.assert_allclose(flat, (150 / 255) ** 2.2, rtol=1e-5)
    with pytest.raises(InputError):
        cut_patches([], n=1, rng=np.random.default_rng(0))
    tiny = cut_patches([np.zeros((10, 12, 3), np.uint8)], n=3, size=8, rng=np.random.default_rng(0))
    assert tiny.shape == (3, 8, 8, 3)  # frames smaller than min_side still give patches


def test_photo_albedo_tiles_the_patch_across_the_dominant_axis():
    S = 4
    patch = np.arange(S * S * 3, dtype=np.float32).reshape(1, S, S, 3) / (S * S * 3)
    # points on a wall facing +x (normal x dominant): the texture runs along world y (u) and z (v)
    y, z = np.meshgrid((np.arange(S) + 0.5) / S, (np.arange(S) + 0.5) / S)
    pts = np.stack([np.full(S * S, 2.0), y.ravel(), z.ravel()], 1).astype(np.float32)
    nrm = np.tile([[-1.0, 0.1, 0.0]], (S * S, 1)).astype(np.float32)
    out = photo_albedo(pts, nrm, np.zeros(S * S, np.int64), np.ones(S * S, np.float32), patch)
    np.testing.assert_array_equal(out, patch[0].reshape(-1, 3))  # one tile per metre: texel (row=z, col=y)
    # the next tile along y is mirrored, so the tiles meet without a seam
    out2 = photo_albedo(pts + np.float32([0, 1, 0]), nrm, np.zeros(S * S, np.int64), np.ones(S * S, np.float32),
                        patch)
    np.testing.assert_array_equal(out2.reshape(S, S, 3), patch[0][:, ::-1])


def test_assign_photos_respects_fraction_and_exclusions():
    rng = np.random.default_rng(0)
    idx, scale = assign_photos(1000, 7, fraction=0.3, rng=rng)
    assert 0.25 < np.mean(idx >= 0) < 0.35 and idx.max() <= 6 and idx.min() >= -1
    assert np.all((scale >= 0.3) & (scale <= 1.5))
    excl = np.zeros(10, bool)
    excl[:5] = True
    idx, _ = assign_photos(10, 3, fraction=1.0, rng=rng, exclude=excl)
    assert np.all(idx[:5] == -1) and np.all(idx[5:] >= 0)
    with pytest.raises(InputError):
        assign_photos(3, 3, fraction=1.5, rng=rng)


def test_load_patches_reads_a_dataset_color_folder(tmp_path):
    (tmp_path / "color").mkdir()
    for k, img in enumerate(_images()):
        cv2.imwrite(str(tmp_path / "color" / f"f{k}.png"), img)
    assert len(texture_images(tmp_path)) == 3
    p = load_patches((str(tmp_path),), n=4, size=8, seed=3)
    assert p.shape == (4, 8, 8, 3)
    with pytest.raises(InputError, match="does not exist"):
        texture_images(tmp_path / "nope")


def test_photo_textured_room_keeps_geometry_and_changes_color(tmp_path):
    pytest.importorskip("open3d")
    from depthfill.data.build_synth import render_scene_views

    photos = np.stack([np.full((8, 8, 3), v, np.float32) for v in (0.05, 0.5)])
    photos[1, ::2, :, 0] = 0.9  # a striped red patch
    _, plain = render_scene_views(3, 0, views=1, size=(64, 48))
    _, photo = render_scene_views(3, 0, views=1, size=(64, 48), photos=photos, photo_fraction=1.0)
    np.testing.assert_array_equal(plain[0].depth, photo[0].depth)  # same room, same pose
    np.testing.assert_array_equal(plain[0].raw, photo[0].raw)  # same sensor noise stream
    assert np.abs(plain[0].color.astype(int) - photo[0].color.astype(int)).mean() > 5
