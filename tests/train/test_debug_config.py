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


def test_a_base_that_is_not_a_path_is_an_input_error(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("base: [debug.yaml, 5]\n")
    assert main(["train", str(bad), "--out", str(tmp_path / "o"), "--quiet"]) == 2
    assert "base must be a path or a list of paths" in capsys.readouterr().err


def test_bad_thread_count_is_an_input_error(tmp_path, capsys):
    assert main(["train", "configs/train/debug.yaml", "--out", str(tmp_path / "o"), "--quiet",
                 "--threads", "0"]) == 2
    assert "--threads" in capsys.readouterr().err


def _cfg(tmp_path, name, text):
    path = tmp_path / f"{name}.yaml"
    path.write_text(f"base: {__import__('pathlib').Path('configs/train/debug.yaml').resolve()}\n" + text)
    return str(path)


def test_a_folder_holding_a_run_is_never_overwritten_silently(tmp_path, capsys):
    """A second run into a run's folder (a forgotten --resume) is refused; --overwrite starts over; a resume with a
    changed optimiser is refused (the state it resumes would keep the old one); a complete run is left as it is."""
    out = tmp_path / "run"
    args = ["train", "configs/train/debug.yaml", "--out", str(out), "--quiet", "--iterations", "4", "--threads", "1"]
    assert main(args) == 0
    mtime = (out / "last.pt").stat().st_mtime_ns
    assert main(args) == 2
    assert "holds a training run: --resume continues it, --overwrite starts over" in capsys.readouterr().err
    assert (out / "last.pt").stat().st_mtime_ns == mtime
    summary = (out / "summary.json").read_text()
    assert main(args + ["--resume"]) == 0  # complete at step 4: nothing to do, the summary stays
    assert "nothing to do" in capsys.readouterr().err and (out / "summary.json").read_text() == summary
    lr = _cfg(tmp_path, "lr", "optim: {lr: 1.0e-5}\n")
    assert main(["train", lr, "--out", str(out), "--quiet", "--iterations", "6", "--resume"]) == 2
    assert "these settings differ from its config.yaml: optim.lr" in capsys.readouterr().err
    assert main(args + ["--overwrite", "--iterations", "3"]) == 0
    assert json.loads((out / "summary.json").read_text())["iterations"] == 3


def test_config_values_and_data_sources_are_checked_before_training(tmp_path, capsys):
    cases = [("optim: {lr: 1e-3}\n", "optim.lr must be a number, got '1e-3' (YAML reads a number like 1e-3 as text"),
             ("train: {iterations: '5'}\n", "train.iterations must be a whole number"),
             ("train: {val_every: 0}\n", "train.val_every must be >= 1"),
             ("optim: {lr: -1.0}\n", "optim.lr must be > 0"),
             ("data: {size: 64}\n", "data.size must be [height, width]"),
             ("data: {flip: 'no'}\n", "data.flip must be true or false"),
             ("loss: {class_weights: [1.0, 100.0]}\n", "loss.class_weights must be three positive numbers"),
             ("loss: {weights: {normal: 0.0}}\n", "unknown config key loss.weights.'normal'"),
             ("data: {val: [{kind: toy, n: 2, sed: 3}]}\n", "unknown key(s) 'sed' in data.val[0]"),
             ("data: {val: [{kind: dataset, path: x}]}\n", "data.val[0] names no split"),
             ("data: {train: {kind: toy, n: 4}}\n", "data.train must be a list"),
             ("loss: {pixels: observd}\n", "loss.pixels must be one of observed, unobserved, both"),
             ("loss: {normal_loss: cosin}\n", "loss.normal_loss must be one of cosine, angular"),
             ("optim: {name: sgd}\n", "optim.name must be one of rmsprop, adam"),
             ("train: {precision: fp16}\n", "train.precision must be one of auto, bf16, fp32"),
             ("data: {normal_target: mesh}\n", "data.normal_target must be one of rendered, raw"),
             ("data: {val_max_frames: 0}\n", "data.val_max_frames must be a whole number >= 1"),
             ("data: {val_max_frames: abc}\n", "data.val_max_frames must be a whole number >= 1"),
             ("init_from: 5\n", "init_from must be a path"),
             ("out: 5\n", "out must be a path"),
             ("optim: {alpha: 1.5}\n", "optim.alpha (RMSprop's smoothing constant) must be in [0, 1)"),
             ("data: {train: [{kind: dataset, path: x, split: train, first: x}]}\n",
              "data.train[0].first must be a whole number"),
             ("data: {train: [{kind: dataset, path: 5, split: train}]}\n", "data.train[0].path must be a dataset"),
             ("data: {train: [{kind: dataset, path: x, split: [train]}]}\n", "data.train[0].split must be text"),
             ("data: {train: [{kind: dataset, path: x, split: train, upright: [0, 1]}]}\n",
              "data.train[0].upright must be an axis"),
             ("data: {train: [{kind: toy, n: -3}]}\n", "data.train[0].n must be a whole number >= 1"),
             ("data: {train: [{kind: toy, n: 2, seed: -1}]}\n", "data.train[0].seed must be a whole number >= 0"),
             ("data: {train: [{kind: toy, n: 2, height: 0}]}\n", "data.train[0].height must be a whole number >= 16"),
             ("data: {train: [{kind: mesh, n: 2}]}\n", "data.train[0].kind must be one of dataset, toy")]
    for i, (text, match) in enumerate(cases):
        assert main(["train", _cfg(tmp_path, f"c{i}", text), "--out", str(tmp_path / f"o{i}"), "--quiet"]) == 2, text
        err = capsys.readouterr().err
        assert match in err and "Traceback" not in err, (text, err)
        assert not (tmp_path / f"o{i}").exists()


def test_a_diverging_run_is_an_error_and_writes_no_model(tmp_path, capsys):
    out = tmp_path / "nan"
    cfg = _cfg(tmp_path, "nan", "optim: {lr: 1.0e+30}\n")
    assert main(["train", cfg, "--out", str(out), "--quiet", "--iterations", "3", "--threads", "1"]) == 2
    err = capsys.readouterr().err
    assert "training diverged" in err and "lower optim.lr" in err and not (out / "model.pt").exists()


def test_a_depth_network_keeps_its_best_by_depth_rel(tmp_path, capsys):
    """A network without a normal head (the FCN baseline's kind) chooses best.pt by its depth's Rel, and the
    summary the command prints is its depth validation, not NaN normals."""
    out = tmp_path / "fcn"
    cfg = _cfg(tmp_path, "fcn", "model: {inputs: depth, outputs: [depth]}\n")
    assert main(["train", cfg, "--out", str(out), "--quiet", "--iterations", "4", "--threads", "1"]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert "val_depth" in printed and "val_normals" not in printed
    summary = json.loads((out / "summary.json").read_text())
    assert summary["best_val_criterion"] == "val depth Rel, all pixels" and (out / "best.pt").is_file()
    assert summary["best_val_median_all"] <= summary["final_val"]["depth"]["all"]["rel"]  # the best so far


def test_the_configs_choices_are_the_codes():
    from depthfill.train.config import CHOICES
    from depthfill.train.losses import NORMAL_LOSSES, PIXEL_SETS

    assert CHOICES["loss.pixels"] == PIXEL_SETS and CHOICES["loss.normal_loss"] == tuple(NORMAL_LOSSES)
