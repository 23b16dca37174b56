"""`depthfill benchmark`: run methods over a dataset split, save predictions, score them as the paper does.

Predict, save and score are separate steps (``--step predict|score|all``); scoring reads only the saved
predictions. Output layout: see depthfill.eval.runner.
"""
from __future__ import annotations

from ..errors import InputError


def _methods(text: str) -> list[str]:
    items = [m.strip() for m in str(text).split(",") if m.strip()]
    if not items:
        raise InputError("--methods: give at least one method (comma-separated)")
    return items


def run(args) -> int:
    from ..eval import runner

    specs = [runner.MethodSpec.parse(m) for m in _methods(args.methods)]
    if args.sparse:
        specs = runner.expand_sparse(specs, runner.parse_counts(args.sparse))
    if args.frames is not None and args.frames < 1:
        raise InputError("--frames must be >= 1")
    from ..io.atomic import check_output_folder

    check_output_folder(args.out, what="--out")
    result = runner.run_benchmark(args.dataset, specs, args.out, split=args.split, frames=args.frames,
                                  step=args.step, fmt=args.format, overwrite=args.overwrite,
                                  progress=not args.quiet, plots=not args.no_plots, panels=args.panels,
                                  paper=args.paper, log=None if args.quiet else print)
    for label, s in result["summaries"].items():
        p = s["pooled"].get("unobserved") or s["pooled"]["all"]
        subset = "unobserved" if "unobserved" in s["pooled"] else "all"
        normals = (s.get("normals") or {}).get(subset)
        print(f"{label:<32} {subset}: Rel {p['rel']:.4f}  RMSE(median) {p['rmse_median']:.4f} m  "
              f"true RMSE {p['rmse']:.4f} m  MAE {p['mae']:.4f} m  ({s['n_frames']} frames)"
              + (f"  normals: median {normals['median_deg']:.1f} deg" if normals else ""))
    if result["files"]:
        print(f"[benchmark] wrote {args.out}/summary.md, summary.csv and per-method per_frame.csv / summary.json")
    print(f"[benchmark] {args.step}: {result['wall_s']:.1f} s wall")
    return 0


def register(subparsers) -> None:
    from ..eval.runner import FORMATS, STEPS, method_names
    from ..eval.tables import PAPER_TABLES

    import argparse

    p = subparsers.add_parser(
        "benchmark", formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="examples:\n"
               "  depthfill benchmark --dataset runs/data/kitchen --methods ours,smooth --out out/bench\n"
               "  depthfill benchmark --dataset runs/data/kitchen --methods ours,ours:occlusion_weighting=false "
               "--out out/ablation --panels 4\n"
               "  depthfill benchmark --dataset runs/data/kitchen --methods ours --out out/bench --step score\n"
               "  depthfill benchmark --dataset runs/data/kitchen --out out/bench "
               "--methods smooth,files:dir=MY_PREDS:scale=1000:name=mine   # your own method's predictions\n",
        help="score depth-completion methods on a dataset split as the paper does",
        description="Run METHODS over a depthfill dataset split, save one prediction per frame "
                    "(OUT/METHOD/pred/), and score them (per-frame CSV, pooled summary with the paper's "
                    "metrics on all/observed/unobserved pixels and the later protocol's means, plots). "
                    "Resumable: frames already saved are skipped.")
    p.add_argument("--dataset", required=True, help="dataset folder (manifest.json; depthfill make-dataset)")
    p.add_argument("--split", default="val", help="split to evaluate (default val)")
    p.add_argument("--methods", required=True,
                   help=f"comma-separated method specs, METHOD[:key=value]...; METHOD one of "
                        f"{', '.join(method_names())} (e.g. ours,ours:occlusion_weighting=false,smooth; "
                        "net:ckpt=PATH[:representation=auto|N|DD|N+DD|D][:occlusion_weighting=false] any "
                        "checkpoint; fcn[:ckpt=PATH] the FCN depth->depth baseline; files:dir=PATH[:scale=U] your own "
                        "predictions, one file per frame (PATH/NAME.npy metres, .png/.pgm/.tif 16-bit at scale= units "
                        "per metre, default 4000, .exr/.pfm metres; refused in another unit); runner keys keep=N (not "
                        "with files), seed=S, name=LABEL, estimation=true (the depth-estimation setting of Table 4))")
    p.add_argument("--out", required=True, help="benchmark folder (one sub-folder per method)")
    p.add_argument("--frames", type=int, default=None, help="only the first N frames of the split (default all)")
    p.add_argument("--step", choices=STEPS, default="all", help="predict, score, or all (default all)")
    p.add_argument("--format", choices=FORMATS, default="png",
                   help="prediction files: png = uint16 at 4000/m, the original's (default); npy = float32 m")
    p.add_argument("--sparse", default=None, metavar="N,N,...",
                   help="sparse-depth experiment: run each method with only N random raw pixels per frame for "
                        "each N ('all' = every raw pixel), e.g. 20,100,500,2000,10000,all (default off)")
    p.add_argument("--paper", choices=sorted(PAPER_TABLES), default=None,
                   help="also write OUT/paper_TABLE.md/.csv with the paper's numbers beside ours (default none)")
    p.add_argument("--panels", type=int, default=0, help="example pictures for the first N frames (default 0)")
    p.add_argument("--overwrite", action="store_true",
                   help="remove the methods' earlier predictions and scores in OUT and predict again (also with other "
                        "settings or a rebuilt dataset; default: resume)")
    p.add_argument("--no-plots", action="store_true", help="skip the matplotlib plots (default: plot if installed)")
    p.add_argument("--quiet", action="store_true", help="no progress bars or notes (default: show them)")
    p.set_defaults(func=run)
