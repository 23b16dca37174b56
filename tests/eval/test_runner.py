"""The benchmark runner: predict -> save -> score on a tiny dataset written with depthfill.data.format."""
from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest

from depthfill.cli import main
from depthfill.data.format import write_manifest, write_sample
from depthfill.errors import InputError
from depthfill.eval import runner, tables
from depthfill.types import Intrinsics

H, W = 16, 32
K = Intrinsics(30.0, 30.0, 15.5, 7.5, W, H)


def _write_dataset(root, n_val: int = 2):
    """Frames: val frame i has D* = 1 + i m (a constant plane); raw = D* with a hole of 4 * (i + 1) pixels;
    one pixel without D* per frame. A train frame is written too (it must not be evaluated)."""
    samples = []
    for i, split in enumerate(["val"] * n_val + ["train"]):
        gt = np.full((H, W), 1.0 + i, np.float32)
        gt[0, 0] = 0  # no ground truth here
        raw = gt.copy()
        raw[6:8, 10:10 + 2 * (i + 1)] = 0  # 4 (i + 1) unobserved pixels
        normals = np.zeros((H, W, 3), np.float32)
        normals[..., 2] = -1
        color = np.full((H, W, 3), 100 + 40 * i, np.uint8)
        name = f"f{i:03d}"
        write_sample(root, name, color=color, raw=raw, depth=gt, normals=normals,
                     boundary=np.zeros((H, W), np.uint8), color_ext="png")
        samples.append({"name": name, "split": split})
    write_manifest(root, kind="synth", intrinsics=K, samples=samples, color_ext="png")
    return root


@pytest.fixture
def dataset(tmp_path):
    return _write_dataset(tmp_path / "data")


def _hand_method(color, raw, intrinsics):
    """Observed pixels exact, holes 0.5 m too far (values exact in binary and at 4000 per metre)."""
    d = raw.astype(np.float32).copy()
    hole = raw == 0
    d[hole] = float(np.max(raw)) + 0.5
    return d


def test_spec_parsing_and_labels():
    s = runner.MethodSpec.parse("ours:occlusion_weighting=false")
    assert (s.base, dict(s.options), s.keep) == ("ours", {"occlusion_weighting": False}, None)
    assert s.label == "ours_occlusion_weighting-false"
    assert runner.MethodSpec.parse(s.spec) == s
    k = runner.MethodSpec.parse("smooth:keep=200:seed=3:smoothness_weight=0.01")
    assert (k.keep, k.seed, dict(k.options)) == (200, 3, {"smoothness_weight": 0.01})
    assert k.label == "smooth_smoothness_weight-0.01_keep-200_seed-3"
    assert runner.MethodSpec.parse("pde:keep=all").keep is None
    with pytest.raises(InputError, match="valid methods: ours, smooth"):
        runner.MethodSpec.parse("nope")
    with pytest.raises(InputError, match="key=value"):
        runner.MethodSpec.parse("pde:method")
    with pytest.raises(InputError, match="keep"):
        runner.MethodSpec.parse("pde:keep=0")


def test_pooled_metrics_equal_hand_computation(dataset, tmp_path):
    out = tmp_path / "bench"
    rep = runner.predict(dataset, "smooth", out, loaded=_hand_method, progress=False)
    assert (rep.predicted, rep.skipped) == (2, 0)
    s = runner.score(dataset, out, "smooth")
    # unobserved: frame 0 has 4 pixels G=1, D=1.5 (rel .5); frame 1 has 8 pixels G=2, D=2.5 (rel .25)
    u = s["pooled"]["unobserved"]
    assert u["n_pixels"] == 12
    assert u["rel"] == 0.25                  # pooled median; a mean of per-frame medians would be 0.375
    assert u["rmse_median"] == 0.5 and u["rmse"] == 0.5 and u["mae"] == 0.5
    assert math.isclose(u["rel_mean"], (4 * 0.5 + 8 * 0.25) / 12)
    # ratios 1.5 and 1.25: 1.25 is not < 1.25
    assert [u[f"delta_{t:g}"] for t in (1.05, 1.1, 1.25, 1.5625, 1.9531)] == [0, 0, 0, 100, 100]
    o = s["pooled"]["observed"]
    assert o["n_pixels"] == 2 * (H * W - 1) - 12 and o["rel"] == 0 and o["rmse"] == 0
    assert s["pooled"]["all"]["n_pixels"] == 2 * (H * W - 1)
    assert s["n_frames"] == 2 and s["seconds"]["frames_timed"] == 2 and s["seconds"]["cpu_median"] >= 0
    assert s["frames_with_pixels"] == {"all": 2, "observed": 2, "unobserved": 2}


def test_per_frame_csv_columns_and_values(dataset, tmp_path):
    out = tmp_path / "bench"
    runner.predict(dataset, "smooth", out, loaded=_hand_method, progress=False)
    runner.score(dataset, out, "smooth")
    with open(out / "smooth" / "per_frame.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert list(rows[0]) == runner.per_frame_columns()
    assert list(rows[0])[:5] == ["frame", "subset", "n_pixels", "rel", "rmse_median"]
    assert {"rmse", "mae", "rel_mean", "seconds", "delta_1.05", "delta_1.9531"} <= set(rows[0])
    assert [(r["frame"], r["subset"]) for r in rows] == [
        (f, s) for f in ("f000", "f001") for s in ("all", "observed", "unobserved")]
    un = {r["frame"]: r for r in rows if r["subset"] == "unobserved"}
    assert float(un["f000"]["rel"]) == 0.5 and float(un["f001"]["rel"]) == 0.25
    assert int(un["f000"]["n_pixels"]) == 4 and int(un["f001"]["n_pixels"]) == 8
    assert float(un["f000"]["seconds"]) >= 0


def test_predict_resumes_and_refuses_other_settings(dataset, tmp_path):
    out = tmp_path / "bench"
    calls = []

    def counting(color, raw, k):
        calls.append(1)
        return _hand_method(color, raw, k)

    runner.predict(dataset, "smooth", out, frames=1, loaded=counting, progress=False)
    assert len(calls) == 1
    rep = runner.predict(dataset, "smooth", out, loaded=counting, progress=False)   # resume: only f001 is new
    assert (rep.predicted, rep.skipped, len(calls)) == (1, 1, 2)
    rep = runner.predict(dataset, "smooth", out, loaded=counting, progress=False)
    assert (rep.predicted, rep.skipped, len(calls)) == (0, 2, 2)
    (out / "smooth" / "pred" / "f000.png").unlink()
    rep = runner.predict(dataset, "smooth", out, loaded=counting, progress=False)
    assert (rep.predicted, rep.skipped) == (1, 1)
    rep = runner.predict(dataset, "smooth", out, loaded=counting, progress=False, overwrite=True)
    assert rep.predicted == 2
    with pytest.raises(InputError, match="other settings"):
        runner.predict(dataset, "smooth", out, fmt="npy", loaded=counting, progress=False)
    (out / "smooth" / "pred" / "f001.png").unlink()
    with pytest.raises(InputError, match="1 of 2 frames have no prediction"):
        runner.score(dataset, out, "smooth")


def test_resume_and_score_refuse_a_dataset_changed_since_the_predictions(dataset, tmp_path):
    out = tmp_path / "bench"
    runner.predict(dataset, "smooth", out, frames=1, loaded=_hand_method, progress=False)
    runner.predict(dataset, "smooth", out, loaded=_hand_method, progress=False)   # same dataset: resumes
    runner.score(dataset, out, "smooth")
    raw_file = dataset / "raw" / "f001.png"
    import os

    st = raw_file.stat()
    os.utime(raw_file, ns=(st.st_atime_ns, st.st_mtime_ns + 10**9))   # the raw depth rewritten in place
    with pytest.raises(InputError, match="before it changed"):
        runner.predict(dataset, "smooth", out, loaded=_hand_method, progress=False)
    with pytest.raises(InputError, match="before it changed"):
        runner.score(dataset, out, "smooth")
    rep = runner.predict(dataset, "smooth", out, loaded=_hand_method, progress=False, overwrite=True)
    assert rep.predicted == 2
    runner.score(dataset, out, "smooth")


@pytest.mark.parametrize("fmt", ["png", "npy"])
def test_negative_predictions_score_as_missing_in_both_formats(dataset, tmp_path, fmt):
    def one_negative(color, raw, k):
        d = _hand_method(color, raw, k)
        d[7, 10] = -0.01            # an unobserved pixel (G = 1 or 2)
        return d

    out = tmp_path / fmt
    runner.predict(dataset, "smooth", out, fmt=fmt, loaded=one_negative, progress=False)
    u = runner.score(dataset, out, "smooth")["pooled"]["unobserved"]
    assert u["n_pixels"] == 12
    assert math.isclose(u["rel_mean"], (3 * 0.5 + 1.0 + 7 * 0.25 + 1.0) / 12, rel_tol=1e-6)   # 0 -> rel 1


def test_png_round_trip_is_the_originals_format(dataset, tmp_path):
    out = tmp_path / "bench"
    runner.predict(dataset, "pde", out, progress=False)
    from PIL import Image

    q = np.array(Image.open(out / "pde" / "pred" / "f000.png"))
    assert q.dtype == np.uint16 and q.shape == (H, W)
    assert abs(int(q[7, 11]) - 4000) <= 1          # a constant 1 m plane, filled by pde: 4000 units
    s = runner.score(dataset, out, "pde")
    assert s["pooled"]["unobserved"]["rmse"] < 1e-3
    assert json.loads((out / "pde" / "method.json").read_text())["depth_scale"] == 4000.0


def test_sparsify_is_deterministic_and_keeps_n():
    rng = np.random.default_rng(0)
    raw = rng.uniform(1, 2, (20, 30)).astype(np.float32)
    raw[:5] = 0
    a = runner.sparsify_raw(raw, 37, name="x", seed=0)
    assert np.count_nonzero(a) == 37 and np.all((a == 0) | (a == raw))
    np.testing.assert_array_equal(a, runner.sparsify_raw(raw, 37, name="x", seed=0))
    assert not np.array_equal(a, runner.sparsify_raw(raw, 37, name="y", seed=0))
    np.testing.assert_array_equal(runner.sparsify_raw(raw, 10 ** 6, name="x"), raw)  # more than there are: all
    np.testing.assert_array_equal(runner.sparsify_raw(raw, None, name="x"), raw)


def test_sparse_runs_score_on_sensor_subsets(dataset, tmp_path):
    out = tmp_path / "bench"
    specs = runner.expand_sparse(["pde"], runner.parse_counts("20,all"))
    assert [s.label for s in specs] == ["pde_keep-20", "pde"]
    res = runner.run_benchmark(dataset, specs, out, progress=False, plots=False, log=None)
    s20, sall = res["summaries"]["pde_keep-20"], res["summaries"]["pde"]
    assert s20["input_pixels_mean"] == 20
    # subsets come from the dataset's raw mask, not the sparsified input: same pixel counts
    for sub in ("observed", "unobserved"):
        assert s20["pooled"][sub]["n_pixels"] == sall["pooled"][sub]["n_pixels"]


def test_ours_runs_through_the_pipeline(dataset, tmp_path):
    torch = pytest.importorskip("torch")
    from depthfill.model import ModelConfig, Predictor, build_model

    torch.manual_seed(0)
    cfg = ModelConfig(native_width=32, width=4)
    predictor = Predictor(build_model(cfg), cfg, precision="fp32")
    out = tmp_path / "bench"
    for spec in ("ours", "ours:occlusion_weighting=false"):
        rep = runner.predict(dataset, spec, out, predictor=predictor, progress=False)
        assert rep.predicted == 2
        s = runner.score(dataset, out, spec)
        assert s["pooled"]["unobserved"]["n_pixels"] == 12
    assert (out / "ours_occlusion_weighting-false" / "summary.json").is_file()


def test_oracle_fills_a_plane_from_true_normals(dataset, tmp_path):
    out = tmp_path / "bench"
    runner.predict(dataset, "oracle", out, progress=False)
    s = runner.score(dataset, out, "oracle")
    assert s["pooled"]["unobserved"]["rmse"] < 1e-3      # a fronto-parallel plane, normals (0, 0, -1)
    assert runner.MethodSpec.parse("oracle:occlusion_weighting=false").label == "oracle_occlusion_weighting-false"


def test_paper_comparison_table(dataset, tmp_path):
    out = tmp_path / "bench"
    res = runner.run_benchmark(dataset, ["smooth", "pde"], out, progress=False, plots=False, log=None,
                               paper="table3")
    md = (out / "paper_table3.md").read_text()
    assert "| Smooth | paper | 0.151 | 0.187 |" in md
    assert "| TGV | depthfill | not run |" in md
    cmp = tables.paper_comparison("table3", list(res["summaries"].values()))
    assert cmp["order"]["rel"]["pairs"] == 0       # only smooth has a paper row among these two
    with open(out / "paper_table3.csv", newline="") as f:
        assert next(csv.reader(f))[:4] == ["paper_method", "source", "label", "rel"]


def test_benchmark_cli_end_to_end(dataset, tmp_path, capsys):
    out = tmp_path / "bench"
    args = ["benchmark", "--dataset", str(dataset), "--methods", "smooth,pde", "--out", str(out), "--quiet"]
    assert main(args + ["--step", "predict"]) == 0
    assert sorted(p.name for p in (out / "smooth" / "pred").iterdir()) == ["f000.png", "f001.png"]
    assert not (out / "summary.md").exists()
    assert main(args + ["--step", "score", "--panels", "1"]) == 0
    text = capsys.readouterr().out
    assert "smooth" in text and "Rel" in text
    md = (out / "summary.md").read_text()
    assert "unobserved pixels — paper protocol" in md and "later protocol" in md and "| pde |" in md
    with open(out / "summary.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert [(r["method"], r["subset"]) for r in rows][:3] == [("smooth", "all"), ("smooth", "observed"),
                                                             ("smooth", "unobserved")]
    assert (out / "panels" / "f000.png").is_file()
    runs = [json.loads(line) for line in (out / "runs.jsonl").read_text().splitlines()]
    assert [r["step"] for r in runs] == ["predict", "score"] and runs[0]["frames"] == 2


def test_benchmark_cli_plots(dataset, tmp_path):
    pytest.importorskip("matplotlib")
    out = tmp_path / "bench"
    assert main(["benchmark", "--dataset", str(dataset), "--methods", "pde", "--out", str(out), "--quiet",
                 "--sparse", "20,all"]) == 0
    assert (out / "plots" / "methods.png").is_file() and (out / "plots" / "sparse_rel.png").is_file()


def test_benchmark_cli_bad_input(dataset, tmp_path, capsys):
    out = tmp_path / "bench"
    assert main(["benchmark", "--dataset", str(dataset), "--methods", "smooth,fcnn", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "unknown method 'fcnn'" in err and "smooth, bilateral, fast_bilateral, tgv, garcia, pde" in err
    assert not out.exists()                                  # nothing ran
    assert main(["benchmark", "--dataset", str(dataset), "--split", "test", "--methods", "pde",
                 "--out", str(out)]) == 2
    assert "no frames in split 'test'" in capsys.readouterr().err
    assert main(["benchmark", "--dataset", str(tmp_path / "none"), "--methods", "pde", "--out", str(out)]) == 2
    assert "none: no such dataset folder" in capsys.readouterr().err
    (tmp_path / "empty").mkdir()
    assert main(["benchmark", "--dataset", str(tmp_path / "empty"), "--methods", "pde", "--out", str(out)]) == 2
    assert "no manifest.json" in capsys.readouterr().err
    assert main(["benchmark", "--dataset", str(dataset), "--methods", "pde", "--out", str(out),
                 "--sparse", "0"]) == 2
    # a missing network fails before any method runs
    assert main(["benchmark", "--dataset", str(dataset), "--methods", f"pde,ours:checkpoint={tmp_path}/no.pt",
                 "--out", str(out)]) == 2
    assert "no.pt does not exist" in capsys.readouterr().err
    assert not (out / "pde").exists()


def test_an_unknown_method_option_is_refused_before_anything_runs():
    from depthfill.errors import InputError
    from depthfill.eval.methods import check_available

    for spec, valid in (("smooth:foo=bar", "smoothness_weight"), ("tgv:iters=1", "n_iter"),
                        ("ours:hole_scale=1", "hole_tangent_scale"), ("oracle:checkpoint=x.pt", "border_band")):
        with pytest.raises(InputError, match=f"unknown option.*{valid}"):
            check_available(spec)
    for spec in ("smooth:smoothness_weight=0.01", "ours:hole_tangent_scale=1:keep=200", "oracle:border_band=0"):
        check_available(spec)


def test_summary_says_how_many_frames_give_a_subset_pixels(tmp_path):
    root = _write_dataset(tmp_path / "data")
    from depthfill.data.format import read_sample, write_sample

    s = read_sample(root, "f001", color_ext="png")   # frame 1 without holes: no unobserved pixel
    write_sample(root, "f001", color=s["color"], raw=s["depth"], depth=s["depth"], normals=s["normals"],
                 boundary=s["boundary"].astype(np.uint8), color_ext="png")
    out = tmp_path / "bench"
    runner.predict(root, "smooth", out, loaded=_hand_method, progress=False)
    summary = runner.score(root, out, "smooth")
    assert summary["n_frames"] == 2 and summary["frames_with_pixels"]["unobserved"] == 1
    md = tables.summary_markdown([summary])
    assert "## unobserved pixels — paper protocol (pooled medians; RMSE = root-median) (1 of 2 frames" in md
    assert "## all pixels — paper protocol (pooled medians; RMSE = root-median)\n" in md


def test_summary_tables_keep_methods_scored_earlier_on_the_same_frames(dataset, tmp_path):
    """A benchmark built over several invocations into one OUT lists every method scored on the same frames of
    the same data; a method scored on other frames is left out of the tables."""
    out = tmp_path / "bench"
    runner.run_benchmark(dataset, ["smooth", "pde"], out, progress=False, plots=False, log=None)
    notes = []
    runner.run_benchmark(dataset, ["pde"], out, step="score", progress=False, plots=False, log=notes.append)
    with open(out / "summary.csv", newline="") as f:
        labels = {r["method"] for r in csv.DictReader(f)}
    assert labels == {"smooth", "pde"} and any("also list smooth" in n for n in notes)
    runner.run_benchmark(dataset, ["pde"], out, step="score", frames=1, progress=False, plots=False, log=None)
    with open(out / "summary.csv", newline="") as f:
        assert {r["method"] for r in csv.DictReader(f)} == {"pde"}  # smooth was scored on 2 frames, not this 1


def test_api_edges_of_the_benchmark(dataset, tmp_path):
    """A comma string of methods is split (it was iterated by characters), a negative seed is refused at parse
    time, and npy predictions score whatever finite depth the predict step saved (a 0.05 mm one was refused)."""
    out = tmp_path / "bench"
    res = runner.run_benchmark(dataset, "smooth,pde", out, progress=False, plots=False, log=None)
    assert set(res["summaries"]) == {"smooth", "pde"}
    with pytest.raises(InputError, match="seed must be a whole number >= 0"):
        runner.MethodSpec.parse("pde:seed=-1")
    runner.predict(dataset, "smooth", tmp_path / "npy", fmt="npy", progress=False)
    pred = tmp_path / "npy" / "smooth" / "pred" / "f000.npy"
    d = np.load(pred)
    d[3, 3] = 5e-5  # 0.05 mm: finite, below the sensor range read_depth checks
    np.save(pred, d)
    s = runner.score(dataset, tmp_path / "npy", "smooth")
    assert s["pooled"]["all"]["n_pixels"] > 0


def _tiny_network(path, *, seed: int):
    """A tiny untrained normal/boundary network saved at ``path`` (its weights drawn with ``seed``)."""
    torch = pytest.importorskip("torch")
    from depthfill.model import ModelConfig, build_model, save_model

    cfg = ModelConfig(native_width=32, width=4)
    torch.manual_seed(seed)
    save_model(path, build_model(cfg), cfg)
    return path


def test_a_resume_with_another_network_behind_the_same_spec_is_refused(dataset, tmp_path):
    """method.json keeps the sha256 of the checkpoint a network method loads: the same spec over a retrained file
    (a new bundled model, a checkpoint rewritten in place) does not keep the old network's predictions."""
    ckpt = _tiny_network(tmp_path / "net.pt", seed=0)
    out = tmp_path / "bench"
    spec = f"ours:checkpoint={ckpt}"
    runner.predict(dataset, spec, out, progress=False)
    runner.predict(dataset, spec, out, progress=False)  # the same file: resumed
    _tiny_network(ckpt, seed=1)                         # retrained in place
    with pytest.raises(InputError, match="network_sha256"):
        runner.predict(dataset, spec, out, progress=False)
    assert runner.predict(dataset, spec, out, progress=False, overwrite=True).predicted == 2


def test_overwrite_leaves_no_frame_of_the_earlier_run(dataset, tmp_path):
    """predict(overwrite=True) on fewer frames removed nothing: a later resume took the earlier run's other frames
    as done, made with the other method (or on the data before) behind the same label."""
    out = tmp_path / "bench"
    runner.predict(dataset, "smooth:name=m", out, loaded=_hand_method, progress=False)

    def exact(color, raw, k):
        return np.where(raw > 0, raw, 7.0).astype(np.float32)

    runner.predict(dataset, "pde:name=m", out, frames=1, loaded=exact, progress=False, overwrite=True)
    assert sorted(p.name for p in (out / "m" / "pred").iterdir()) == ["f000.png"]
    rep = runner.predict(dataset, "pde:name=m", out, loaded=exact, progress=False)
    assert (rep.predicted, rep.skipped) == (1, 1)  # f001 predicted again, by this method
    s = runner.score(dataset, out, "pde:name=m")
    assert s["pooled"]["unobserved"]["rmse"] > 4.9  # 7 m in every hole, no 0.5 m error of the earlier method


def _own_predictions(dataset, folder, *, unit=1.0, fmt="npy", nan=False):
    """The hand method's predictions of the val frames, saved as a researcher's own files."""
    from depthfill.data.format import read_sample

    folder.mkdir(parents=True)
    for name in ("f000", "f001"):
        d = _hand_method(None, read_sample(dataset, name, color_ext="png")["depth_raw"], K) * unit
        if nan:
            d[0, 1] = np.nan
        if fmt == "npy":
            np.save(folder / f"{name}.npy", d)
        else:
            import cv2

            cv2.imwrite(str(folder / f"{name}.png"), np.round(d).astype(np.uint16))
    return folder


def test_files_scores_predictions_made_elsewhere_as_the_benchmarks_own(dataset, tmp_path):
    """files:dir=PATH reads one file per frame: float metres in .npy, integer PNGs at scale= units per metre;
    the same numbers as the method run by the benchmark; files are read again on every run, never timed."""
    out = tmp_path / "bench"
    mine = _own_predictions(dataset, tmp_path / "mine")
    s = runner.run_benchmark(dataset, [f"files:dir={mine}:name=mine"], out, progress=False, plots=False,
                             log=None)["summaries"]["mine"]
    u = s["pooled"]["unobserved"]
    assert (u["n_pixels"], u["rel"], u["rmse"]) == (12, 0.25, 0.5)
    assert s["seconds"]["frames_timed"] == 0
    mm = _own_predictions(dataset, tmp_path / "mm", unit=1000.0, fmt="png")
    s = runner.run_benchmark(dataset, [f"files:dir={mm}:scale=1000:name=mm"], out, progress=False, plots=False,
                             log=None)["summaries"]["mm"]
    assert s["pooled"]["unobserved"]["rel"] == 0.25
    np.save(mine / "f000.npy", np.load(mine / "f000.npy") + 0.05)  # edited: read again
    s = runner.run_benchmark(dataset, [f"files:dir={mine}:name=mine"], out, progress=False, plots=False,
                             log=None)["summaries"]["mine"]
    assert s["pooled"]["observed"]["rel"] > 0.02  # frame 0 (1 m) now 5% off where it was exact


@pytest.mark.parametrize("case, match", [
    ("mm_npy", r"1000x the sensor's depth.*look like millimetres"),
    ("mm_png_default_scale", r"0\.25x the sensor's depth.*scale=1000 would fit"),
    ("tum_png_default_scale", r"1\.25x the sensor's depth.*scale=5000 would fit"),
    ("nan", "1 non-finite values"),
    ("missing", "no prediction for frame f001"),
    ("two_files", "has 2 prediction files"),
    ("wrong_size", "the frame 32x16"),
])
def test_files_refuses_predictions_it_cannot_score_as_they_are(dataset, tmp_path, case, match):
    folder = tmp_path / "mine"
    if case == "mm_npy":
        _own_predictions(dataset, folder, unit=1000.0)
    elif case == "mm_png_default_scale":
        _own_predictions(dataset, folder, unit=1000.0, fmt="png")
    elif case == "tum_png_default_scale":
        _own_predictions(dataset, folder, unit=5000.0, fmt="png")
    elif case == "nan":
        _own_predictions(dataset, folder, nan=True)
    else:
        _own_predictions(dataset, folder)
        if case == "missing":
            (folder / "f001.npy").unlink()
        elif case == "two_files":
            (folder / "f000.png").write_bytes(b"")
        else:
            np.save(folder / "f000.npy", np.ones((H, W + 1), np.float32))
    with pytest.raises(InputError, match=match):
        runner.run_benchmark(dataset, [f"files:dir={folder}"], tmp_path / "bench", progress=False, plots=False,
                             log=None)


def test_files_spec_checks(tmp_path):
    with pytest.raises(InputError, match="files:dir=PATH"):
        runner.MethodSpec.parse("files")
    with pytest.raises(InputError, match="does not exist"):
        runner.check_available(f"files:dir={tmp_path / 'nope'}")
    with pytest.raises(InputError, match="unknown option"):
        runner.check_available(f"files:dir={tmp_path}:scael=1000")
    with pytest.raises(InputError, match="scale must be"):
        runner.check_available(f"files:dir={tmp_path}:scale=-1")


def test_score_names_a_broken_prediction_and_leaves_no_stale_summary(dataset, tmp_path):
    out = tmp_path / "bench"
    runner.predict(dataset, "smooth", out, fmt="npy", loaded=_hand_method, progress=False)
    runner.score(dataset, out, "smooth")
    pred = out / "smooth" / "pred" / "f001.npy"
    pred.write_bytes(b"")
    with pytest.raises(InputError, match="f001.npy: not a readable .npy"):
        runner.score(dataset, out, "smooth")
    assert not (out / "smooth" / "summary.json").exists()
    np.save(pred, np.ones((H + 1, W), np.float32))
    with pytest.raises(InputError, match=r"f001.npy: the prediction is 32x17, frame f001 32x16"):
        runner.score(dataset, out, "smooth")
    d = np.ones((H, W), np.float32)
    d[1, 1] = np.inf
    np.save(pred, d)
    with pytest.raises(InputError, match="1 non-finite values"):
        runner.score(dataset, out, "smooth")


def _one_frame_dataset(root, *, hole: bool):
    """One val frame f000: D* = 1 m everywhere, raw = D* (with a 2x2 hole when ``hole``)."""
    gt = np.full((H, W), 1.0, np.float32)
    raw = gt.copy()
    if hole:
        raw[2:4, 2:4] = 0
    normals = np.zeros((H, W, 3), np.float32)
    normals[..., 2] = -1
    write_sample(root, "f000", color=np.zeros((H, W, 3), np.uint8), raw=raw, depth=gt, normals=normals,
                 boundary=np.zeros((H, W), np.uint8), color_ext="png")
    write_manifest(root, kind="synth", intrinsics=K, samples=[{"name": "f000", "split": "val"}], color_ext="png")
    return root


def test_summary_json_is_json_and_reads_back_nan(tmp_path):
    """A subset without pixels (a frame without holes) is null in summary.json, NaN again when read."""
    root = _one_frame_dataset(tmp_path / "data", hole=False)
    out = tmp_path / "bench"
    runner.predict(root, "smooth", out, loaded=_hand_method, progress=False)
    runner.score(root, out, "smooth")
    text = (out / "smooth" / "summary.json").read_text()
    assert "NaN" not in text and json.loads(text)["pooled"]["unobserved"]["rel"] is None
    assert math.isnan(runner.load_summary(out, "smooth")["pooled"]["unobserved"]["rel"])


def test_paper_table_and_plots_keep_methods_scored_earlier(dataset, tmp_path):
    out = tmp_path / "bench"
    runner.run_benchmark(dataset, ["smooth", "pde"], out, progress=False, plots=False, log=None, paper="table3")
    runner.run_benchmark(dataset, ["tgv"], out, progress=False, plots=False, log=None, paper="table3")
    rows = {line.split("|")[1].strip(): line for line in (out / "paper_table3.md").read_text().splitlines()
            if line.startswith("| Smooth") or line.startswith("| TGV")}
    assert "not run" not in rows["Smooth"] and "not run" not in rows["TGV"]


def test_run_benchmark_argument_checks(dataset, tmp_path):
    notes = []
    with pytest.raises(InputError, match="panels must be"):
        runner.run_benchmark(dataset, ["smooth"], tmp_path / "b", panels=-1, log=None)
    with pytest.raises(InputError, match="inside the dataset"):
        runner.run_benchmark(dataset, ["smooth"], dataset / "bench", progress=False, plots=False, log=None)
    with pytest.raises(InputError, match="no benchmark folder to score"):
        runner.run_benchmark(dataset, ["smooth"], tmp_path / "new", step="score", log=None)
    assert not (tmp_path / "new").exists()
    runner.run_benchmark(dataset, ["smooth"], tmp_path / "b", frames=50, progress=False, plots=False,
                         log=notes.append)
    assert any("has 2 frames: all of them are evaluated, not 50" in n for n in notes)


def test_a_ratio_exactly_at_a_delta_threshold_fails_it_as_in_evalDepth(tmp_path):
    """Depths are read in float64 (Matlab's double(png) / 4000): a prediction of 4200 against a truth of 4000
    units is exactly 1.05, not < 1.05 (read in float32, 1.05 became 1.0499999 and passed)."""
    root = _one_frame_dataset(tmp_path / "data", hole=True)
    out = tmp_path / "bench"
    runner.predict(root, "smooth", out, loaded=lambda c, r, k: np.where(r > 0, r, 1.05).astype(np.float32),
                   progress=False)
    u = runner.score(root, out, "smooth")["pooled"]["unobserved"]
    assert u["n_pixels"] == 4 and u["delta_1.05"] == 0 and u["delta_1.1"] == 100


def test_a_method_refused_at_its_first_frame_leaves_no_folder(dataset, tmp_path):
    """smooth:smoothness_weight=-1 is refused by the method at the first frame: its folder (method.json, an empty
    pred/) stayed behind."""
    out = tmp_path / "bench"
    with pytest.raises(InputError, match="smoothness_weight"):
        runner.run_benchmark(dataset, ["smooth:smoothness_weight=-1"], out, progress=False, plots=False, log=None)
    assert not (out / "smooth_smoothness_weight--1").exists()


def test_scores_against_a_truth_edited_since_are_left_out_of_the_tables(dataset, tmp_path):
    import os

    out = tmp_path / "bench"
    runner.run_benchmark(dataset, ["smooth"], out, progress=False, plots=False, log=None)
    gt = dataset / "depth" / "f000.png"
    st = gt.stat()
    os.utime(gt, ns=(st.st_atime_ns, st.st_mtime_ns + 10 ** 9))  # D* rebuilt in place
    runner.run_benchmark(dataset, ["pde"], out, progress=False, plots=False, log=None)
    with open(out / "summary.csv", newline="") as f:
        assert {r["method"] for r in csv.DictReader(f)} == {"pde"}  # smooth was scored against the old D*


def test_files_spec_keeps_paths_as_text_and_refuses_keep():
    assert dict(runner.MethodSpec.parse("files:dir=001").options)["dir"] == "001"  # not the number 1
    with pytest.raises(InputError, match="keep= feeds a method N raw pixels"):
        runner.MethodSpec.parse("files:dir=x:keep=200")


def test_files_refuses_a_folder_inside_its_own_benchmark_folder(dataset, tmp_path):
    """files:dir=OUT/LABEL/pred (re-scoring the benchmark's own PNGs under the same row, with --overwrite) deleted the
    folder it was about to read."""
    out = tmp_path / "bench"
    runner.run_benchmark(dataset, ["smooth:name=again"], out, progress=False, plots=False, log=None)
    with pytest.raises(InputError, match="inside its own benchmark folder"):
        runner.run_benchmark(dataset, [f"files:dir={out / 'again' / 'pred'}:name=again"], out, overwrite=True,
                             progress=False, plots=False, log=None)
    assert len(list((out / "again" / "pred").iterdir())) == 2


def test_ours_takes_its_network_as_complete_does(dataset, tmp_path):
    """ours:checkpoint= took only a file path: a bundled network's name ("fast", as complete --model takes it) was
    "does not exist", and so was a folder; model= (complete()'s name) was an unknown option."""
    runner.check_available("ours:checkpoint=fast")
    runner.check_available("ours:model=fast")
    with pytest.raises(InputError, match="is a folder, not a checkpoint file"):
        runner.check_available(f"ours:checkpoint={tmp_path}")
    with pytest.raises(InputError, match="does not exist"):
        runner.check_available(f"ours:checkpoint={tmp_path / 'nope.pt'}")
    with pytest.raises(InputError, match="name the same thing"):
        runner.check_available("ours:checkpoint=fast:model=compact")


def test_scores_of_a_network_retrained_in_place_are_left_out_of_the_tables(dataset, tmp_path):
    """After `train --resume` rewrote model.pt, the old network's row stayed in summary.md under the same name."""
    ckpt = _tiny_network(tmp_path / "net.pt", seed=0)
    out = tmp_path / "bench"
    runner.run_benchmark(dataset, [f"ours:checkpoint={ckpt}:name=mine", "smooth"], out, progress=False, plots=False,
                         log=None)
    _tiny_network(ckpt, seed=1)  # retrained in place
    notes = []
    runner.run_benchmark(dataset, ["pde"], out, progress=False, plots=False, log=notes.append)
    with open(out / "summary.csv", newline="") as f:
        assert {r["method"] for r in csv.DictReader(f)} == {"pde", "smooth"}
    assert any("mine, whose network file changed" in n for n in notes)
