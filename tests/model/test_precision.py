"""precision="bf16" where the device cannot run it: a one-line InputError naming the fix (Predictor, training),
"auto" falls back to fp32. bf16_supported is patched, so this runs the same on every CPU."""
from __future__ import annotations

import pytest

torch = pytest.importorskip("torch")

from depthfill.errors import InputError  # noqa: E402
from depthfill.model import ModelConfig, Predictor, build_model, predictor  # noqa: E402


@pytest.fixture
def no_bf16(monkeypatch):
    from depthfill.model import device

    for module in (predictor, device):  # the Predictor's choice and cpu_summary's report
        monkeypatch.setattr(module, "bf16_supported", lambda device="cpu": False)


@pytest.fixture
def with_bf16(monkeypatch):
    monkeypatch.setattr(predictor, "bf16_supported", lambda device="cpu": True)


def _tiny():
    cfg = ModelConfig(native_width=32)
    return build_model(cfg), cfg


def test_explicit_bf16_without_support_is_an_input_error(no_bf16):
    model, cfg = _tiny()
    with pytest.raises(InputError, match="precision 'bf16' is not available.*AVX-512.*'auto'.*'fp32'"):
        Predictor(model, cfg, precision="bf16")
    assert Predictor(model, cfg, precision="auto").precision == "fp32"
    assert Predictor(model, cfg, precision="fp32").precision == "fp32"


def test_auto_is_bf16_where_supported(with_bf16):
    model, cfg = _tiny()
    assert Predictor(model, cfg, precision="auto").precision == "bf16"
    assert Predictor(model, cfg, precision="fp32").precision == "fp32"


def test_unknown_precision_is_an_input_error():
    model, cfg = _tiny()
    with pytest.raises(InputError, match="precision must be"):
        Predictor(model, cfg, precision="fp16")


def test_training_with_bf16_without_support_stops_before_training(no_bf16, tmp_path, capsys):
    from depthfill.cli import main

    from tests.conftest import REPO

    cfg = tmp_path / "bf16.yaml"  # the debug config, explicitly in bf16
    cfg.write_text(f"base: {REPO / 'configs' / 'train' / 'debug.yaml'}\nname: bf16\ntrain: {{precision: bf16}}\n")
    assert main(["train", str(cfg), "--out", str(tmp_path / "run"), "--iterations", "2", "--quiet"]) == 2
    assert "precision 'bf16' is not available" in capsys.readouterr().err
    assert not (tmp_path / "run" / "model.pt").exists()


def test_cpu_summary_says_what_auto_runs_in(no_bf16):
    from depthfill.model.device import cpu_summary

    s = cpu_summary()
    assert set(s) == {"cpu", "cores", "capability", "bf16", "precision"}
    assert isinstance(s["cpu"], str) and s["cpu"] and s["cores"] >= 1
    assert s["bf16"] is False and s["precision"] == "fp32"  # patched: a CPU without bf16


def test_cpu_summary_with_bf16(with_bf16):
    from depthfill.model.device import cpu_summary

    assert cpu_summary()["precision"] == "bf16"
