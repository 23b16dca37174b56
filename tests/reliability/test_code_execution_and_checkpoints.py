"""No code from a file ever runs (issue 14): training state is loaded with weights_only=True; a killed run
resumes from its last complete checkpoint."""
import pickle

import pytest

torch = pytest.importorskip("torch")

from depthfill import InputError  # noqa: E402
from depthfill.train.loop import TRAIN_FORMAT, _CSV, load_training_state  # noqa: E402


class _Payload:
    """Unpickling this object creates the file named in ``marker`` (what an attacker's code would do)."""

    def __init__(self, marker):
        self.marker = str(marker)

    def __reduce__(self):
        return (open, (self.marker, "w"))


def _crafted_last_pt(path, marker):
    state = {"format": TRAIN_FORMAT, "state_dict": {}, "optimizer": {}, "scheduler": {}, "step": 0,
             "torch_rng": torch.get_rng_state(), "payload": _Payload(marker)}
    with open(path, "wb") as fh:
        pickle.dump(state, fh)


def test_crafted_training_state_never_runs_its_payload(tmp_path):
    marker = tmp_path / "PWNED"
    _crafted_last_pt(tmp_path / "last.pt", marker)
    with pytest.raises(InputError, match="cannot be loaded safely"):
        load_training_state(tmp_path / "last.pt")
    assert not marker.exists()


def test_train_resume_with_a_crafted_last_pt_runs_nothing(tmp_path, capsys):
    from depthfill.cli import main

    out = tmp_path / "run"
    out.mkdir()
    marker = tmp_path / "PWNED"
    _crafted_last_pt(out / "last.pt", marker)
    rc = main(["train", "configs/train/debug.yaml", "--out", str(out), "--quiet", "--resume", "--threads", "1"])
    err = capsys.readouterr().err
    assert rc == 2 and "cannot be loaded safely" in err, err
    assert not marker.exists()


def test_real_training_state_loads_with_weights_only(tmp_path):
    """What save_training_state writes (optimizer, LambdaLR, RNG, config) is plain data."""
    m = torch.nn.Linear(3, 2)
    opt = torch.optim.RMSprop(m.parameters(), lr=0.1, momentum=0.9)
    sched = torch.optim.lr_scheduler.LambdaLR(opt, lambda s: 0.5 ** s)
    m(torch.ones(1, 3)).sum().backward()
    opt.step()
    sched.step()
    torch.save({"format": TRAIN_FORMAT, "state_dict": m.state_dict(), "optimizer": opt.state_dict(),
                "scheduler": sched.state_dict(), "step": 1, "torch_rng": torch.get_rng_state(),
                "train_config": {"name": "x", "size": (64, 48), "val": [None]}}, tmp_path / "last.pt")
    ck = load_training_state(tmp_path / "last.pt")
    opt2 = torch.optim.RMSprop(torch.nn.Linear(3, 2).parameters(), lr=0.1, momentum=0.9)
    opt2.load_state_dict(ck["optimizer"])
    assert ck["scheduler"]["last_epoch"] == 1


def test_not_a_training_state_and_mismatched_state(tmp_path):
    torch.save({"format": "other"}, tmp_path / "x.pt")
    with pytest.raises(InputError, match="not a depthfill training state"):
        load_training_state(tmp_path / "x.pt")
    (tmp_path / "trunc.pt").write_bytes(b"PK\x03\x04garbage")
    with pytest.raises(InputError, match="cannot be loaded safely"):
        load_training_state(tmp_path / "trunc.pt")


def test_killed_checkpoint_save_keeps_the_last_complete_one(tmp_path, monkeypatch):
    from depthfill.model.checkpoint import read_checkpoint, save_model
    from depthfill.model.config import ModelConfig
    from depthfill.model.nets import build_model

    cfg = ModelConfig(arch="compact", width=4, levels=2, native_width=32)
    path = save_model(tmp_path / "m.pt", build_model(cfg), cfg, meta={"step": 1})
    real_save = torch.save

    def killed(obj, f, *a, **k):  # writes half a file, then the process is interrupted
        real_save(obj, f, *a, **k)
        with open(f, "r+b") as fh:
            fh.truncate(100)
        raise KeyboardInterrupt
    monkeypatch.setattr(torch, "save", killed)
    with pytest.raises(KeyboardInterrupt):
        save_model(path, build_model(cfg), cfg, meta={"step": 2})
    monkeypatch.undo()
    assert read_checkpoint(path)["meta"]["step"] == 1
    assert [p.name for p in tmp_path.iterdir()] == ["m.pt"]


def test_csv_log_with_a_partial_last_row_resumes(tmp_path):
    path = tmp_path / "train.csv"
    path.write_text("step,loss\n10,0.5\n20,0.4\n30,0.3\n4")  # killed while appending the row of step 40
    log = _CSV(path, keep_until=20)
    log.write({"step": 30, "loss": 0.25})
    assert path.read_text().splitlines() == ["step,loss", "10,0.5", "20,0.4", "30,0.25"]
