"""Config inheritance and the training data path (augmentation, batches)."""
from pathlib import Path

import numpy as np
import pytest

from depthfill.errors import InputError
from depthfill.train.config import load_config
from depthfill.train.data import BatchSampler, FramePool, augment, collate
from depthfill.train.toy import ToyFrames, toy_frame


def test_base_inheritance(tmp_path):
    (tmp_path / "a.yaml").write_text("name: a\noptim: {lr: 0.5, decay_every: 7}\n")
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "b.yaml").write_text("base: ../a.yaml\nname: b\noptim: {lr: 0.25}\n")
    cfg = load_config(tmp_path / "sub" / "b.yaml")
    assert cfg["name"] == "b" and cfg["optim"]["lr"] == 0.25 and cfg["optim"]["decay_every"] == 7
    assert cfg["optim"]["name"] == "rmsprop"  # from the defaults
    (tmp_path / "c.yaml").write_text("base: a.yaml\noptim: {lrr: 1}\n")
    with pytest.raises(InputError, match="lrr"):
        load_config(tmp_path / "c.yaml")
    (tmp_path / "d.yaml").write_text("base: d.yaml\n")
    with pytest.raises(InputError, match="circular"):
        load_config(tmp_path / "d.yaml")


def test_shipped_configs_load():
    """Every config in configs/train passes the key, type and range checks, and every dataset source names its
    split (without one a source would read the val frames into training)."""
    paths = sorted(Path("configs/train").rglob("*.yaml"))
    assert len(paths) > 40
    for path in paths:
        cfg = load_config(path)
        assert cfg["optim"]["name"] in ("rmsprop", "adam"), path
        for src in cfg["data"]["train"] + cfg["data"]["val"]:
            assert src.get("kind", "dataset") != "dataset" or src["split"] in ("train", "val"), path


def test_toy_frame_contract():
    f = toy_frame(3, height=32, width=40)
    assert f["color"].dtype == np.uint8 and f["color"].shape == (32, 40, 3)
    assert np.all(f["depth"] > 0) and np.any(f["raw_depth"] == 0)
    np.testing.assert_allclose(np.linalg.norm(f["normals"], axis=2), 1, atol=1e-5)
    assert np.all(f["normals"][..., 2] < 0)  # camera-facing in the OpenCV frame
    assert set(np.unique(f["boundaries"])) <= {0, 1, 2}


def test_flip_negates_normal_x():
    f = toy_frame(1, height=16, width=16)
    f = {k: f[k] for k in ("color", "raw_depth", "depth", "normals", "boundaries")}
    rng = np.random.default_rng(0)
    while True:  # find a draw that flips
        g = augment(f, rng, flip=True)
        if not np.array_equal(g["color"], f["color"]):
            break
    np.testing.assert_array_equal(g["normals"][:, ::-1, 0], -f["normals"][..., 0])
    np.testing.assert_array_equal(g["normals"][:, ::-1, 1:], f["normals"][..., 1:])
    np.testing.assert_array_equal(g["depth"][:, ::-1], f["depth"])


def test_batches_are_reproducible_by_step():
    pool = FramePool([ToyFrames(5, height=16, width=16)])
    s = BatchSampler(pool, batch_size=2, seed=3, color_jitter=0.2)
    a, b = s.batch(7), s.batch(7)
    for k in a:
        assert np.array_equal(a[k].numpy(), b[k].numpy()), k
    assert a["input"].shape == (2, 3, 16, 16) and a["normals"].shape == (2, 3, 16, 16)
    assert a["boundaries"].dtype.is_floating_point is False
    c = collate([pool[0]], inputs="both")
    assert c["input"].shape == (1, 5, 16, 16)


def test_photometric_augmentation_changes_only_the_color_and_is_reproducible():
    from depthfill.data.augment import photometric as photometric_augment

    f = toy_frame(2, height=32, width=40)
    f = {k: f[k] for k in ("color", "raw_depth", "depth", "normals", "boundaries")}
    plain = augment(f, np.random.default_rng(5), flip=False, color_jitter=0.2)
    again = augment(f, np.random.default_rng(5), flip=False, color_jitter=0.2, photometric=0.0, hue=0.0)
    assert np.array_equal(plain["color"], again["color"])  # off = the old augmentation, draw for draw
    g = augment(f, np.random.default_rng(5), flip=False, photometric=0.3)
    h = augment(f, np.random.default_rng(5), flip=False, photometric=0.3)
    assert g["color"].dtype == np.uint8 and g["color"].shape == f["color"].shape
    assert np.array_equal(g["color"], h["color"]) and not np.array_equal(g["color"], f["color"])
    for k in ("raw_depth", "depth", "normals", "boundaries"):
        assert np.array_equal(g[k], f[k]), k
    # every branch (blur, noise, JPEG) over a few draws, and the output stays a valid image
    rng = np.random.default_rng(0)
    for _ in range(20):
        out = photometric_augment(f["color"], rng, strength=0.3)
        assert out.dtype == np.uint8 and out.shape == f["color"].shape
    pool = FramePool([ToyFrames(3, height=16, width=16)])
    with pytest.raises(InputError, match="photometric"):
        BatchSampler(pool, batch_size=2, seed=0, photometric=1.5)
    assert load_config("configs/train/rooms/fast_holdout_kitchen_photo.yaml")["data"]["photometric"] == 0.3


def test_hue_rotation_turns_colours_about_the_grey_axis():
    from depthfill.data.augment import hue_rotate

    primaries = np.array([[[255, 0, 0], [0, 255, 0], [0, 0, 255], [90, 90, 90]]], np.uint8)
    assert np.array_equal(hue_rotate(primaries, 120.0), primaries[:, [1, 2, 0, 3]])  # R -> G -> B -> R, grey stays
    assert np.array_equal(hue_rotate(primaries, -120.0), primaries[:, [2, 0, 1, 3]])
    assert np.array_equal(hue_rotate(primaries, 0.0), primaries)
    assert np.array_equal(hue_rotate(primaries, 360.0), primaries)
    # away from the clip: each pixel's mean and its distance from grey are kept, its hue turned by the angle
    c = np.array([[[100, 120, 150], [60, 80, 70]]], np.uint8)
    r = hue_rotate(c, 37.0).astype(np.float64)
    c = c.astype(np.float64)
    assert np.allclose(r.mean(-1), c.mean(-1), atol=0.7)
    dc, dr = c - c.mean(-1, keepdims=True), r - r.mean(-1, keepdims=True)
    assert np.allclose(np.linalg.norm(dr, axis=-1), np.linalg.norm(dc, axis=-1), atol=1.0)
    cos = (dc * dr).sum(-1) / np.linalg.norm(dc, axis=-1) / np.linalg.norm(dr, axis=-1)
    assert np.allclose(np.degrees(np.arccos(cos)), 37.0, atol=2.0)


def test_hue_augmentation_changes_only_the_color_and_is_reproducible():
    f = toy_frame(3, height=32, width=40)
    f = {k: f[k] for k in ("color", "raw_depth", "depth", "normals", "boundaries")}
    g = augment(f, np.random.default_rng(2), flip=False, hue=1.0)
    h = augment(f, np.random.default_rng(2), flip=False, hue=1.0)
    assert np.array_equal(g["color"], h["color"]) and not np.array_equal(g["color"], f["color"])
    for k in ("raw_depth", "depth", "normals", "boundaries"):
        assert np.array_equal(g[k], f[k]), k
    pool = FramePool([ToyFrames(3, height=16, width=16)])
    with pytest.raises(InputError, match="data.hue"):
        BatchSampler(pool, batch_size=2, seed=0, hue=-0.1)
    assert load_config("configs/train/compact_hue_ft.yaml")["data"]["hue"] == 0.5


def _plane_frame(n, d, *, H=48, W=64, f=60.0):
    """A plane n . X = d seen by a camera with fx = fy = f and the principal point at the image centre: its depth
    (H, W) metres, constant normals n and a gradient color."""
    v, u = np.mgrid[0:H, 0:W].astype(np.float64)
    rays = np.stack([(u - (W - 1) / 2) / f, (v - (H - 1) / 2) / f, np.ones_like(u)], -1)
    depth = (d / (rays @ n)).astype(np.float32)
    color = (np.stack([u * 3, v * 4, u + v], -1) + 10).clip(0, 255).astype(np.uint8)
    return {"color": color, "raw_depth": depth.copy(), "depth": depth, "boundaries": np.zeros((H, W), np.uint8),
            "normals": np.broadcast_to(n, (H, W, 3)).astype(np.float32)}, rays


def test_roll_turns_the_images_and_the_normals_alike():
    """A rolled plane frame is the frame of the rolled plane: its normals are the rotated normal exactly, and
    its depth is that plane's depth (to the nearest-pixel resampling)."""
    from depthfill.data.augment import roll

    def roll_frame(frame, angle):
        return roll(frame, None, angle)[0]

    n = np.array([0.5, -0.3, -0.8])
    n /= np.linalg.norm(n)
    fr, rays = _plane_frame(n, -2.0)
    assert np.array_equal(roll_frame(fr, 0.0)["depth"], fr["depth"])
    g = roll_frame(fr, 40.0)
    a = np.radians(40.0)  # counter-clockwise as displayed (y down): (x, y) -> (cos x + sin y, -sin x + cos y)
    n2 = np.array([np.cos(a) * n[0] + np.sin(a) * n[1], -np.sin(a) * n[0] + np.cos(a) * n[1], n[2]])
    inside = g["depth"] > 0
    assert 0.6 < inside.mean() < 0.95  # the corners left the view: no target there
    np.testing.assert_allclose(g["normals"][inside], np.broadcast_to(n2, (inside.sum(), 3)), atol=1e-6)
    assert not np.any(g["normals"][~inside]) and not np.any(g["raw_depth"][~inside])
    want = -2.0 / (rays @ n2)
    rel = np.abs(g["depth"][inside] - want[inside]) / want[inside]
    assert np.median(rel) < 0.005 and rel.max() < 0.03  # the other sign of the angle gives ~20% off
    assert g["color"].dtype == np.uint8 and g["color"].min() > 0  # mirrored, not black, outside the source


def test_roll_augmentation_rolls_about_half_the_frames_and_is_off_by_default():
    fr, _ = _plane_frame(np.array([0.0, 0.0, -1.0]), -2.0)
    rng = np.random.default_rng(1)
    rolled = sum(np.any(augment(fr, rng, flip=False, roll=60.0)["depth"] == 0) for _ in range(40))
    assert 12 <= rolled <= 28
    plain = augment(fr, np.random.default_rng(5), flip=True, color_jitter=0.2)
    again = augment(fr, np.random.default_rng(5), flip=True, color_jitter=0.2, roll=0.0)
    assert np.array_equal(plain["color"], again["color"])  # off = the old augmentation, draw for draw
    pool = FramePool([ToyFrames(3, height=16, width=16)])
    with pytest.raises(InputError, match="data.roll"):
        BatchSampler(pool, batch_size=2, seed=0, roll=-5)


def test_training_and_the_dataset_reader_augment_alike(tmp_path):
    """One augmentation: a training frame and the same sample read by DepthCompletionDataset, with the same
    generator and strengths, come out the same (color, depth, normals, labels), and the reader's intrinsics
    follow the crop and the flip as geometry says."""
    from depthfill.data import augment as aug
    from depthfill.data.dataset import DepthCompletionDataset
    from depthfill.data.format import read_sample, write_manifest, write_sample
    from depthfill.types import Intrinsics

    fr, _ = _plane_frame(np.array([0.3, -0.2, -0.9]) / np.linalg.norm([0.3, -0.2, -0.9]), -2.0, H=24, W=32)
    fr["raw_depth"][5:9, 4:12] = 0
    K = Intrinsics(30.0, 30.0, 15.5, 11.5, 32, 24)
    write_sample(tmp_path, "a", color_ext="png", color=fr["color"], raw=fr["raw_depth"], depth=fr["depth"],
                 normals=fr["normals"], boundary=fr["boundaries"])
    write_manifest(tmp_path, kind="synth", intrinsics=K, color_ext="png", samples=[{"name": "a", "split": "train"}])
    s = read_sample(tmp_path, "a", color_ext="png")
    frame = {"color": s["color"], "raw_depth": s["depth_raw"], "depth": s["depth"], "normals": s["normals"],
             "boundaries": s["boundary"], "intrinsics": K}
    kw = dict(color_jitter=0.3, photometric=0.3, roll=40.0, hue=0.5)
    ds = DepthCompletionDataset(tmp_path, "train", hflip=0.5, crop=(20, 16), seed=4, as_tensors=False, **kw)
    rolled = 0
    for epoch in range(6):
        ds.set_epoch(epoch)
        item, Ki = ds.load(0)
        rolled += bool(np.any(item["depth"] == 0))  # the plane's depth is complete: zeros are rolled-out corners
        t = augment(frame, np.random.default_rng([4, epoch, 0]), flip=True, crop=(16, 20), **kw)
        for a, b in (("color", "color"), ("raw_depth", "depth_raw"), ("depth", "depth"), ("normals", "normals"),
                     ("boundaries", "boundary")):
            assert np.array_equal(t[a], item[b]), (epoch, a)
        assert t["intrinsics"] == Ki and Ki.width == 20 and Ki.height == 16
    assert 0 < rolled < 6  # both branches of the roll were taken
    with pytest.raises(InputError, match="photometric"):
        DepthCompletionDataset(tmp_path, "train", photometric=1.0)
    with pytest.raises(InputError, match="hflip"):
        DepthCompletionDataset(tmp_path, "train", hflip=2)
    with pytest.raises(InputError, match="hue"):
        DepthCompletionDataset(tmp_path, "train", hue=1.5)
    flipped, Kf = aug.hflip({"depth": s["depth"]}, K)
    assert Kf.cx == 31 - K.cx and np.array_equal(flipped["depth"], s["depth"][:, ::-1])


def test_an_upright_dataset_source_turns_each_frame_by_its_pose(tmp_path):
    """A camera rolled by 30 degrees sees a plane facing world up; ``upright: z`` turns its frame so that the
    plane's normal points up the image (the pose's roll undone), the unrolled source keeps it as recorded, and
    a frame without a pose is named."""
    from depthfill.data.format import write_manifest, write_sample
    from depthfill.train.data import DatasetFrames, open_source
    from depthfill.types import Intrinsics

    from ..geometry.test_camera_roll import rolled_camera

    H, W = 12, 16
    K = Intrinsics(20.0, 20.0, (W - 1) / 2, (H - 1) / 2, W, H)
    T = rolled_camera(30.0)
    up_cam = (T[:3, :3].T @ np.array([0.0, 0, 1])).astype(np.float32)
    ones = np.ones((H, W), np.float32)
    write_sample(tmp_path, "a", color_ext="png", color=np.full((H, W, 3), 90, np.uint8), raw=ones, depth=ones,
                 normals=np.broadcast_to(up_cam, (H, W, 3)).copy(), boundary=np.zeros((H, W), np.uint8))
    write_manifest(tmp_path, kind="fuse", intrinsics=K, color_ext="png",
                   samples=[{"name": "a", "split": "train", "pose": T.tolist()}])
    as_recorded = DatasetFrames(tmp_path, "train")[0]
    np.testing.assert_allclose(as_recorded["normals"][H // 2, W // 2], up_cam, atol=1e-3)  # stored as fp16
    f = open_source({"kind": "dataset", "path": str(tmp_path), "split": "train", "upright": "z"})[0]
    np.testing.assert_allclose(f["normals"][H // 2, W // 2], [0, -1, 0], atol=1e-3)
    assert f["depth"][0, 0] == 0 and f["depth"][H // 2, W // 2] == 1  # the corners turned out of view: no target
    assert f["intrinsics"] == K and f["color"].shape == (H, W, 3)
    write_manifest(tmp_path, kind="fuse", intrinsics=K, color_ext="png", samples=[{"name": "a", "split": "train"}])
    with pytest.raises(InputError, match="pose per frame"):
        DatasetFrames(tmp_path, "train", upright="z")
