"""The on-disk format round trip, the dataset reader and augmentations that keep intrinsics right."""
from __future__ import annotations

import json

import numpy as np
import pytest

from depthfill.data import augment as aug
from depthfill.data.dataset import DepthCompletionDataset
from depthfill.data.format import DEPTH_SCALE, read_manifest, read_sample, write_manifest, write_sample
from depthfill.errors import InputError
from depthfill.geometry import backproject, normals_from_depth
from depthfill.types import Intrinsics

K = Intrinsics(40.0, 40.0, 15.5, 11.5, 32, 24)


def tilted_plane_sample(rng):
    """A plane z = 2 + 0.3 x (exact normals), a hole in the raw depth, a few boundary labels."""
    H, W = 24, 32
    u = (np.arange(W) - K.cx) / K.fx
    v = (np.arange(H) - K.cy) / K.fy
    a = np.tile(u, (H, 1))
    depth = (2.0 / (1 - 0.3 * a)).astype(np.float32)  # z = 2 + 0.3 x with x = a z
    n = np.array([0.3, 0.0, -1.0]) / np.hypot(0.3, 1.0)
    normals = np.tile(n, (H, W, 1)).astype(np.float32)
    raw = depth + rng.normal(0, 0.002, depth.shape).astype(np.float32)
    raw[5:10, 3:12] = 0
    boundary = np.zeros((H, W), np.uint8)
    boundary[0, :4] = 1
    boundary[1, :4] = 2
    color = rng.integers(0, 256, (H, W, 3), dtype=np.uint8)
    return {"color": color, "raw": raw, "depth": depth, "normals": normals, "boundary": boundary}, v


def write_tiny_dataset(root, rng, n=3):
    samples = []
    for i in range(n):
        s, _ = tilted_plane_sample(rng)
        write_sample(root, f"x{i}", color_ext="png", **s)
        samples.append({"name": f"x{i}", "split": "train" if i < n - 1 else "val"})
    write_manifest(root, kind="synth", intrinsics=K, samples=samples, seeds={"master": 1}, color_ext="png")
    return samples


def test_sample_round_trip(tmp_path, rng):
    s, _ = tilted_plane_sample(rng)
    write_sample(tmp_path, "a", color_ext="png", **s)
    back = read_sample(tmp_path, "a", color_ext="png")
    np.testing.assert_array_equal(back["color"], s["color"])
    np.testing.assert_allclose(back["depth"], s["depth"], atol=0.5 / DEPTH_SCALE + 1e-7)
    np.testing.assert_allclose(back["depth_raw"], s["raw"], atol=0.5 / DEPTH_SCALE + 1e-7)
    np.testing.assert_allclose(back["normals"], s["normals"], atol=1e-4)
    np.testing.assert_array_equal(back["boundary"], s["boundary"])
    np.testing.assert_array_equal(back["unobserved"], s["raw"] == 0)
    np.testing.assert_array_equal(back["observed"], s["raw"] > 0)
    # the paper's encodings on disk: depth 4000/m, normals in the OpenGL frame (n_z > 0 toward the camera)
    import cv2

    q = cv2.imread(str(tmp_path / "depth" / "a.png"), cv2.IMREAD_UNCHANGED)
    assert q.dtype == np.uint16 and q[0, 0] == round(float(s["depth"][0, 0]) * 4000)
    qn = cv2.imread(str(tmp_path / "normals" / "a.png"), cv2.IMREAD_UNCHANGED)[..., ::-1]
    assert qn.dtype == np.uint16 and qn[0, 0, 2] > 32768  # z toward the camera is positive on disk


def test_manifest_and_dataset_items(tmp_path, rng):
    write_tiny_dataset(tmp_path, rng)
    m = read_manifest(tmp_path)
    assert m["splits"] == {"train": 2, "val": 1} and m["intrinsics"]["fx"] == 40.0
    ds = DepthCompletionDataset(tmp_path, "train", as_tensors=False)
    assert len(ds) == 2
    item = ds[0]
    assert item["color"].shape == (24, 32, 3) and item["color"].dtype == np.float32 and item["color"].max() <= 1
    np.testing.assert_array_equal(item["intrinsics"], [40, 40, 15.5, 11.5])
    assert item["unobserved"][..., 0].sum() == 45
    val = DepthCompletionDataset(tmp_path, "val", as_tensors=False)
    assert len(val) == 1 and val[0]["name"] == "x2"
    with pytest.raises(InputError, match="no samples in split"):
        DepthCompletionDataset(tmp_path, "test")


def test_dataset_tensors(tmp_path, rng):
    torch = pytest.importorskip("torch")
    write_tiny_dataset(tmp_path, rng)
    ds = DepthCompletionDataset(tmp_path, "train", size=(16, 12), hflip=1.0, seed=3)
    item = ds[1]
    assert item["color"].shape == (3, 12, 16) and item["depth"].shape == (1, 12, 16)
    assert item["normals"].shape == (3, 12, 16) and item["boundary"].dtype == torch.int64
    assert item["valid_mask_raw"].dtype == torch.bool
    # resize 32 -> 16 then flip: cx = 0.5 (15.5 + 0.5) - 0.5 = 7.5, mirrored 16 - 1 - 7.5 = 7.5
    np.testing.assert_allclose(item["intrinsics"].numpy(), [20, 20, 7.5, 5.5])
    loader = torch.utils.data.DataLoader(ds, batch_size=2)
    batch = next(iter(loader))
    assert batch["depth_raw"].shape == (2, 1, 12, 16)


def test_flip_keeps_geometry_consistent(rng):
    s, _ = tilted_plane_sample(rng)
    sample = {"color": s["color"], "depth_raw": s["raw"], "depth": s["depth"], "normals": s["normals"],
              "boundary": s["boundary"], "observed": s["raw"] > 0, "unobserved": s["raw"] == 0}
    f, Kf = aug.hflip(sample, K)
    assert Kf.cx == 32 - 1 - K.cx
    # back-projected points of the flipped image are the mirrored points (x -> -x)
    P = backproject(sample["depth"], K)
    Pf = backproject(f["depth"], Kf)
    np.testing.assert_allclose(Pf[:, ::-1] * [-1, 1, 1], P, atol=1e-5)
    # and the flipped normals (n_x negated) are the normals of the flipped surface
    est = normals_from_depth(f["depth"], Kf)
    np.testing.assert_allclose(est[2:-2, 2:-2], f["normals"][2:-2, 2:-2], atol=1e-4)
    np.testing.assert_allclose(f["normals"][0, 0], [-0.3 / np.hypot(0.3, 1), 0, -1 / np.hypot(0.3, 1)], atol=1e-6)


def test_crop_keeps_points_fixed(rng):
    s, _ = tilted_plane_sample(rng)
    sample = {"depth": s["depth"], "normals": s["normals"]}
    c, Kc = aug.crop(sample, K, (5, 3, 20, 16))
    np.testing.assert_allclose(backproject(c["depth"], Kc), backproject(s["depth"], K)[3:19, 5:25], atol=1e-6)
    r, Kr = aug.random_crop(sample, K, (10, 10), np.random.default_rng(0))
    assert r["depth"].shape == (10, 10) and Kr.width == 10
    with pytest.raises(InputError):
        aug.random_crop(sample, K, (40, 10), np.random.default_rng(0))


def test_augmentation_is_seeded(tmp_path, rng):
    write_tiny_dataset(tmp_path, rng)
    a = DepthCompletionDataset(tmp_path, "train", hflip=0.5, color_jitter=0.3, seed=9, as_tensors=False)
    b = DepthCompletionDataset(tmp_path, "train", hflip=0.5, color_jitter=0.3, seed=9, as_tensors=False)
    np.testing.assert_array_equal(a[0]["color"], b[0]["color"])
    a.set_epoch(1)
    assert not np.array_equal(a[0]["color"], b[0]["color"])


def test_manifest_errors(tmp_path):
    with pytest.raises(InputError, match="no manifest.json"):
        read_manifest(tmp_path)
    with pytest.raises(InputError, match="no such dataset folder"):
        read_manifest(tmp_path / "nope")
    (tmp_path / "manifest.json").write_text(json.dumps({"format": "other"}))
    with pytest.raises(InputError, match="format"):
        read_manifest(tmp_path)
    with pytest.raises(InputError, match="not unique"):
        write_manifest(tmp_path, kind="synth", intrinsics=K, samples=[{"name": "a", "split": "t"}] * 2)


def test_release_file_list_reader(tmp_path, rng):
    """A fake Matterport3D tree in the release's layout (three 16-bit normal PNGs, depth 4000/m)."""
    from depthfill.data.release import ReleaseFileListDataset
    from depthfill.io import encode_normals_png, write_color, write_depth, write_uint16_png

    s, _ = tilted_plane_sample(rng)
    scene = tmp_path / "17DRP5sb8fy"
    for sub in ("undistorted_color_images", "undistorted_depth_images", "mesh_images"):
        (scene / sub).mkdir(parents=True)
    write_color(scene / "undistorted_color_images" / "abc_i1_2.jpg", s["color"])
    write_depth(scene / "undistorted_depth_images" / "abc_d1_2.png", s["raw"], scale=4000)
    write_depth(scene / "mesh_images" / "abc_d1_2_mesh_depth.png", s["depth"], scale=4000)
    q = encode_normals_png(s["normals"], frame="opengl")
    for k, c in enumerate("xyz"):
        write_uint16_png(scene / "mesh_images" / f"abc_d1_2_mesh_n{c}.png", np.ascontiguousarray(q[..., k]))
    (tmp_path / "list.txt").write_text("# color images\n17DRP5sb8fy/undistorted_color_images/abc_i1_2.jpg\n")
    ds = ReleaseFileListDataset(tmp_path, tmp_path / "list.txt", intrinsics=K, size=None)
    item = ds[0]
    np.testing.assert_allclose(item["depth"], s["depth"], atol=1.5e-4)
    np.testing.assert_allclose(item["normals"], s["normals"], atol=1e-4)
    assert item["unobserved"].sum() == 45 and not item["boundary"].any()  # a plane has no boundaries
    with pytest.raises(InputError, match="do not apply"):
        (tmp_path / "bad.txt").write_text("x/y.jpg\n")
        ReleaseFileListDataset(tmp_path, tmp_path / "bad.txt").paths(0)


@pytest.mark.parametrize("level", [0, 1, 6])
def test_fast_png_writer_stores_the_same_pixels(tmp_path, rng, level):
    """write_sample(png_compression=...) (OpenCV, the synthetic builder's writer) stores exactly what the
    default io writers store: same decoded arrays, bit for bit."""
    s, _ = tilted_plane_sample(rng)
    s["raw"][0, 0] = 20.0  # beyond 65535 / 4000 m: clipped the same way
    write_sample(tmp_path / "pil", "a", color_ext="png", **s)
    write_sample(tmp_path / "cv", "a", color_ext="png", png_compression=level, **s)
    a = read_sample(tmp_path / "pil", "a", color_ext="png")
    b = read_sample(tmp_path / "cv", "a", color_ext="png")
    for key in a:
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)
    with pytest.raises(InputError, match="png_compression"):
        write_sample(tmp_path / "bad", "a", color_ext="png", png_compression=12, **s)


def test_dataset_size_is_width_height_and_checked(tmp_path, rng):
    write_tiny_dataset(tmp_path, rng)  # 32x24 frames
    for bad in ("32x24", 32, (16.5, 12), (0, 12)):
        with pytest.raises(InputError, match="two whole numbers of pixels"):
            DepthCompletionDataset(tmp_path, "train", size=bad)
    with pytest.raises(InputError, match=r"is \(width, height\) here.*give size=\(16, 12\)"):
        DepthCompletionDataset(tmp_path, "train", size=(12, 16))  # a training config's [height, width] order


def test_builders_and_the_dataset_refuse_counts_sizes_and_seeds_out_of_range(tmp_path):
    from depthfill.data.build_synth import build_synth_dataset

    for kw, match in ((dict(n_scenes=0), "n_scenes must be a whole number >= 1"),
                      (dict(views_per_scene=0), "views_per_scene must be a whole number >= 1"),
                      (dict(size="64x48"), r"size \(width, height\) must be two whole numbers")):
        args = dict(n_scenes=1, views_per_scene=1, seed=0, size=(64, 48), progress=False, workers=1) | kw
        with pytest.raises(InputError, match=match):
            build_synth_dataset(tmp_path / "s", **args)
        assert not (tmp_path / "s").exists()
