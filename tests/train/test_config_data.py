"""Config inheritance and the training data path (augmentation, batches)."""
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
    for name in ("base", "debug", "compact_synth", "compact_7scenes"):
        cfg = load_config(f"configs/train/{name}.yaml")
        assert cfg["optim"]["name"] in ("rmsprop", "adam")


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
    from depthfill.train.data import photometric_augment

    f = toy_frame(2, height=32, width=40)
    f = {k: f[k] for k in ("color", "raw_depth", "depth", "normals", "boundaries")}
    plain = augment(f, np.random.default_rng(5), flip=False, color_jitter=0.2)
    again = augment(f, np.random.default_rng(5), flip=False, color_jitter=0.2, photometric=0.0)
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
