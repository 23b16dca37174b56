"""Network methods of the benchmark (net:, fcn), the depth-estimation setting and the normal metrics.

The networks are real checkpoints whose heads are made constant (last conv weights 0, bias = the wanted
value), so every prediction, and therefore every score, is known exactly."""
from __future__ import annotations

import csv
import json

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from depthfill.baselines import fill_smooth  # noqa: E402
from depthfill.cli import main  # noqa: E402
from depthfill.errors import InputError  # noqa: E402
from depthfill.eval import networks, runner, tables  # noqa: E402
from depthfill.model import ModelConfig, build_model, save_model  # noqa: E402
from depthfill.solve import OFFSETS8  # noqa: E402
from depthfill.types import Intrinsics  # noqa: E402

from .test_runner import H, W, _write_dataset  # noqa: E402


@pytest.fixture
def dataset(tmp_path):
    return _write_dataset(tmp_path / "data")


def constant_net(path, *, inputs="color", heads=None):
    """A checkpoint whose heads output constants: heads = {name: per-channel values}."""
    heads = heads or {"normals": (0.0, 0.0, -1.0)}
    cfg = ModelConfig(inputs=inputs, outputs=tuple(heads), width=4, native_width=32)
    torch.manual_seed(0)
    model = build_model(cfg)
    with torch.no_grad():
        for name, values in heads.items():
            last = model.heads[name][-1]
            last.weight.zero_()
            last.bias.copy_(torch.tensor(values, dtype=torch.float32))
    return save_model(path, model, cfg)


def test_representation_follows_the_heads():
    r = networks.resolve_representation
    assert r(("normals", "boundaries")) == "N"
    assert r(("derivatives",)) == "DD"
    assert r(("normals", "derivatives", "boundaries")) == "N+DD"
    assert r(("depth",)) == "D"
    assert r(("normals", "derivatives"), "DD") == "DD"
    with pytest.raises(InputError, match="needs the head"):
        r(("normals",), "D")
    with pytest.raises(InputError, match="cannot complete depth"):
        r(("boundaries",))


def test_net_spec_needs_a_checkpoint_and_names_label():
    with pytest.raises(InputError, match="net:ckpt=PATH"):
        runner.MethodSpec.parse("net")
    s = runner.MethodSpec.parse("net:ckpt=runs/x/model.pt:occlusion_weighting=false:name=N_noB")
    assert s.label == "N_noB" and runner.MethodSpec.parse(s.spec) == s
    assert dict(s.options) == {"ckpt": "runs/x/model.pt", "occlusion_weighting": False}
    e = runner.MethodSpec.parse("ours:estimation=true:seed=4")
    assert (e.estimation, e.seed, e.label) == (True, 4, "ours_estimation_seed-4")
    assert runner.MethodSpec.parse(e.spec) == e
    # records of specs without the new keys are unchanged (old benchmark folders resume)
    assert set(runner.MethodSpec.parse("smooth").to_dict()) == {"spec", "label", "base", "options", "keep", "seed"}
    with pytest.raises(InputError, match="estimation must be"):
        runner.MethodSpec.parse("ours:estimation=3")


def test_net_with_a_normal_head_fills_the_plane_and_scores_normals(dataset, tmp_path):
    ckpt = constant_net(tmp_path / "n.pt", heads={"normals": (0.0, 0.0, -1.0)})
    out = tmp_path / "bench"
    spec = f"net:ckpt={ckpt}:name=N"
    res = runner.run_benchmark(dataset, [spec], out, progress=False, plots=False, log=None)
    s = res["summaries"]["N"]
    assert s["pooled"]["unobserved"]["n_pixels"] == 12
    assert s["pooled"]["unobserved"]["rmse"] < 1e-3           # fronto-parallel planes from normals (0, 0, -1)
    assert sorted(p.name for p in (out / "N" / "normals").iterdir()) == ["f000.png", "f001.png"]
    n = s["normals"]
    assert n["all"]["n_pixels"] == 2 * (H * W - 1)             # every pixel with D* (one per frame has none)
    assert n["unobserved"]["n_pixels"] == 12
    assert n["all"]["mean_deg"] < 0.01 and n["all"]["within_11.25"] == 100.0   # 16-bit PNG rounding only
    with open(out / "N" / "normals_per_frame.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert [(r["frame"], r["subset"]) for r in rows][:3] == [("f000", "all"), ("f000", "observed"),
                                                             ("f000", "unobserved")]
    assert int(rows[2]["n_pixels"]) == 4
    md = (out / "summary.md").read_text()
    assert "## Surface normals" in md and "| N | unobserved |" in md
    with open(out / "summary.csv", newline="") as f:
        row = next(csv.DictReader(f))
    assert float(row["normal_within_30"]) == 100.0 and int(row["normal_n_pixels"]) == 2 * (H * W - 1)


def test_normal_metrics_are_exact_for_a_known_tilt(dataset, tmp_path):
    # normals (0, 1, -1) / sqrt 2 (exact in fp16 / bf16): every pixel 45 degrees off the dataset's (0, 0, -1)
    ckpt = constant_net(tmp_path / "t.pt", heads={"normals": (0.0, 1.0, -1.0)})
    out = tmp_path / "bench"
    runner.predict(dataset, f"net:ckpt={ckpt}:name=T", out, progress=False)
    n = runner.score(dataset, out, f"net:ckpt={ckpt}:name=T")["normals"]["all"]
    assert abs(n["mean_deg"] - 45.0) < 0.01 and abs(n["median_deg"] - 45.0) < 0.01   # 16-bit PNG rounding
    assert (n["within_11.25"], n["within_22.5"], n["within_30"]) == (0.0, 0.0, 0.0)


def test_fcn_uses_the_depth_head_directly(dataset, tmp_path):
    ckpt = constant_net(tmp_path / "fcn.pt", inputs="depth", heads={"depth": (2.0,)})
    out = tmp_path / "bench"
    spec = f"fcn:ckpt={ckpt}"
    runner.check_available(spec)
    runner.predict(dataset, spec, out, progress=False)
    s = runner.score(dataset, out, spec)
    assert not (runner.method_dir(out, spec) / "normals").exists()
    # D = 2 m everywhere; unobserved: 4 pixels of G = 1 (rel 1) and 8 of G = 2 (rel 0)
    u = s["pooled"]["unobserved"]
    assert u["n_pixels"] == 12 and u["rel"] == 0.0 and u["mae"] == 4 / 12
    with open(runner.method_dir(out, spec) / "per_frame.csv", newline="") as f:
        rows = {(r["frame"], r["subset"]): r for r in csv.DictReader(f)}
    assert float(rows[("f000", "unobserved")]["rel"]) == 1.0 and float(rows[("f001", "all")]["rel"]) == 0.0


def test_fcn_missing_or_wrong_network_is_a_clear_error(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)        # nothing under the current directory: the default is the bundled FCN
    runner.check_available("fcn")
    from depthfill.eval.methods import _network_checkpoint
    from depthfill.pipeline import FCN_CHECKPOINT

    assert _network_checkpoint(runner.MethodSpec.parse("fcn")) == FCN_CHECKPOINT   # what complete --method fcn uses
    with pytest.raises(InputError, match="depthfill train configs/train/ablation/fcn_depth.yaml"):
        runner.check_available(f"fcn:ckpt={tmp_path}/none.pt")
    ckpt = constant_net(tmp_path / "n.pt")               # color -> normals: not an FCN depth->depth net
    with pytest.raises(InputError, match="must read depth input"):
        runner.check_available(f"fcn:ckpt={ckpt}")
    with pytest.raises(InputError, match="representation D needs the head"):
        runner.check_available(f"net:ckpt={ckpt}:representation=D")
    with pytest.raises(InputError, match="does not exist"):
        runner.check_available(f"net:ckpt={tmp_path}/none.pt")
    assert "fcn" in runner.method_names() and "net" in runner.method_names()


def _quadratic_scene(n=12):
    """D = 1 + 0.01 u^2 on an n x n grid with an interior hole, and its exact derivatives g_k."""
    u = np.arange(n, dtype=np.float64)
    D = np.tile(1.0 + 0.01 * u ** 2, (n, 1))
    raw = D.astype(np.float32).copy()
    raw[3:9, 3:9] = 0
    g = np.full((n, n, 8), np.nan)
    for k, (dv, du) in enumerate(OFFSETS8):
        ps = (slice(max(0, -dv), n - max(0, dv)), slice(max(0, -du), n - max(0, du)))
        qs = (slice(max(0, dv), n + min(0, dv)), slice(max(0, du), n + min(0, du)))
        g[ps + (k,)] = D[ps] - D[qs]
    return D, raw, g


class _FakePredictor:
    """Fixed head outputs, with the config of a real network (the methods read heads from it)."""

    def __init__(self, outputs: dict):
        names = [k if k != "boundary_probs" else "boundaries" for k in outputs]
        self.config = ModelConfig(outputs=tuple(names), width=4, native_width=16)
        self.outputs = outputs

    def predict(self, color, depth=None):
        return dict(self.outputs)


def test_dd_solve_recovers_a_quadratic_and_boundaries_drop_derivatives():
    D, raw, g = _quadratic_scene()
    n = D.shape[0]
    K = Intrinsics(10.0, 10.0, n / 2, n / 2, n, n)
    color = np.zeros((n, n, 3), np.uint8)
    method = networks.NetworkMethod(_FakePredictor({"derivatives": g.astype(np.float32)}))
    assert method.representation == "DD"
    out = method(color, raw, K)
    assert out.normals is None
    np.testing.assert_allclose(out.depth, D, atol=1e-4)     # exact derivatives: the quadratic, not a Laplace fill
    assert np.abs(fill_smooth(None, raw) - D)[3:9, 3:9].max() > 0.01   # which the smooth fill does not recover
    # P(occlusion) = 1 everywhere: W = 0 weights every derivative residual to zero -> the smooth solve
    probs = np.zeros((n, n, 3), np.float32)
    probs[..., 1] = 1
    weighted = networks.NetworkMethod(_FakePredictor({"derivatives": g.astype(np.float32), "boundary_probs": probs}))
    np.testing.assert_allclose(weighted(color, raw, K).depth, fill_smooth(None, raw), atol=1e-4)
    unweighted = networks.NetworkMethod(_FakePredictor({"derivatives": g.astype(np.float32), "boundary_probs": probs}),
                                        occlusion_weighting=False)
    np.testing.assert_allclose(unweighted(color, raw, K).depth, D, atol=1e-4)
    with pytest.raises(InputError, match="do not apply"):
        networks.NetworkMethod(_FakePredictor({"depth": D}), derivative_weight=2.0)


def test_n_plus_dd_on_a_plane(dataset, tmp_path):
    ckpt = constant_net(tmp_path / "nd.pt", heads={"normals": (0.0, 0.0, -1.0), "derivatives": (0.0,) * 8,
                                                    "boundaries": (10.0, -10.0, -10.0)})
    out = tmp_path / "bench"
    res = runner.run_benchmark(dataset, [f"net:ckpt={ckpt}:name=N+DD_B",
                                         f"net:ckpt={ckpt}:representation=DD:name=DD_B",
                                         f"net:ckpt={ckpt}:representation=N:name=N_B"], out,
                               progress=False, plots=False, log=None, paper="table2")
    for label in ("N+DD_B", "DD_B"):
        assert res["summaries"][label]["pooled"]["unobserved"]["rmse"] < 1e-3
    assert "normals" in res["summaries"]["N+DD_B"] and "normals" not in res["summaries"]["DD_B"]
    md = (out / "paper_table2.md").read_text()
    assert "| N+DD, with boundary weighting | depthfill (`N+DD_B`) |" in md
    assert "| DD, no boundary weighting | depthfill | not run |" in md
    assert "| N, with boundary weighting | depthfill (`N_B`) |" in md  # an N network by its label


def test_alignment_pixel_is_deterministic_and_has_truth():
    gt = np.zeros((8, 9), np.float32)
    gt[2:6, 3:7] = 1.5
    p = runner.alignment_pixel(gt, name="a", seed=0)
    assert p == runner.alignment_pixel(gt, name="a", seed=0) and gt[p] > 0
    draws = {runner.alignment_pixel(gt, name="a", seed=s) for s in range(20)}
    assert len(draws) > 1 and all(gt[q] > 0 for q in draws)
    assert runner.alignment_pixel(np.zeros((3, 3)), name="a") is None
    assert runner.alignment_scale(np.full((8, 9), 3.0), gt, p) == 0.5
    assert np.isnan(runner.alignment_scale(np.zeros((8, 9)), gt, p))


def test_estimation_feeds_no_depth_and_scales_at_one_pixel(dataset, tmp_path):
    seen = []

    def spy(color, raw, k):
        seen.append(int(np.count_nonzero(raw)))
        return np.full(raw.shape, 4.0, np.float32)

    out = tmp_path / "bench"
    runner.predict(dataset, "smooth:estimation=true", out, loaded=spy, progress=False)
    assert seen == [0, 0]
    s = runner.score(dataset, out, "smooth:estimation=true")
    # constant 4 m scaled to G at the pixel: exactly G on these constant planes
    assert s["pooled"]["all"]["rel"] == 0.0 and s["estimation"]["frames_unaligned"] == 0
    with open(out / "smooth_estimation" / "estimation.csv", newline="") as f:
        scales = [float(r["scale"]) for r in csv.DictReader(f)]
    assert scales == [0.25, 0.5]                               # G = 1 and 2 m over a 4 m prediction


def test_estimation_with_networks_and_table4(dataset, tmp_path):
    n_ckpt = constant_net(tmp_path / "n.pt", heads={"normals": (0.0, 0.0, -1.0), "boundaries": (10.0, -10.0, -10.0)})
    d_ckpt = constant_net(tmp_path / "d.pt", heads={"depth": (2.0,)})
    out = tmp_path / "bench"
    specs = [f"net:ckpt={n_ckpt}:estimation=true:name=N_B", f"net:ckpt={d_ckpt}:estimation=true:name=D",
             "smooth:estimation=true"]
    res = runner.run_benchmark(dataset, specs, out, progress=False, plots=False, log=None, paper="table4")
    n, d = res["summaries"]["N_B_estimation"], res["summaries"]["D_estimation"]
    with open(out / "N_B_estimation" / "timings.csv", newline="") as f:
        assert {r["input_pixels"] for r in csv.DictReader(f)} == {"0"}
    # the solve anchors the centre at 3 m: a 3 m plane, scaled exactly to the truth
    assert n["pooled"]["unobserved"]["rmse"] < 1e-4 and n["estimation"]["scale_median"] == pytest.approx(0.5)
    assert d["pooled"]["observed"]["rel"] < 1e-6 and d["estimation"]["scale_median"] == 0.75
    assert res["summaries"]["smooth_estimation"]["pooled"]["all"]["rel"] < 1e-6   # one 3 m pixel -> a 3 m plane
    md = (out / "paper_table4.md").read_text()
    assert "observed pixels" in md and "unobserved pixels" in md
    assert "| Ours (normals + boundaries -> solve) | paper | 0.130 |" in md
    row = "| Ours, ablation network N_B (the schedule of the D row; not in the paper) | depthfill (`N_B_estimation`) |"
    assert row in md
    assert "| Ours (normals + boundaries -> solve) | paper | 0.283 |" in md
    assert "depthfill (`D_estimation`)" in md
    with open(out / "paper_table4.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert {r["subset"] for r in rows} == {"observed", "unobserved"}


def test_table1_compares_inputs_with_normals(dataset, tmp_path):
    specs = []
    for inputs, label in (("color", "input_color"), ("depth", "input_depth"), ("both", "input_both")):
        ckpt = constant_net(tmp_path / f"{inputs}.pt", inputs=inputs,
                            heads={"normals": (0.0, 0.0, -1.0), "boundaries": (10.0, -10.0, -10.0)})
        specs.append(f"net:ckpt={ckpt}:name={label}")
    out = tmp_path / "bench"
    res = runner.run_benchmark(dataset, specs, out, progress=False, plots=False, log=None, paper="table1")
    cmp = tables.paper_comparison("table1", list(res["summaries"].values()))
    assert [r[1] for r in cmp["rows"]] == ["input_depth", "input_both", "input_color"]
    md = (out / "paper_table1.md").read_text()
    assert "| input color | paper | 31.13 | 17.28 | 37.70 | 58.30 | 67.10 |" in md
    assert "| input depth | depthfill (`input_depth`) | 0.00 |" in md


def test_benchmark_cli_runs_net_methods(dataset, tmp_path, capsys):
    ckpt = constant_net(tmp_path / "n.pt")
    out = tmp_path / "bench"
    assert main(["benchmark", "--dataset", str(dataset), "--methods", f"net:ckpt={ckpt}:name=N,smooth",
                 "--out", str(out), "--quiet", "--no-plots"]) == 0
    assert "N " in capsys.readouterr().out
    rec = json.loads((out / "N" / "method.json").read_text())
    assert rec["method"]["name"] == "N" and rec["method"]["options"]["ckpt"] == str(ckpt)
    assert main(["benchmark", "--dataset", str(dataset), "--methods", "fcn:ckpt=/nonexistent/f.pt",
                 "--out", str(out), "--quiet"]) == 2
    assert "FCN depth->depth network" in capsys.readouterr().err


def test_n_and_n_plus_dd_solve_one_energy_when_the_derivatives_weigh_nothing():
    # N went through complete() with its hole rules (scale 0.1, border band), N+DD through the core without
    # them: 0.1 m apart in the holes on a tilted plane with exact normals. Both now solve the paper's energy.
    import types

    H, W = 48, 64
    K = (60.0, 60.0, 31.5, 23.5)
    v = np.arange(H)[:, None].repeat(W, 1).astype(np.float32)
    gt = (1.5 + 0.02 * v + 0.01 * np.arange(W)[None]).astype(np.float32)
    raw = gt.copy()
    raw[10:30, 5:40] = 0
    raw[:, :6] = 0
    from depthfill.geometry import normals_from_depth

    n = normals_from_depth(gt, K)

    class P:
        config = types.SimpleNamespace(outputs=("normals", "boundaries", "derivatives"), inputs="color",
                                       uses_raw_normals=False, uses_depth=False, uses_color=True)

        def predict(self, color, depth=None, **kw):
            probs = np.zeros((H, W, 3), np.float32)
            probs[..., 0] = 1
            return {"normals": n, "boundary_probs": probs, "derivatives": np.full((H, W, 8), np.nan, np.float32)}

    color = np.full((H, W, 3), 128, np.uint8)
    dn = networks.NetworkMethod(P(), representation="N")(color, raw, K).depth
    dnd = networks.NetworkMethod(P(), representation="N+DD", derivative_weight=1e-12)(color, raw, K).depth
    assert np.abs(dn - dnd)[raw == 0].max() < 1e-4
    assert np.abs(dn - gt)[raw == 0].max() < 2e-3            # exact normals, the paper's energy: the plane
    # the product's rules, asked for, apply to both alike
    opts = {"hole_tangent_scale": 0.1, "border_band": 0.05}
    dn2 = networks.NetworkMethod(P(), representation="N", **opts)(color, raw, K).depth
    dnd2 = networks.NetworkMethod(P(), representation="N+DD", derivative_weight=1e-12, **opts)(color, raw, K).depth
    assert np.abs(dn2 - dnd2)[raw == 0].max() < 1e-4 and np.abs(dn2 - dn)[raw == 0].max() > 0.01
