"""Summary tables of a benchmark (markdown + CSV) and comparisons with the paper's published numbers.

Input: the summary dicts written by :func:`depthfill.eval.runner.score` (one per method). Columns:
the paper's protocol (Rel, "RMSE" = root-median squared error, delta at evalDepth.m's thresholds) and the
later protocol (true RMSE, MAE, mean Rel), per pixel subset; normal metrics (mean / median angle, % under
11.25 / 22.5 / 30 degrees) for the methods that predict normals.

A row of a paper table is matched to a summary by a key: ``("label", LABEL)`` matches the method whose
folder / table name is LABEL (``net:ckpt=...:name=LABEL``); ``(BASE, OCCLUSION_WEIGHTING)`` matches "ours" /
"oracle" with at most checkpoint / device / occlusion_weighting options, ``(BASE, None)`` a baseline with
default options, and ``("estimation", ...)`` the same in the depth-estimation setting. A row may list
several keys; the first one present wins.
"""
from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Sequence

from ..errors import InputError
from ..io.atomic import atomic_open, write_text
from .methods import Base
from .metrics import SUBSETS
from .score import per_frame_columns

DELTA_KEYS = ("delta_1.05", "delta_1.1", "delta_1.25", "delta_1.5625", "delta_1.9531")
DELTA_HEADS = ("δ1.05", "δ1.10", "δ1.25", "δ1.25²", "δ1.25³")
PAPER_KEYS = ("rel", "rmse_median") + DELTA_KEYS
LATER_KEYS = ("rmse", "mae", "rel_mean")
NORMAL_KEYS = ("mean_deg", "median_deg", "within_11.25", "within_22.5", "within_30")
NORMAL_HEADS = ("mean°", "median°", "<11.25°", "<22.5°", "<30°")

# The paper's numbers (Matterport3D test set, unobserved pixels; ../shared/design/PAPER.md):
# rel, "RMSE" (root-median, metres), then the five deltas in percent (None = not published).
_NAN7 = (None,) * 5
PAPER_TABLES: dict[str, dict] = {
    "table3": {
        "title": "Table 3: comparison with baseline methods (Matterport3D test, unobserved pixels)",
        "rows": [
            ("Ours", ("ours", True), (0.089, 0.116, 40.63, 51.21, 65.35, 76.64, 82.98)),
            ("Ours with true normals + boundaries (oracle upper bound, not in the paper)", ("oracle", True),
             (None, None) + _NAN7),
            ("Smooth", ("smooth", None), (0.151, 0.187, 32.80, 42.71, 57.61, 72.29, 80.15)),
            ("Bilateral", ("bilateral", None), (0.118, 0.152, 34.39, 46.50, 61.92, 75.26, 81.84)),
            ("Fast bilateral solver", ("fast_bilateral", None), (0.127, 0.154, 33.65, 45.08, 60.36, 74.52, 81.79)),
            ("TGV", ("tgv", None), (0.103, 0.146, 37.40, 48.75, 62.97, 75.00, 81.71)),
            ("Garcia", ("garcia", None), (0.115, 0.144, 36.78, 47.13, 61.48, 74.89, 81.67)),
            ("PDE (not in the paper's table)", ("pde", None), (None, None) + _NAN7),
            ("FCN depth→depth", ("fcn", None), (0.167, 0.241, 16.43, 31.13, 57.62, 75.63, 84.01)),
        ],
    },
    "table2": {
        "title": "Table 2 (representation N): without vs with boundary weighting (Matterport3D test, "
                 "unobserved pixels)",
        "rows": [
            ("N, no boundary weighting", [("label", "N_noB"), ("ours", False)], (0.110, 0.161) + _NAN7),
            ("N, with boundary weighting", [("label", "N_B"), ("ours", True)], (0.089, 0.116) + _NAN7),
            ("oracle N, no boundary weighting (true normals; not in the paper)", ("oracle", False),
             (None, None) + _NAN7),
            ("oracle N, with true-boundary weighting (not in the paper)", ("oracle", True), (None, None) + _NAN7),
            ("DD, no boundary weighting", ("label", "DD_noB"), (0.123, 0.176) + _NAN7),
            ("N+DD, no boundary weighting", ("label", "N+DD_noB"), (0.112, 0.163) + _NAN7),
            ("DD, with boundary weighting", ("label", "DD_B"), (0.100, 0.131) + _NAN7),
            ("N+DD, with boundary weighting", ("label", "N+DD_B"), (0.092, 0.122) + _NAN7),
            ("D (direct depth from color)", ("label", "D"), (0.167, 0.241, 16.43, 31.13, 57.62, 75.63, 84.01)),
        ],
    },
    "table1": {
        "title": "Table 1: network input, normals + boundaries -> solve (Matterport3D test, unobserved pixels)",
        "rows": [
            ("input depth", ("label", "input_depth"), (0.107, 0.165, 38.89, 48.54, 61.12, 73.57, 80.98)),
            ("input both (color + depth)", ("label", "input_both"), (0.090, 0.124, 40.13, 51.26, 64.84, 76.46, 83.05)),
            ("input color", ("label", "input_color"), (0.089, 0.116, 40.63, 51.21, 65.35, 76.64, 82.98),
             (31.13, 17.28, 37.7, 58.3, 67.1)),
        ],
        "normals": True,
    },
    "table4": {
        "title": "Table 4: depth estimation from color (no input depth; one pixel fixed at 3 m in the solve, "
                 "outputs scaled to the truth at one random pixel; Matterport3D test)",
        "subsets": ("observed", "unobserved"),
        "rows": [
            ("Ours (normals + boundaries -> solve)", [("estimation", "ours", True), ("label", "ours_estimation")],
             {"observed": (0.130, None) + _NAN7, "unobserved": (0.283, None) + _NAN7}),
            ("Ours, ablation network N_B (the schedule of the D row; not in the paper)",
             ("label", "N_B_estimation"), (None, None) + _NAN7),
            ("Laina et al. 2016 (not run here)", ("label", "laina_estimation"),
             {"observed": (0.190, None) + _NAN7, "unobserved": (0.384, None) + _NAN7}),
            ("Chakrabarti et al. 2016 (not run here)", ("label", "chakrabarti_estimation"),
             {"observed": (0.161, None) + _NAN7, "unobserved": (0.352, None) + _NAN7}),
            ("Direct color -> depth network (representation D; not in the paper's table)",
             ("label", "D_estimation"), (None, None) + _NAN7),
        ],
    },
}


def _keys(summary: dict) -> list:
    """The paper-table keys a summary answers to (module docstring)."""
    m = summary["method"]
    keys = [("label", m["label"])]
    if m.get("keep") is not None:
        return keys
    pre = ("estimation",) if m.get("estimation") else ()
    opts = m.get("options", {})
    if m["base"] in (Base.OURS, Base.ORACLE):
        if not set(opts) - {"occlusion_weighting", "checkpoint", "device"}:
            keys.append(pre + (m["base"], bool(opts.get("occlusion_weighting", True))))
    elif not opts or (m["base"] == Base.FCN and not set(opts) - {"ckpt", "device"}):
        keys.append(pre + (m["base"], None))
    return keys


def _row_keys(key) -> list:
    return list(key) if isinstance(key, list) else [key]


def _row_values(values, subset: str) -> tuple:
    if isinstance(values, dict):
        return tuple(values.get(subset, (None, None) + _NAN7))
    return tuple(values)


def _num(v, digits: int) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "—"
    return f"{v:.{digits}f}"


def _paper_cells(pooled: dict) -> list[str]:
    return ([_num(pooled.get("rel"), 4), _num(pooled.get("rmse_median"), 4)] +
            [_num(pooled.get(k), 2) for k in DELTA_KEYS])


def _seconds(summary: dict) -> str:
    """Median wall and CPU seconds per frame of the predict step."""
    t = summary.get("seconds", {})
    return f"{_num(t.get('median'), 3)} | {_num(t.get('cpu_median'), 3)}"


def _normal_cells(n: dict | None) -> list[str]:
    if n is None:
        return ["—"] * len(NORMAL_KEYS)
    return [_num(n.get("mean_deg"), 2), _num(n.get("median_deg"), 2)] + [_num(n.get(k), 1) for k in NORMAL_KEYS[2:]]


def summary_markdown(summaries: Sequence[dict]) -> str:
    """Markdown tables: per subset, the paper's protocol and the later protocol, one row per method; then the
    normal metrics of the methods that saved normals."""
    if not summaries:
        raise InputError("no summaries to tabulate")
    first = summaries[0]
    lines = [f"# Benchmark: {Path(first['dataset']).name} [{first['split']}], {first['n_frames']} frames", "",
             first.get("protocol", ""), ""]
    for subset in ("unobserved", "observed", "all"):
        if not all(subset in s["pooled"] for s in summaries):
            continue
        counts = {s.get("frames_with_pixels", {}).get(subset) for s in summaries}
        frames = (f" ({counts.pop()} of {first['n_frames']} frames have such pixels)"
                  if len(counts) == 1 and None not in counts and counts != {first["n_frames"]} else "")
        lines += [f"## {subset} pixels — paper protocol (pooled medians; RMSE = root-median){frames}", "",
                  "| method | Rel | RMSE (median) | " + " | ".join(DELTA_HEADS) + " | s/frame (wall) | CPU s/frame |",
                  "|---|" + "---|" * (4 + len(DELTA_HEADS))]
        for s in summaries:
            lines.append(f"| {s['method']['label']} | " + " | ".join(_paper_cells(s["pooled"][subset])) +
                         f" | {_seconds(s)} |")
        lines += ["", f"## {subset} pixels — later protocol (pooled means)", "",
                  "| method | RMSE (m) | MAE (m) | mean Rel | pixels |", "|---|---|---|---|---|"]
        for s in summaries:
            p = s["pooled"][subset]
            lines.append(f"| {s['method']['label']} | {_num(p['rmse'], 3)} | {_num(p['mae'], 3)} | "
                         f"{_num(p['rel_mean'], 3)} | {p['n_pixels']} |")
        lines.append("")
    with_normals = [s for s in summaries if s.get("normals")]
    if with_normals:
        lines += ["## Surface normals (angle to the dataset's normals, pooled pixels)", "",
                  "| method | subset | " + " | ".join(NORMAL_HEADS) + " | pixels |",
                  "|---|---|" + "---|" * (len(NORMAL_HEADS) + 1)]
        for s in with_normals:
            for subset in ("unobserved", "observed", "all"):
                n = s["normals"].get(subset)
                if n is not None:
                    lines.append(f"| {s['method']['label']} | {subset} | " + " | ".join(_normal_cells(n)) +
                                 f" | {n['n_pixels']} |")
        lines.append("")
    est = [s for s in summaries if s.get("estimation")]
    if est:
        lines += ["Depth-estimation setting: " + est[0]["estimation"]["note"] + ".", "",
                  "| method | median scale | frames not aligned |", "|---|---|---|"]
        for s in est:
            e = s["estimation"]
            lines.append(f"| {s['method']['label']} | {_num(e.get('scale_median'), 3)} | {e['frames_unaligned']} |")
        lines.append("")
    return "\n".join(lines)


def summary_rows(summaries: Sequence[dict]) -> tuple[list[str], list[list]]:
    """(header, rows) of the combined CSV: one row per method and subset."""
    metric_cols = per_frame_columns()[2:-1]
    header = (["method", "spec", "subset"] + metric_cols + ["n_frames", "seconds_median", "cpu_seconds_median"] +
              ["normal_n_pixels"] + [f"normal_{k}" for k in NORMAL_KEYS])
    rows = []
    for s in summaries:
        for subset in SUBSETS:
            if subset not in s["pooled"]:
                continue
            p = s["pooled"][subset]
            n = (s.get("normals") or {}).get(subset) or {}
            rows.append([s["method"]["label"], s["method"]["spec"], subset] + [p.get(c) for c in metric_cols] +
                        [s["n_frames"], s.get("seconds", {}).get("median"), s.get("seconds", {}).get("cpu_median")] +
                        [n.get("n_pixels")] + [n.get(k) for k in NORMAL_KEYS])
    return header, rows


def write_csv(path, header, rows) -> Path:

    path = Path(path)
    with atomic_open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        for r in rows:
            w.writerow(["" if v is None else v for v in r])
    return path


def write_summary_tables(out, summaries: Sequence[dict]) -> list[Path]:
    """Write OUT/summary.md and OUT/summary.csv; return their paths."""
    out = Path(out)
    md = out / "summary.md"
    write_text(md, summary_markdown(summaries))
    header, rows = summary_rows(summaries)
    return [md, write_csv(out / "summary.csv", header, rows)]


def _pairwise_agreement(ours: dict[str, float], paper: dict[str, float]) -> tuple[int, int]:
    names = [n for n in ours if n in paper]
    agree = total = 0
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            if paper[a] == paper[b]:
                continue
            total += 1
            agree += (ours[a] - ours[b]) * (paper[a] - paper[b]) > 0
    return agree, total


def paper_comparison(paper: str, summaries: Sequence[dict], *, subset: str = "unobserved") -> dict:
    """Match our summaries to the rows of one of the paper's tables.

    Returns {"title", "rows": [(paper_name, our_label or None, paper_values, our_values or None)],
    "normals": [(paper_name, our_label or None, paper normal values or None, our normal values or None)],
    "order": {"rel": ..., "rmse_median": ...} with the orderings and their pairwise agreement}.
    """
    if paper not in PAPER_TABLES:
        raise InputError(f"paper table must be one of {', '.join(PAPER_TABLES)}, got {paper!r}")
    table = PAPER_TABLES[paper]
    by_key = {}
    for s in summaries:
        for k in _keys(s):
            by_key.setdefault(k, s)
    rows, normal_rows = [], []
    for row in table["rows"]:
        name, key, values = row[:3]
        s = next((by_key[k] for k in _row_keys(key) if k in by_key), None)
        ours = None
        if s is not None:
            p = s["pooled"][subset]
            ours = tuple(p.get(k) for k in PAPER_KEYS + LATER_KEYS)
        rows.append((name, s["method"]["label"] if s else None, _row_values(values, subset), ours))
        n = ((s or {}).get("normals") or {}).get(subset)
        normal_rows.append((name, s["method"]["label"] if s else None, row[3] if len(row) > 3 else None,
                            tuple(n.get(k) for k in NORMAL_KEYS) if n else None))
    order = {}
    for metric, i in (("rel", 0), ("rmse_median", 1), ("rmse", len(PAPER_KEYS))):
        # named by our labels (short); the paper's value is looked up through the row
        ours_v = {r[1]: r[3][i] for r in rows if r[3] is not None and r[3][i] is not None}
        paper_v = {r[1]: r[2][i] for r in rows if r[1] is not None and i < len(r[2]) and r[2][i] is not None}
        common = [n for n in ours_v if n in paper_v]
        agree, total = _pairwise_agreement({n: ours_v[n] for n in common}, paper_v)
        order[metric] = {"ours": sorted(ours_v, key=ours_v.get), "paper": sorted(common, key=paper_v.get),
                         "pairs_agree": agree, "pairs": total}
    return {"title": table["title"], "rows": rows, "order": order, "subset": subset,
            "normals": normal_rows if table.get("normals") else []}


def paper_comparison_markdown(paper: str, summaries: Sequence[dict], *, subset: str = "unobserved") -> str:
    """A markdown table: for each row of the paper's table, the paper's numbers and ours beside them."""
    cmp = paper_comparison(paper, summaries, subset=subset)
    first = summaries[0]
    lines = [f"### {cmp['title']} — paper vs depthfill on {Path(first['dataset']).name} "
             f"[{first['split']}], {first['n_frames']} frames, {subset} pixels", "",
             "Paper protocol (pooled; RMSE = root-median squared error, metres; δ in %), then the true RMSE and "
             f"MAE (metres) and mean Rel on the same {subset} pixels, which the paper does not report (later "
             "work, Huang et al. 2019 and after, reports true RMSE and MAE on *all* pixels: summary.md's \"all "
             "pixels — later protocol\" table). The datasets differ (Matterport3D vs ours), so compare "
             "orderings, not values.", "",
             "| method | source | Rel | RMSE | " + " | ".join(DELTA_HEADS) + " | true RMSE | MAE | mean Rel |",
             "|---|---|" + "---|" * (5 + len(DELTA_HEADS))]
    for name, label, pv, ov in cmp["rows"]:
        lines.append(f"| {name} | paper | " + " | ".join(
            [_num(pv[0], 3), _num(pv[1], 3)] + [_num(v, 2) for v in pv[2:]] + ["—"] * 3) + " |")
        if ov is None:
            lines.append(f"| {name} | depthfill | " + " | ".join(["not run"] + ["—"] * (4 + len(DELTA_HEADS))) +
                         " |")
        else:
            lines.append(f"| {name} | depthfill (`{label}`) | " + " | ".join(
                [_num(ov[0], 3), _num(ov[1], 3)] + [_num(v, 2) for v in ov[2:7]] +
                [_num(v, 3) for v in ov[7:]]) + " |")
    lines.append("")
    for metric, o in cmp["order"].items():
        head = {"rel": "Rel", "rmse_median": "RMSE (root-median)", "rmse": "true RMSE"}[metric]
        line = f"- Ordering by {head}, best first — depthfill: {' < '.join(o['ours']) or '—'}"
        if o["paper"]:
            line += (f"; paper (same methods): {' < '.join(o['paper'])}; pairs ordered alike: "
                     f"{o['pairs_agree']} of {o['pairs']}")
        else:
            line += " (the paper does not report it)"
        lines.append(line + ".")
    lines.append("")
    if cmp["normals"]:
        lines += [f"Surface normals ({subset} pixels for depthfill; the paper's numbers are its color-input "
                  "normal estimation):", "",
                  "| method | source | " + " | ".join(NORMAL_HEADS) + " |", "|---|---|" + "---|" * len(NORMAL_HEADS)]
        for name, label, pv, ov in cmp["normals"]:
            lines.append(f"| {name} | paper | " + " | ".join(_num(v, 2) for v in (pv or (None,) * 5)) + " |")
            lines.append(f"| {name} | depthfill" + (f" (`{label}`)" if label else "") + " | " +
                         (" | ".join(_num(v, 2) for v in ov) if ov else " | ".join(["not run"] + ["—"] * 4)) + " |")
        lines.append("")
    return "\n".join(lines)


def paper_subsets(paper: str) -> tuple[str, ...]:
    """The pixel subsets a paper table reports (unobserved for all but Table 4: observed and unobserved)."""
    return tuple(PAPER_TABLES[paper].get("subsets", ("unobserved",)))


def write_paper_comparison(path, paper: str, summaries: Sequence[dict], *, subset: str | None = None) -> Path:
    """Write the comparison markdown (one section per subset of the table, or only ``subset``) and a CSV
    beside it (same stem); return the markdown path."""
    path = Path(path)
    subsets = paper_subsets(paper) if subset is None else (subset,)
    write_text(path, "\n".join(paper_comparison_markdown(paper, summaries, subset=s) for s in subsets))
    header = (["paper_method", "source", "label"] + list(PAPER_KEYS + LATER_KEYS) +
              [f"normal_{k}" for k in NORMAL_KEYS] + ["subset"])
    rows = []
    nn = [None] * len(NORMAL_KEYS)
    for s in subsets:
        cmp = paper_comparison(paper, summaries, subset=s)
        normals = {r[0]: r for r in cmp["normals"]}
        for name, label, pv, ov in cmp["rows"]:
            nr = normals.get(name)
            rows.append([name, "paper", ""] + list(pv) + [None] * len(LATER_KEYS) +
                        (list(nr[2]) if nr and nr[2] else nn) + [s])
            rows.append([name, "depthfill", label or ""] +
                        (list(ov) if ov else [None] * len(PAPER_KEYS + LATER_KEYS)) +
                        (list(nr[3]) if nr and nr[3] else nn) + [s])
    write_csv(path.with_suffix(".csv"), header, rows)
    return path
