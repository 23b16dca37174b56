"""A training run's folder and what the loop checks before it writes there: --overwrite never loses a finished
run to a failure, a folder of other files is refused, the frames' sizes are checked before the first batch, the
logs say what each step used, and the process's thread settings are left as they were."""
import json
import os
from pathlib import Path

import pytest
import torch

from depthfill.cli import main

DEBUG = Path("configs/train/debug.yaml").resolve()


def _cfg(tmp_path, name, text):
    path = tmp_path / f"{name}.yaml"
    path.write_text(f"base: {DEBUG}\n" + text)
    return str(path)


def _args(cfg, out, *extra):
    return ["train", str(cfg), "--out", str(out), "--quiet", "--threads", "1", *extra]


def _snapshot(out: Path) -> dict:
    return {p.name: p.read_bytes() for p in sorted(out.iterdir()) if p.is_file()}


@pytest.fixture(scope="module")
def finished_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("run") / "done"
    assert main(_args(DEBUG, out, "--iterations", "4")) == 0
    return out


def _copy_run(src: Path, dst: Path) -> Path:
    import shutil

    shutil.copytree(src, dst)
    return dst


@pytest.mark.parametrize("case", ["missing dataset", "diverges before its first checkpoint", "bad crop"])
def test_a_failed_overwrite_leaves_the_finished_run_as_it_was(finished_run, tmp_path, capsys, case):
    out = _copy_run(finished_run, tmp_path / "run")
    before = _snapshot(out)
    text = {"missing dataset": "data: {train: [{kind: dataset, path: /nonexistent/ds, split: train}]}\n",
            "diverges before its first checkpoint": "optim: {lr: 1.0e+30}\n",
            "bad crop": "data: {crop: [128, 160]}\n"}[case]
    assert main(_args(_cfg(tmp_path, "bad", text), out, "--overwrite", "--iterations", "3")) == 2
    assert _snapshot(out) == before  # every file as it was, the new run's config.yaml / csv gone
    assert [p.name for p in out.iterdir() if p.name.startswith(".")] == []
    capsys.readouterr()


def test_an_interrupted_overwrite_puts_the_run_back(finished_run, tmp_path, monkeypatch, capsys):
    from depthfill.train import loop

    out = _copy_run(finished_run, tmp_path / "run")
    before = _snapshot(out)

    def interrupted(*a, **k):
        raise KeyboardInterrupt
    monkeypatch.setattr(loop, "_train_step", interrupted)
    assert main(_args(DEBUG, out, "--overwrite", "--iterations", "3")) == 130
    assert _snapshot(out) == before
    assert "interrupted before the new run's first checkpoint" in capsys.readouterr().err


def test_a_set_aside_run_of_a_killed_process_is_recovered(finished_run, tmp_path, capsys):
    """An --overwrite killed (SIGKILL) before the new run's first checkpoint: the next start puts the old run back."""
    from depthfill.train.loop import _ASIDE_PREFIX

    out = _copy_run(finished_run, tmp_path / "run")
    before = _snapshot(out)
    aside = out / f"{_ASIDE_PREFIX}999999999"  # no such process
    aside.mkdir()
    for p in list(out.iterdir()):
        if p.is_file():
            os.replace(p, aside / p.name)
    (out / "config.yaml").write_text("the killed run's\n")
    assert main(_args(DEBUG, out, "--resume", "--iterations", "4")) == 0  # complete: nothing to do
    assert "restored the run that an interrupted --overwrite" in capsys.readouterr().err
    assert _snapshot(out) == before and not aside.exists()


def test_a_successful_overwrite_replaces_the_run(finished_run, tmp_path):
    out = _copy_run(finished_run, tmp_path / "run")
    assert main(_args(DEBUG, out, "--overwrite", "--iterations", "2")) == 0
    assert json.loads((out / "summary.json").read_text())["iterations"] == 2
    assert [p.name for p in out.iterdir() if p.name.startswith(".")] == []


def test_a_folder_of_other_files_is_refused(tmp_path, capsys):
    out = tmp_path / "notes"
    out.mkdir()
    (out / "config.yaml").write_text("my notes\n")
    (out / "paper.pdf").write_bytes(b"%PDF")
    assert main(_args(DEBUG, out, "--iterations", "2")) == 2
    assert "holds files that are not a training run's (paper.pdf)" in capsys.readouterr().err
    assert (out / "config.yaml").read_text() == "my notes\n"
    assert main(_args(DEBUG, out, "--iterations", "2", "--overwrite")) == 0  # beside them, when asked
    assert (out / "paper.pdf").read_bytes() == b"%PDF" and (out / "model.pt").is_file()
    logged = tmp_path / "logged"  # a script's log of the run, written before it starts, is not a foreign file
    logged.mkdir()
    (logged / "train_cli.log").write_text("")
    assert main(_args(DEBUG, logged, "--iterations", "2")) == 0


@pytest.mark.parametrize("text, match", [
    ("data: {train: [{kind: toy, n: 4, height: 64, width: 80}, {kind: toy, n: 4, height: 64, width: 96}]}\n",
     "several sizes (64x80 (H x W): ToyFrames; 64x96 (H x W): ToyFrames): set data.size"),
    ("data: {size: [80, 64]}\n", "changes the aspect ratio of ToyFrames's 64x80 (H x W) frames (height and width "
                                  "swapped?): give data.size [64, 80]"),
    ("data: {train: [{kind: toy, n: 4, height: 60, width: 80}]}\n", "the training frames are 60x80 (H x W), and "
                                                                     "the network needs multiples of 16"),
])
def test_frame_sizes_are_checked_before_the_first_batch(tmp_path, capsys, text, match):
    out = tmp_path / "o"
    assert main(_args(_cfg(tmp_path, "s", text), out, "--iterations", "2")) == 2
    err = capsys.readouterr().err
    assert match in err and "Traceback" not in err
    assert not out.exists()


def test_training_at_another_width_than_the_network_runs_at_is_warned(tmp_path, capsys):
    cfg = _cfg(tmp_path, "w", "model: {native_width: 160}\n")
    assert main(_args(cfg, tmp_path / "o", "--iterations", "1")) == 0
    assert "training at 80 px wide, but validation (best.pt) and inference run the network at " \
           "model.native_width 160 px" in capsys.readouterr().err
    assert main(_args(DEBUG, tmp_path / "o2", "--iterations", "1")) == 0
    assert "native_width" not in capsys.readouterr().err


def test_a_resume_beyond_its_iterations_is_refused(finished_run, tmp_path, capsys):
    out = _copy_run(finished_run, tmp_path / "run")
    (out / "model.pt").unlink()  # an interrupted run at step 4
    assert main(_args(DEBUG, out, "--resume", "--iterations", "2")) == 2
    assert "is at step 4, beyond train.iterations 2: give --iterations 4 or more" in capsys.readouterr().err


def test_the_lr_column_is_the_rate_each_step_used(tmp_path):
    import csv

    out = tmp_path / "o"
    cfg = _cfg(tmp_path, "wu", "optim: {lr: 1.0e-3, warmup: 4}\ntrain: {log_every: 1, val_every: 3}\n")
    assert main(_args(cfg, out, "--iterations", "5")) == 0
    with open(out / "train.csv") as fh:
        lrs = [float(r["lr"]) for r in csv.DictReader(fh)]
    assert lrs == pytest.approx([2.5e-4, 5e-4, 7.5e-4, 1e-3, 1e-3])


def test_images_per_s_leaves_validation_time_out(monkeypatch):
    from depthfill.train import loop

    clock = [100.0]
    monkeypatch.setattr(loop.time, "perf_counter", lambda: clock[0])
    meter = loop._LossMeter()
    for _ in range(2):
        meter.add({"loss": torch.tensor(1.0)}, lr=0.1)
        clock[0] += 1.0               # a step: 1 s
    meter.pause(50.0)                 # a validation: 50 s
    clock[0] += 50.0

    class _S:
        step, opt = 2, None

        @staticmethod
        def elapsed(now):
            return now
    row = meter.row(_S, loop.distributed.SINGLE, batch_size=4)
    assert row["images_per_s"] == pytest.approx(4.0) and row["lr"] == 0.1  # 8 images in 2 s of steps


def test_train_restores_the_thread_settings_and_writes_strict_json(tmp_path):
    from depthfill.train import config_from_dict, train

    previous = torch.get_num_threads()
    torch.set_num_threads(2)
    try:
        cfg = config_from_dict({"name": "t", "model": {"native_width": 80},
                                "data": {"train": [{"kind": "toy", "n": 2, "height": 64, "width": 80}]},
                                "train": {"iterations": 1, "batch_size": 1, "threads": 1, "progress": False}})
        summary = train(cfg, out=tmp_path / "o", quiet=True)
        assert torch.get_num_threads() == 2
    finally:
        torch.set_num_threads(previous)
    assert summary["best_val_median_all"] == float("inf")  # no validation source
    text = (tmp_path / "o" / "summary.json").read_text()
    json.loads(text, parse_constant=lambda c: pytest.fail(f"{c} in summary.json"))
    assert json.loads(text)["best_val_median_all"] is None


def test_only_the_scored_val_frames_are_read(tmp_path):
    from depthfill.train import config_from_dict, train

    cfg = config_from_dict({"name": "v", "model": {"native_width": 80},
                            "data": {"train": [{"kind": "toy", "n": 2, "height": 64, "width": 80}],
                                     "val": [{"kind": "toy", "n": 9, "seed": 50, "height": 64, "width": 80}],
                                     "val_max_frames": 3},
                            "train": {"iterations": 1, "batch_size": 1, "threads": 1, "progress": False}})
    summary = train(cfg, out=tmp_path / "o", quiet=True)
    assert summary["val_frames"] == 3 and summary["final_val"]["frames"] == 3


def test_a_resume_on_a_rebuilt_dataset_is_refused(tmp_path, capsys):
    import numpy as np

    from depthfill.data.format import write_manifest, write_sample
    from depthfill.types import Intrinsics

    ds = tmp_path / "ds"
    K = Intrinsics(30.0, 30.0, 15.5, 7.5, 32, 16)
    rng = np.random.default_rng(0)
    for name in ("a", "b"):
        depth = rng.uniform(1, 2, (16, 32)).astype(np.float32)
        normals = np.zeros((16, 32, 3), np.float32)
        normals[..., 2] = -1
        write_sample(ds, name, color=rng.integers(0, 255, (16, 32, 3), dtype=np.uint8), raw=depth, depth=depth,
                     normals=normals, boundary=np.zeros((16, 32), np.uint8), color_ext="png")

    def manifest(note):
        write_manifest(ds, kind="synth", intrinsics=K, color_ext="png", extra={"note": note},
                       samples=[{"name": "a", "split": "train"}, {"name": "b", "split": "train"}])
    manifest("first build")
    cfg = _cfg(tmp_path, "ds", f"model: {{native_width: 32}}\ndata: {{train: [{{kind: dataset, path: {ds}, "
                               "split: train}], val: []}\n")
    out = tmp_path / "o"
    assert main(_args(cfg, out, "--iterations", "2")) == 0
    assert json.loads((out / "data.json").read_text()).keys() == {str(ds)}
    (out / "model.pt").unlink()  # an interrupted run
    manifest("rebuilt")
    assert main(_args(cfg, out, "--iterations", "3", "--resume")) == 2
    assert f"the dataset(s) {ds} changed since" in capsys.readouterr().err
    manifest("first build")
    assert main(_args(cfg, out, "--iterations", "3", "--resume")) == 0
