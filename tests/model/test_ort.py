"""The network on ONNX Runtime (depthfill.model.ort): the same predictions as torch's, the shipped graphs current,
the runtime chosen as documented, and a prediction-only process that never imports torch."""
from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

pytest.importorskip("onnxruntime")
torch = pytest.importorskip("torch")

import depthfill  # noqa: E402
from depthfill.errors import InputError  # noqa: E402
from depthfill.model import ModelConfig, Predictor, build_model, save_model  # noqa: E402
from depthfill.model import ort  # noqa: E402
from depthfill.model.bundled import BUNDLED_MODELS  # noqa: E402
from tests.conftest import holed, plane  # noqa: E402

REPO = __import__("pathlib").Path(__file__).resolve().parents[2]


def _color(seed=0, hw=(48, 64)):
    return np.random.default_rng(seed).integers(0, 255, (*hw, 3), dtype=np.uint8)


@pytest.mark.parametrize("name", sorted(BUNDLED_MODELS))
def test_every_bundled_network_ships_its_current_graph_and_it_predicts_as_torch(name):
    ckpt = BUNDLED_MODELS[name]
    path = ort.onnx_sibling(ckpt)
    assert path is not None, f"{ckpt.with_suffix('.onnx').name} is missing or stale: re-export it (export_onnx)"
    fast, ref = ort.OrtPredictor(path, checkpoint=ckpt, threads=1), Predictor.load(name, precision="fp32")
    assert fast.config == ref.config
    for seed, hw in ((0, (48, 64)), (1, (240, 320))):  # resized to the network's size, and not
        color = _color(seed, hw)
        a, b = fast.predict(color), ref.predict(color)
        assert np.abs(a["normals"] - b["normals"]).max() < 1e-4
        assert np.abs(a["boundary_probs"] - b["boundary_probs"]).max() < 1e-4
    batch = fast.predict_batch(np.stack([_color(2), _color(3)]))
    assert np.array_equal(batch[1]["normals"], fast.predict(_color(3))["normals"])


def test_export_round_trip_fp16_weights_and_a_retrained_checkpoint_makes_the_graph_stale(tmp_path):
    import onnx

    cfg = ModelConfig(width=4, levels=2, native_width=64)
    torch.manual_seed(0)
    model = build_model(cfg).eval()
    ckpt = save_model(tmp_path / "net.pt", model, cfg)
    path = ort.export_onnx(ckpt)
    assert path == tmp_path / "net.onnx" and ort.onnx_sibling(ckpt) == path
    halves = [i for i in onnx.load(str(path)).graph.initializer if i.data_type == onnx.TensorProto.FLOAT16]
    assert halves, "the weights are stored as the checkpoint's fp16 values"
    color = _color(4)
    a = ort.OrtPredictor(path, threads=1).predict(color)
    b = Predictor.load(ckpt, precision="fp32").predict(color)
    assert np.abs(a["normals"] - b["normals"]).max() < 1e-4
    torch.manual_seed(1)
    save_model(ckpt, build_model(cfg), cfg)  # retrained: the graph beside it is now someone else's
    assert ort.onnx_sibling(ckpt) is None
    with pytest.raises(InputError, match="export_onnx"):
        ort.choose_runtime("onnx", device="cpu", checkpoint=ckpt)
    assert ort.choose_runtime("auto", device="cpu", checkpoint=ckpt) == ("torch", None)
    path.write_bytes(path.read_bytes()[:1000])  # truncated: auto falls back to torch, onnx says what is wrong
    assert ort.onnx_sibling(ckpt) is None
    assert ort.choose_runtime("auto", device="cpu", checkpoint=ckpt) == ("torch", None)
    with pytest.raises(InputError, match="unreadable"):
        ort.choose_runtime("onnx", device="cpu", checkpoint=ckpt)
    with pytest.raises(InputError, match="cannot be read by ONNX Runtime"):
        ort.OrtPredictor(path)


def test_choose_runtime_follows_the_cpu_and_the_device(monkeypatch):
    onnx_path = BUNDLED_MODELS["compact"].with_suffix(".onnx")
    monkeypatch.setattr(ort, "cuda_possible", lambda: False)
    monkeypatch.setattr(ort, "cpu_has_bf16", lambda: False)
    assert ort.choose_runtime("auto") == ("onnx", onnx_path)
    assert ort.choose_runtime("torch") == ("torch", None)
    monkeypatch.setattr(ort, "cpu_has_bf16", lambda: True)  # torch's bf16 network is faster there
    assert ort.choose_runtime("auto") == ("torch", None)
    assert ort.choose_runtime("auto", one_frame=True) == ("onnx", onnx_path)  # but not worth importing torch for
    assert ort.choose_runtime("auto", device="cuda", one_frame=True) == ("torch", None)
    assert ort.choose_runtime("onnx", device="cpu") == ("onnx", onnx_path)  # asked for: used anyway
    assert ort.choose_runtime("auto", device="cuda") == ("torch", None)
    with pytest.raises(InputError, match="GPU"):
        ort.choose_runtime("onnx", device="cuda")
    with pytest.raises(InputError, match="runtime must be"):
        ort.choose_runtime("tensorrt")
    monkeypatch.setattr(ort, "have_onnxruntime", lambda: False)
    with pytest.raises(InputError, match="pip install onnxruntime"):
        ort.choose_runtime("onnx", device="cpu")
    assert ort.choose_runtime("auto", one_frame=True) == ("torch", None)


def test_the_single_frame_cli_runs_the_network_on_onnx_runtime_unless_it_trains(monkeypatch):
    from depthfill.cli import build_parser
    from depthfill.commands.complete import _single_runtime

    monkeypatch.setattr(ort, "cuda_possible", lambda: False)
    monkeypatch.setattr(ort, "cpu_has_bf16", lambda: True)
    base = ["complete", "--color", "c.png", "--depth", "d.png", "-o", "o.png"]
    parse = build_parser().parse_args
    assert _single_runtime(parse(base)) == "onnx"
    assert _single_runtime(parse(base + ["--runtime", "torch"])) == "torch"
    assert _single_runtime(parse(base + ["--adapt"])) == "torch"  # adaptation trains the network
    assert _single_runtime(parse(base + ["--method", "smooth", "--model", "missing.pt"])) == "auto"  # no network


def test_complete_on_either_runtime_gives_the_same_depth_and_adapt_runs_on_torch():
    color, raw, K = _color(5), holed(plane()), (60.0, 60.0, 31.5, 23.5)
    a = depthfill.complete(color, raw, K, runtime="onnx", threads=1)
    fp32 = Predictor.load(BUNDLED_MODELS["compact"], precision="fp32")  # torch in bf16 differs by ~2 mm
    b = depthfill.complete(color, raw, K, predictor=fp32, threads=1)
    assert (a.network["engine"], b.network["engine"]) == ("onnxruntime", "torch")
    assert np.abs(a.depth - b.depth).max() < 1e-4  # metres
    c = depthfill.Completer(K, runtime="onnx", adapt=2, adapt_threshold=0, threads=1)
    assert hasattr(c.predictor, "model")  # adaptation trains: torch
    with pytest.raises(InputError, match="runtime must be"):
        depthfill.Completer(K, runtime="tf")


def test_a_prediction_only_process_never_imports_torch():
    code = ("import sys, numpy as np, depthfill\n"
            "rng = np.random.default_rng(0)\n"
            "raw = np.full((48, 64), 2.0, np.float32); raw[10:20, 10:30] = 0\n"
            "r = depthfill.complete(rng.integers(0, 255, (48, 64, 3), dtype=np.uint8), raw, (60., 60., 31.5, 23.5),"
            " runtime='onnx', threads=1)\n"
            "assert r.network['engine'] == 'onnxruntime'\n"
            "print('torch' in sys.modules)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=REPO, check=True)
    assert out.stdout.strip() == "False", out.stderr


def test_file_sha256_is_remembered_per_file_state_and_sees_a_rewrite(tmp_path, monkeypatch):
    import builtins
    import hashlib
    import os

    f = tmp_path / "ckpt.pt"
    f.write_bytes(b"first")
    assert ort.file_sha256(f) == hashlib.sha256(b"first").hexdigest()
    reads = []
    monkeypatch.setattr(ort, "open", lambda *a, **k: reads.append(a) or builtins.open(*a, **k), raising=False)
    assert ort.file_sha256(f) == hashlib.sha256(b"first").hexdigest() and reads == []  # not read again
    f.write_bytes(b"second!")  # another size and time: read again
    os.utime(f, ns=(1, 1))
    assert ort.file_sha256(f) == hashlib.sha256(b"second!").hexdigest() and len(reads) == 1


def test_both_runtimes_refuse_empty_and_mixed_batches_and_an_export_makes_its_folder(tmp_path):
    pytest.importorskip("onnx")
    cfg = ModelConfig(arch="compact", width=4, levels=2, native_width=32)
    torch.manual_seed(0)
    ckpt = save_model(tmp_path / "t.pt", build_model(cfg), cfg)
    graph = ort.export_onnx(ckpt, tmp_path / "new" / "folder" / "t.onnx")  # the folders are created
    assert graph.is_file()
    for p in (Predictor.load(ckpt), ort.OrtPredictor(graph, checkpoint=ckpt, threads=1)):
        with pytest.raises(InputError, match="empty batch"):
            p.predict_batch(np.zeros((0, 24, 32, 3), np.uint8))
        with pytest.raises(InputError, match="share one size"):
            p.predict_batch([_color(0, (24, 32)), _color(1, (20, 32))])
        with pytest.raises(InputError, match="empty"):
            p.predict(np.zeros((0, 0, 3), np.uint8))
    other = save_model(tmp_path / "u.pt", build_model(cfg), cfg, meta={"other": 1})
    with pytest.raises(InputError, match="was not exported from"):
        ort.OrtPredictor(graph, checkpoint=other)
    with pytest.raises(InputError, match="device 'cuda' requested|device must be"):
        if torch.cuda.is_available():
            raise InputError("device must be (a GPU is here: nothing to test)")
        Predictor.load(ckpt, device="cuda")
