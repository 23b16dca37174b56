"""Collect benchmarks/heldout_rooms.py JSON results into one markdown page.

    .venv/bin/python benchmarks/heldout_table.py NAME=RESULT.json [NAME=RESULT.json ...] --out out/heldout.md \
        [--chart out/heldout.png]

(docs/history/heldout-log.md collects such pages, one section per session; docs/results/heldout.md is the bundled
network's current table.)

Each NAME labels a (model, room) run. Per run: the normals (median angle, all pixels / raw holes) and
occlusion boundary precision / recall of each network variant (unadapted, adapted), then the completion of
the unobserved pixels for every method (Rel, change vs Smooth, true RMSE, MAE, frames worse than Smooth).
``--chart PNG`` also draws each run's completion as bars of Rel vs Smooth (%) per method, with the issue's target
(35% below Smooth) and Smooth itself (0) marked; runs given the same NAME (scored on the same frames) share a group.
"""
from __future__ import annotations

import argparse
import sys
import json
from pathlib import Path

from depthfill.io.atomic import write_text
from _args import run_script


def run_section(name: str, r: dict) -> list[str]:
    lines = [f"### {name}", "", f"`{r['model']}` on `{r['data']}` (split {r['split']}, every {r['every']}: "
             f"{r['frames']} frames)", "",
             "| network | normals all / holes (median) | occlusion P / R | seconds per frame |", "|---|---|---|---|"]
    for k, n in r["normals"].items():
        b = r["boundaries"][k]["occlusion"]
        lines.append(f"| {k} | {n['all']['median']:.1f}° / {n['holes']['median']:.1f}° | "
                     f"{b['precision']:.2f} / {b['recall']:.2f} | {r['network_seconds_median'][k]:.2f} |")
    for k, sec in r.get("sequence_adaptation_seconds", {}).items():
        lines += ["", f"Sequence adaptation `{k}` (once, before the frames; not in the seconds per frame): {sec:.0f} s."]
    return lines + [""] + completion_table(r) + [""]


def change_vs_smooth(r: dict) -> dict[str, float]:
    """{method: 100 (Rel / Rel_Smooth - 1)} of one heldout_rooms.py result (Smooth itself 0); {} without a
    smooth row."""
    comp = r["completion"]
    ref = comp.get("smooth", {}).get("rel")
    return {m: 100.0 * (c["rel"] / ref - 1.0) for m, c in comp.items()} if ref else {}


def frames_worse_than_smooth(r: dict) -> dict[str, tuple[int, int]]:
    """{method: (frames whose Rel is above Smooth's, frames scored by both)}; {} without a smooth row."""
    sm = r["per_frame_rel"].get("smooth")
    if sm is None:
        return {}
    out = {}
    for m, rels in r["per_frame_rel"].items():
        pairs = [(a, b) for a, b in zip(rels, sm) if a is not None and b is not None]
        out[m] = (sum(a > b for a, b in pairs), len(pairs))
    return out


def completion_table(r: dict) -> list[str]:
    """The markdown table of one heldout_rooms.py result's completion rows (Rel, change vs Smooth, RMSE, MAE,
    frames worse than Smooth); the last two columns empty without a smooth row."""
    vs, worse = change_vs_smooth(r), frames_worse_than_smooth(r)
    lines = ["| method | Rel | vs Smooth | true RMSE | MAE | frames worse than Smooth |", "|---|---|---|---|---|---|"]
    for m, c in r["completion"].items():
        v = f"{vs[m]:+.0f}%" if m in vs else ""
        w = f"{worse[m][0]} / {worse[m][1]}" if m in worse and m != "smooth" else ""
        lines.append(f"| {m} | {c['rel']:.4f} | {v} | {c['rmse']:.3f} | {c['mae']:.3f} | {w} |")
    return lines


def rel_vs_smooth(r: dict) -> dict[str, float]:
    """{method: 100 (Rel / Rel_Smooth - 1)} of one heldout_rooms.py result, Smooth left out (it is the 0)."""
    if "smooth" not in r["completion"]:
        raise KeyError("smooth")
    return {m: v for m, v in change_vs_smooth(r).items() if m != "smooth"}


#: What the chart calls the methods that are what a command does (others keep heldout_rooms.py's names).
LABELS = {"tgv": "TGV", "ours": "ours, the paper's energy", "ours+hole0.1+band0.05": "ours, as shipped",
          "ours+adapt20+hole0.1+band0.03": "ours --adapt", "ours+seq600+hole0.1+band0.03": "ours --adapt-sequence",
          "oracle": "true normals + boundaries (bound)"}


def chart_groups(runs: list[tuple[str, dict]]) -> list[tuple[str, dict[str, float]]]:
    """[(NAME, {method: Rel vs Smooth in %})]: runs of one NAME scored on the same frames (e.g. one run per method)
    merged into one group, in order; runs without a smooth row are left out."""
    merged: dict[str, dict[str, float]] = {}
    frames: dict[str, tuple] = {}
    for name, r in runs:  # runs of one NAME on the same frames are one group (e.g. a run per method)
        if "smooth" not in r["completion"]:
            continue
        key = (r["data"], r["split"], r["every"], r["frames"])
        if frames.setdefault(name, key) != key:
            raise SystemExit(f"--chart: the runs named {name!r} were scored on different frames: {frames[name]} vs {key}")
        merged.setdefault(name, {}).update(rel_vs_smooth(r))
    order = {m: i for i, m in enumerate(LABELS)}  # the named methods in LABELS' order, then the others as given
    return [(name, dict(sorted(g.items(), key=lambda kv: order.get(kv[0], len(order)))))
            for name, g in merged.items()]


def chart(runs: list[tuple[str, dict]], path: Path, *, target: float = -35.0) -> None:
    """Horizontal bars: one group per NAME (:func:`chart_groups`), one bar per method, Rel vs Smooth in %, to
    ``path``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    groups = chart_groups(runs)
    if not groups:
        raise SystemExit("--chart needs runs with a smooth row (the reference)")
    methods = list(dict.fromkeys(m for _, g in groups for m in g))
    colors = {m: plt.get_cmap("tab10")(i % 10) for i, m in enumerate(methods)}
    fig, ax = plt.subplots(figsize=(9, 0.3 * sum(len(g) for _, g in groups) + 0.5 * len(groups) + 0.3 * len(methods)
                                    + 1.5))
    y, ticks, labels = 0.0, [], []
    for name, g in groups:
        ticks.append(y + (len(g) - 1) / 2)
        labels.append(name)
        for m, v in g.items():
            ax.barh(y, v, color=colors[m], label=LABELS.get(m, m))
            ax.text(v + (0.6 if v >= 0 else -0.6), y, f"{v:+.0f}%", va="center", ha="left" if v >= 0 else "right",
                    fontsize=8)
            y += 1
        y += 0.8
    ax.axvline(0, color="k", lw=1)
    ax.axvline(target, color="0.5", ls="--", lw=1)
    ax.text(target, -0.9, f" target {target:+.0f}%", color="0.4", fontsize=8)
    ax.set_yticks(ticks, labels, fontsize=9)
    ax.invert_yaxis()
    ax.set_xlabel("completion Rel on the unobserved pixels vs Smooth (%, lower is better)")
    handles, names = ax.get_legend_handles_labels()
    keep = dict(zip(names, handles))
    fig.legend(keep.values(), keep.keys(), fontsize=8, loc="lower center", ncol=2, frameon=False)
    lo = min(min(g.values()) for _, g in groups)
    ax.set_xlim(min(lo, target) - 8, max(8.0, max(max(g.values()) for _, g in groups) + 8))
    rows = (len(keep) + 1) // 2
    fig.tight_layout(rect=(0, 0.25 * rows / fig.get_figheight() + 0.02, 1, 1))
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("runs", nargs="+", help="NAME=RESULT.json")
    ap.add_argument("--title", default="Held-out rooms")
    ap.add_argument("--out", default="out/heldout.md")
    ap.add_argument("--chart", default=None, help="also draw Rel vs Smooth per run and method to this PNG")
    args = ap.parse_args(argv)
    lines = [f"# {args.title}", "", "Generated by `benchmarks/heldout_table.py` from `benchmarks/heldout_rooms.py` "
             "results; method names as in heldout_rooms.py (`ours`: the paper's energy, hole scale 1; `+holeX`: tangent "
             "weight at missing pixels x X; `+bandF`: no tangent term at the missing pixels within F x the image width "
             "of the image's edge (`+hole0.1+band0.05` = complete()'s default, `+adapt20+hole0.1+band0.03` = its "
             "default with adapt=True); `+rel`: the rim-agreement rule; `+adaptK`: K steps of scene adaptation per "
             "frame; `+seqS`: the network fitted first to the whole split for S steps (--adapt-sequence); `oraclen` / "
             "`oracleb`: the true normals / boundaries with the network's other cue).", ""]
    runs = []
    for spec in args.runs:
        name, _, path = spec.partition("=")
        runs.append((name, json.loads(Path(path).read_text())))
        lines += run_section(*runs[-1])
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    write_text(Path(args.out), "\n".join(lines))
    print("\n".join(lines))
    if args.chart:
        chart(runs, Path(args.chart))
        print(f"chart: {args.chart}")
    return 0


if __name__ == "__main__":
    sys.exit(run_script(main))
