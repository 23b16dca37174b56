"""benchmarks/heldout_table.py: the change vs Smooth it tabulates and draws."""
import json

import pytest

from tests.conftest import load_benchmark


def load():
    return load_benchmark("heldout_table")


def result(rels: dict) -> dict:
    stats = {"median": 30.0}
    return {"model": "m.pt", "data": "room", "split": "train", "every": 1, "frames": 2,
            "normals": {"base": {"all": stats, "holes": stats}},
            "boundaries": {"base": {"occlusion": {"precision": 0.5, "recall": 0.25}}},
            "network_seconds_median": {"base": 0.1},
            "completion": {m: {"rel": v, "rmse": 0.1, "mae": 0.05} for m, v in rels.items()},
            "per_frame_rel": {m: [v, v] for m, v in rels.items()}}


def test_rel_vs_smooth_and_the_table(tmp_path):
    mod = load()
    r = result({"smooth": 0.04, "ours+hole0.1+band0.05": 0.026, "tgv": 0.05})
    assert mod.rel_vs_smooth(r) == pytest.approx({"ours+hole0.1+band0.05": -35.0, "tgv": 25.0})
    path = tmp_path / "r.json"
    path.write_text(json.dumps(r))
    out = tmp_path / "t.md"
    assert mod.main([f"room A={path}", "--out", str(out)]) == 0
    text = out.read_text()
    assert "### room A" in text and "| ours+hole0.1+band0.05 | 0.0260 | -35% |" in text
    assert "| tgv | 0.0500 | +25% |" in text


def test_completion_table_counts_worse_frames_and_leaves_the_smooth_columns_empty_without_smooth():
    mod = load()
    r = result({"smooth": 0.04, "tgv": 0.05})
    r["per_frame_rel"] = {"smooth": [0.04, 0.03, None], "tgv": [0.05, 0.02, 0.01]}
    rows = mod.completion_table(r)
    assert "| smooth | 0.0400 | +0% | 0.100 | 0.050 |  |" in rows
    assert "| tgv | 0.0500 | +25% | 0.100 | 0.050 | 1 / 2 |" in rows  # the frame Smooth lacks is not counted
    bare = result({"ours": 0.02})
    assert mod.completion_table(bare)[-1] == "| ours | 0.0200 |  | 0.100 | 0.050 |  |"


def test_chart_is_written(tmp_path):
    pytest.importorskip("matplotlib")
    mod = load()
    paths = []
    for i, rels in enumerate(({"smooth": 0.04, "ours+hole0.1+band0.05": 0.03}, {"smooth": 0.01, "tgv": 0.011})):
        paths.append(tmp_path / f"{i}.json")
        paths[-1].write_text(json.dumps(result(rels)))
    png = tmp_path / "c.png"
    assert mod.main([f"a={paths[0]}", f"b={paths[1]}", "--out", str(tmp_path / "t.md"), "--chart", str(png)]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 5000


def test_chart_merges_runs_of_one_name_only_on_the_same_frames(tmp_path):
    pytest.importorskip("matplotlib")
    mod = load()
    a, b = result({"smooth": 0.04, "tgv": 0.03}), result({"smooth": 0.04, "ours+hole0.1+band0.05": 0.02})
    pa, pb = tmp_path / "a.json", tmp_path / "b.json"
    pa.write_text(json.dumps(a))
    pb.write_text(json.dumps(b))
    groups = mod.chart_groups([("r", a), ("r", b)])
    assert groups == [("r", pytest.approx({"tgv": -25.0, "ours+hole0.1+band0.05": -50.0}))]
    assert mod.main([f"r={pa}", f"r={pb}", "--out", str(tmp_path / "t.md"), "--chart", str(tmp_path / "c.png")]) == 0
    b["every"] = 2
    pb.write_text(json.dumps(b))
    with pytest.raises(SystemExit, match="different frames"):
        mod.main([f"r={pa}", f"r={pb}", "--out", str(tmp_path / "t.md"), "--chart", str(tmp_path / "c.png")])
