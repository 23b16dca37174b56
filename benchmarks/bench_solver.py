"""Solver speed: depthfill's solve against scipy.sparse.linalg.spsolve on the same systems, side by side.

The systems come from the bundled depth2depth reference frame (real holes: 41.9% missing, the original's
normals and occlusion weights) resampled to 320x256, 640x480 and 1280x720 (intrinsics rescaled with it).
Methods run interleaved, round-robin, so machine noise hits them alike; medians are reported. ``schur`` is
what ``solve_depth`` runs (the image-grid CG, the hole block's red-black half factored); ``schur-whole`` the
same with the whole hole block factored; ``schur-blocks`` the CG on split sparse blocks (9-point systems).

    .venv/bin/python benchmarks/bench_solver.py [--repeats 5] [--out out/bench_solver]
"""
from __future__ import annotations

import argparse
import sys
import json
import os
import platform
import time
from pathlib import Path

import numpy as np
import scipy.sparse.linalg as spla

from depthfill.geometry import resize_with_intrinsics
from depthfill.solve import assemble_system, available_backends, solve_spd
from depthfill.types import SOLVE_DEFAULTS
from depthfill.samples import load_d2d_reference
from depthfill.io.atomic import write_text
from depthfill.model.device import cpu_summary
from depthfill.solve.schur import schur_cg_solve
from depthfill._threads import with_one_blas_thread
from _args import positive_int, run_script, sizes_arg

whole_block_schur = with_one_blas_thread(schur_cg_solve)  # what solve_spd(backend="schur") runs, as before

SIZES = ((320, 256), (640, 480), (1280, 720))


def inputs_at(size):
    """(raw depth, normals, occlusion weight, intrinsics) of the reference frame resampled to ``size``."""
    ref = load_d2d_reference()
    K = ref["intrinsics"]
    d, K2 = resize_with_intrinsics(ref["raw"], K, size, interpolation="nearest")
    n, _ = resize_with_intrinsics(ref["normals"], K, size)
    n /= np.maximum(np.linalg.norm(n, axis=-1, keepdims=True), 1e-12)
    w, _ = resize_with_intrinsics(ref["weight"], K, size)
    return d, n, np.clip(w, 0, 1), K2


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=positive_int, default=5)
    ap.add_argument("--sizes", type=sizes_arg, default="320x256,640x480,1280x720")
    ap.add_argument("--out", default=str(Path(__file__).resolve().parents[1] / "out" / "bench_solver"),
                    help="output folder (default out/bench_solver; the committed tables are in benchmarks/results)")
    args = ap.parse_args()
    methods = ["spsolve"] + [m for m in ("schur", "cholmod", "superlu") if m in available_backends()]
    if "schur" in methods:  # the same backend factoring the whole hole block (no red-black split), and on the
        # split sparse blocks (no stencil: what 9-point systems get; the whole block too)
        methods[methods.index("schur") + 1:methods.index("schur") + 1] = ["schur-whole", "schur-blocks"]
    rows = []
    for size in args.sizes:
        d, n, w, K = inputs_at(size)
        assemble_system(d, n, w, K)  # warm-up: numba's kernels load (or compile) on the first call
        asm = []
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            S = assemble_system(d, n, w, K)
            asm.append(time.perf_counter() - t0)
        hole = (d == 0).ravel()
        def ours(m, S=S, hole=hole, d=d):
            # the system as assembled: its 5-point stencil lets "schur" run on the image grid
            if m == "schur-whole":
                return whole_block_schur(S.A, S.b, hole, x0=d.ravel(), rtol=SOLVE_DEFAULTS.rtol,
                                         depth_tol=SOLVE_DEFAULTS.depth_tol, stencil=S.stencil, redblack=False)[0]
            return solve_spd(S.A, S.b, backend=m.removesuffix("-blocks"), pattern_key=S.pattern.key, split=hole,
                             x0=d.ravel(), rtol=SOLVE_DEFAULTS.rtol, depth_tol=SOLVE_DEFAULTS.depth_tol,
                             stencil=None if m.endswith("-blocks") else S.stencil)[0]

        for m in methods[1:]:  # warm-up: numba's kernels load (or compile) on their first call
            ours(m)
        times = {m: [] for m in methods}
        answers = {}
        for _rep in range(args.repeats):
            for m in methods:
                t0 = time.perf_counter()
                if m == "spsolve":
                    x = spla.spsolve(S.A, S.b)
                else:
                    x = ours(m)
                times[m].append(time.perf_counter() - t0)
                answers[m] = x
        med = {m: float(np.median(v)) for m, v in times.items()}
        row = {"size": f"{size[0]}x{size[1]}", "unknowns": int(d.size), "missing": float(hole.mean()),
               "assemble_s": float(np.median(asm)),
               "median_s": med, "speedup_vs_spsolve": {m: med["spsolve"] / med[m] for m in methods},
               "max_abs_diff_vs_spsolve_mm": {m: float(np.abs(answers[m] - answers["spsolve"]).max() * 1e3)
                                              for m in methods}}
        rows.append(row)
        print(json.dumps(row))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    cpu = cpu_summary()
    meta = {"machine": platform.processor() or platform.machine(), "cpu": cpu["cpu"], "cpu_capability":
            cpu["capability"], "cores": cpu["cores"], "load_average": [round(v, 2) for v in os.getloadavg()],
            "repeats": args.repeats,
            "note": "medians of interleaved runs; the solve columns exclude assembly (the same system "
                    "for every method); cells: median (speed-up vs spsolve, max |x - x_spsolve|)"}
    write_text(out / "solver.json", json.dumps({"meta": meta, "rows": rows}, indent=2))
    lines = ["| size | missing | assembly | spsolve | " + " | ".join(m for m in methods if m != "spsolve") + " |",
             "|---|---|---|---|" + "---|" * (len(methods) - 1)]
    for r in rows:
        cells = [f"{r['median_s'][m] * 1e3:.0f} ms ({r['speedup_vs_spsolve'][m]:.1f}x, "
                 f"Δ{r['max_abs_diff_vs_spsolve_mm'][m]:.1e} mm)" for m in methods if m != "spsolve"]
        lines.append(f"| {r['size']} | {100 * r['missing']:.0f}% | {r['assemble_s'] * 1e3:.0f} ms | "
                     f"{r['median_s']['spsolve'] * 1e3:.0f} ms | "
                     + " | ".join(cells) + " |")
    lines.append(f"\nCPU: {meta['cpu']} ({meta['cpu_capability']}, {meta['cores']} cores); load average at the end "
                 f"{meta['load_average'][0]:.2f}.")
    write_text(out / "solver.md", "\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    sys.exit(run_script(main))
