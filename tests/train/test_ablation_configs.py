"""configs/train/ablation: what each network is, the data path from the environment, and a 2-step run of
every config (on toy frames in place of the dataset, so the test needs no data)."""
import json
from pathlib import Path

import pytest

from depthfill.errors import InputError
from depthfill.train import load_config, train
from depthfill.train.config import expand_env

ABLATION = Path(__file__).resolve().parents[2] / "configs" / "train" / "ablation"

EXPECTED = {  # config: (inputs, outputs, normal_target, loss pixels)
    "color_nb": ("color", ["normals", "boundaries"], "rendered", "both"),
    "depth_nb": ("depth", ["normals", "boundaries"], "rendered", "both"),
    "both_nb": ("both", ["normals", "boundaries"], "rendered", "both"),
    "color_d": ("color", ["depth"], "rendered", "both"),
    "color_dd": ("color", ["derivatives", "boundaries"], "rendered", "both"),
    "color_nndd": ("color", ["normals", "derivatives", "boundaries"], "rendered", "both"),
    "fcn_depth": ("depth", ["depth"], "rendered", "both"),
    "color_nb_target_raw": ("color", ["normals", "boundaries"], "raw", "both"),
    "color_nb_pixels_observed": ("color", ["normals", "boundaries"], "rendered", "observed"),
    "color_nb_pixels_unobserved": ("color", ["normals", "boundaries"], "rendered", "unobserved"),
    "color_nb_from_synth": ("color", ["normals", "boundaries"], "rendered", "both"),
    "paper_nb": ("color", ["normals", "boundaries"], "rendered", "both"),
}


def test_every_ablation_config_is_listed():
    assert sorted(p.stem for p in ABLATION.glob("*.yaml")) == sorted([*EXPECTED, "base"])


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_ablation_config_contents(name):
    cfg = load_config(ABLATION / f"{name}.yaml", environ={})
    inputs, outputs, target, pixels = EXPECTED[name]
    assert (cfg["model"]["inputs"], cfg["model"]["outputs"]) == (inputs, outputs)
    assert (cfg["data"]["normal_target"], cfg["loss"]["pixels"]) == (target, pixels)
    assert cfg["model"]["arch"] == ("paper" if name == "paper_nb" else "compact")
    # half resolution, the same schedule for all
    assert cfg["data"]["size"] == [128, 160] and cfg["model"]["native_width"] == 160
    assert (cfg["train"]["iterations"], cfg["train"]["batch_size"]) == (600, 8)
    assert cfg["init_from"] == ("runs/train/compact_synth/model.pt" if name == "color_nb_from_synth" else None)
    assert [s["path"] for s in cfg["data"]["train"] + cfg["data"]["val"]] == ["runs/data/7scenes"] * 2
    assert cfg["name"] == ("fcn_depth" if name == "fcn_depth" else f"ablation_{name}")


def test_data_path_comes_from_the_environment():
    cfg = load_config(ABLATION / "color_nb.yaml", environ={"DEPTHFILL_DATA": "runs/data/7scenes-reg"})
    assert [s["path"] for s in cfg["data"]["train"] + cfg["data"]["val"]] == ["runs/data/7scenes-reg"] * 2
    assert expand_env({"a": ["x${V}y", 3]}, {"V": "1"}) == {"a": ["x1y", 3]}
    assert expand_env("${V:-d}", {"V": ""}) == "d"
    with pytest.raises(InputError, match="environment variable V is not set"):
        expand_env("${V}", {})


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_ablation_config_trains_two_steps(name, tmp_path):
    toy = {"kind": "toy", "n": 2, "height": 64, "width": 80}
    cfg = load_config(ABLATION / f"{name}.yaml", {
        "data": {"train": [toy], "val": [dict(toy, seed=9)], "size": None},
        "model": {"native_width": 80, "width": 4},
        "train": {"iterations": 2, "batch_size": 2, "val_every": 2, "ckpt_every": 2, "progress": False},
        "init_from": None},  # (color_nb_from_synth starts from a trained network that a fresh checkout lacks)
        environ={})
    summary = train(cfg, out=tmp_path / name, quiet=True)
    assert summary["iterations"] == 2 and (tmp_path / name / "model.pt").is_file()
    final = json.loads((tmp_path / name / "summary.json").read_text())["final_val"]
    if "depth" in cfg["model"]["outputs"]:
        assert final["depth"]["all"]["n"] == 2 * 64 * 80       # the direct depth is validated too
    else:
        assert "depth" not in final
