"""configs/train/debug.yaml end to end through the CLI, then --resume to more iterations."""
import csv
import json

from depthfill.cli import main
from depthfill.model import Predictor


def test_debug_config_end_to_end_and_resume(tmp_path):
    out = tmp_path / "debug"
    assert main(["train", "configs/train/debug.yaml", "--out", str(out), "--quiet"]) == 0
    for name in ("config.yaml", "train.csv", "val.csv", "last.pt", "best.pt", "model.pt", "summary.json"):
        assert (out / name).is_file(), name
    summary = json.loads((out / "summary.json").read_text())
    assert summary["iterations"] == 30
    n = summary["final_val"]["normals"]
    assert n["all"]["n"] > 0 and 0 <= n["all"]["median"] <= 180
    assert main(["train", "configs/train/debug.yaml", "--out", str(out), "--quiet", "--resume",
                 "--iterations", "35", "--threads", "1"]) == 0
    assert json.loads((out / "summary.json").read_text())["iterations"] == 35
    import yaml
    assert yaml.safe_load((out / "config.yaml").read_text())["train"]["threads"] == 1
    with open(out / "train.csv") as fh:
        steps = [int(r["step"]) for r in csv.DictReader(fh)]
    assert steps == sorted(set(steps)) and steps[-1] == 35
    pred = Predictor.load(out / "model.pt")
    assert pred.predict(__import__("numpy").zeros((64, 80, 3), "uint8"))["normals"].shape == (64, 80, 3)


def test_training_exports_the_final_model_for_onnx_runtime(tmp_path):
    import numpy as np
    import pytest

    pytest.importorskip("onnx")
    pytest.importorskip("onnxruntime")
    from depthfill.model.ort import OrtPredictor, onnx_sibling

    out = tmp_path / "debug"
    assert main(["train", "configs/train/debug.yaml", "--out", str(out), "--quiet", "--iterations", "2"]) == 0
    assert json.loads((out / "summary.json").read_text())["onnx"] == "model.onnx"
    assert onnx_sibling(out / "model.pt") == out / "model.onnx"  # exported from this very model.pt
    color = np.random.default_rng(0).integers(0, 255, (64, 80, 3), dtype=np.uint8)
    a = OrtPredictor(out / "model.onnx", threads=1).predict(color)["normals"]
    b = Predictor.load(out / "model.pt", precision="fp32").predict(color)["normals"]
    assert np.abs(a - b).max() < 1e-4


def test_bad_config_is_an_input_error(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("base: missing.yaml\n")
    assert main(["train", str(bad), "--out", str(tmp_path / "o"), "--quiet"]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_bad_thread_count_is_an_input_error(tmp_path, capsys):
    assert main(["train", "configs/train/debug.yaml", "--out", str(tmp_path / "o"), "--quiet",
                 "--threads", "0"]) == 2
    assert "--threads" in capsys.readouterr().err
