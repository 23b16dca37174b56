"""Plots of a benchmark: per-method bars, the sparse-depth curves (matplotlib, the "bench" extra), and
example panels (OpenCV, always available).

Every function reads saved summaries / predictions only; nothing here runs a method.
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Sequence


from .methods import MethodSpec, as_spec
from .predict import _load_prediction, method_dir


def have_matplotlib() -> bool:
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        return False
    return True


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _is_sparse(summary: dict) -> bool:
    return summary["method"].get("keep") is not None


def plot_methods(path, summaries: Sequence[dict], *, subset: str = "unobserved") -> Path:
    """Bars of Rel, RMSE (root-median; paper protocol) and true RMSE (later protocol) per method."""
    plt = _pyplot()
    labels = [s["method"]["label"] for s in summaries]
    panels = [("rel", "Rel (median)"), ("rmse_median", "RMSE, root-median (m)"), ("rmse", "true RMSE (m)")]
    fig, axes = plt.subplots(1, 3, figsize=(4 + 1.3 * len(labels), 3.6))
    for ax, (key, title) in zip(axes, panels):
        vals = [s["pooled"][subset][key] for s in summaries]
        palette = {"ours": "#d62728", "oracle": "#ff7f0e"}
        colors = [palette.get(s["method"]["base"], "#1f77b4") for s in summaries]
        ax.bar(range(len(vals)), vals, color=colors)
        ax.set_xticks(range(len(vals)), labels, rotation=45, ha="right", fontsize=8)
        ax.set_title(title, fontsize=10)
        ax.grid(axis="y", alpha=0.3)
    first = summaries[0]
    fig.suptitle(f"{Path(first['dataset']).name} [{first['split']}], {first['n_frames']} frames, {subset} pixels",
                 fontsize=10)
    fig.tight_layout()
    _savefig(fig, path)
    return Path(path)


def sparse_curves(summaries: Sequence[dict]) -> dict[str, list[tuple[float, dict]]]:
    """{method label without keep: [(mean input pixels, pooled), ...] sorted by pixels} for keep= runs.

    A method's run without ``keep`` joins its curve (at its mean number of raw pixels) when a keep= run of it
    is present.
    """
    groups: dict[str, list[tuple[float, dict]]] = {}
    full: dict[str, tuple[float, dict]] = {}
    for s in summaries:
        m = s["method"]
        base = MethodSpec.parse(m["spec"])
        base = MethodSpec(base.base, base.options).label
        x = s.get("input_pixels_mean") or (m["keep"] if m.get("keep") is not None else float("nan"))
        if m.get("keep") is None:
            full[base] = (x, s["pooled"])
        else:
            groups.setdefault(base, []).append((x, s["pooled"]))
    for base, pts in groups.items():
        if base in full:
            pts.append(full[base])
        pts.sort(key=lambda p: p[0])
    return groups


def plot_sparse(path, summaries: Sequence[dict], *, metric: str = "rel") -> Path:
    """The sparse-depth figure: ``metric`` vs number of input depth pixels, observed and unobserved pixels."""
    plt = _pyplot()
    curves = sparse_curves(summaries)
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.6), sharey=False)
    names = {"rel": "Rel (median)", "rmse_median": "RMSE, root-median (m)", "rmse": "true RMSE (m)",
             "mae": "MAE (m)", "rel_mean": "mean Rel"}
    for ax, subset in zip(axes, ("observed", "unobserved")):
        for label, pts in curves.items():
            xs = [p[0] for p in pts]
            ys = [p[1][subset][metric] for p in pts]
            ax.plot(xs, ys, "o-", label=label, lw=1.5, ms=4)
        ax.set_xscale("log")
        ax.set_xlabel("input depth pixels per frame (random raw pixels kept)")
        ax.set_ylabel(names.get(metric, metric))
        ax.set_title(f"{subset} pixels (sensor mask)", fontsize=10)
        ax.grid(alpha=0.3, which="both")
    axes[1].legend(fontsize=8)
    fig.tight_layout()
    _savefig(fig, path)
    return Path(path)


def plot_benchmark(out, summaries: Sequence[dict]) -> list[Path]:
    """OUT/plots/methods.png (runs without keep=) and OUT/plots/sparse_<metric>.png (when keep= runs exist)."""
    plots = Path(out) / "plots"
    plots.mkdir(parents=True, exist_ok=True)
    files = []
    full = [s for s in summaries if not _is_sparse(s)]
    if full:
        files.append(plot_methods(plots / "methods.png", full))
    if any(_is_sparse(s) for s in summaries):
        for metric in ("rel", "rmse"):
            files.append(plot_sparse(plots / f"sparse_{metric}.png", summaries, metric=metric))
    return files


def write_panels(out, dataset, specs: Sequence, *, n: int = 3) -> list[Path]:
    """OUT/panels/NAME.png for the first ``n`` frames: color, raw, each method's saved prediction, truth."""
    from ..io import write_color
    from ..viz import colorize_depth, depth_range, panel

    folder = Path(out) / "panels"
    folder.mkdir(parents=True, exist_ok=True)
    files = []
    for name in dataset.names[:n]:
        sample = dataset.read(name)
        gt = sample["depth"]
        vmin, vmax = depth_range(gt)
        images = [sample["color"], colorize_depth(sample["depth_raw"], vmin=vmin, vmax=vmax)]
        sparse = any(as_spec(spec).keep for spec in specs)  # runs that saw only some of these pixels
        titles = ["color", "raw (all the sensor's: keep-N runs saw N of them)" if sparse else "raw"]
        for spec in specs:
            spec = as_spec(spec)
            rec = method_dir(out, spec) / "method.json"
            fmt = json.loads(rec.read_text()).get("format", "png") if rec.is_file() else "png"
            p = method_dir(out, spec) / "pred" / f"{name}.{fmt}"
            if p.is_file():
                images.append(colorize_depth(_load_prediction(p), vmin=vmin, vmax=vmax))
                titles.append(spec.label)
        images.append(colorize_depth(gt, vmin=vmin, vmax=vmax))
        titles.append("truth (D*)")
        pic = panel(images, titles, bar=(vmin, vmax))
        path = folder / f"{name}.png"
        write_color(path, pic)
        files.append(path)
    return files


def _savefig(fig, path) -> None:
    """Save a figure atomically (temporary file + rename) and close it, even on failure."""
    import matplotlib.pyplot as plt

    from ..io.atomic import temporary_output

    try:
        with temporary_output(path) as tmp:
            fig.savefig(tmp, dpi=120, format=Path(path).suffix.lstrip(".") or "png")
    finally:
        plt.close(fig)
