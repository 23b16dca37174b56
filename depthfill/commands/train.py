"""`depthfill train CONFIG.yaml [--resume] [--out DIR]`: train a normal/boundary network."""
from __future__ import annotations

import argparse
import json

from ..errors import InputError


EXAMPLES = """examples:
  # the bundled model's recipe, on the CPU (a few hours), then a quick 50-iteration smoke run
  depthfill train configs/train/compact_7scenes.yaml
  depthfill train configs/train/compact_7scenes.yaml --iterations 50 --out runs/train/smoke
  # continue an interrupted run; train on a GPU
  depthfill train configs/train/compact_7scenes.yaml --resume
  depthfill train configs/train/compact_7scenes.yaml --device cuda
"""


def run(args) -> int:
    from ..train import load_config, train

    overrides = {}
    if args.iterations is not None:
        if args.iterations < 1:
            raise InputError("--iterations must be >= 1")
        overrides.setdefault("train", {})["iterations"] = args.iterations
    if args.threads is not None:
        if args.threads < 1:
            raise InputError("--threads must be >= 1")
        overrides.setdefault("train", {})["threads"] = args.threads
    cfg = load_config(args.config, overrides)
    summary = train(cfg, out=args.out, resume=args.resume, quiet=args.quiet, device=args.device)
    final = summary.get("final_val") or {}
    print(json.dumps({"name": summary["name"], "iterations": summary["iterations"], "wall_s": summary["wall_s"],
                      "val_normals": final.get("normals")}, indent=1))
    return 0


def register(subparsers) -> None:
    p = subparsers.add_parser("train", help="train a normal/boundary network from a YAML config",
                              description="Train a normal/boundary network. Outputs (logs, checkpoints, "
                                          "model.pt) go to --out (default: runs/train/<config name>).",
                              epilog=EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("config", help="YAML training config (configs/train/*.yaml; 'base:' inheritance)")
    p.add_argument("--resume", action="store_true", help="continue from OUT/last.pt (default: start fresh)")
    p.add_argument("--out", default=None, help="output folder (default: the config's out, else runs/train/NAME)")
    p.add_argument("--iterations", type=int, default=None, help="override train.iterations (default: the config's)")
    p.add_argument("--threads", type=int, default=None,
                   help="override train.threads, the torch CPU threads (default: the config's; 1 when another job "
                        "shares a 2-core machine)")
    p.add_argument("--device", default="cpu", choices=("auto", "cpu", "cuda"),
                   help="where to train: cpu (default), cuda, or auto = CUDA when torch sees a GPU")
    p.add_argument("--quiet", action="store_true", help="no progress bar (default: show it)")
    p.set_defaults(func=run)
