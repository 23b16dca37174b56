"""`depthfill train CONFIG.yaml [--resume] [--out DIR]`: train a normal/boundary network."""
from __future__ import annotations

import json

from ..errors import InputError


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
    summary = train(cfg, out=args.out, resume=args.resume, quiet=args.quiet)
    final = summary.get("final_val") or {}
    print(json.dumps({"name": summary["name"], "iterations": summary["iterations"], "wall_s": summary["wall_s"],
                      "val_normals": final.get("normals")}, indent=1))
    return 0


def register(subparsers) -> None:
    p = subparsers.add_parser("train", help="train a normal/boundary network from a YAML config",
                              description="Train a normal/boundary network. Outputs (logs, checkpoints, "
                                          "model.pt) go to --out (default: runs/train/<config name>).")
    p.add_argument("config", help="YAML training config (configs/train/*.yaml; 'base:' inheritance)")
    p.add_argument("--resume", action="store_true", help="continue from OUT/last.pt (default: start fresh)")
    p.add_argument("--out", default=None, help="output folder (default: the config's out, else runs/train/NAME)")
    p.add_argument("--iterations", type=int, default=None, help="override train.iterations (default: the config's)")
    p.add_argument("--threads", type=int, default=None,
                   help="override train.threads, the torch CPU threads (default: the config's; 1 when another job "
                        "shares a 2-core machine)")
    p.add_argument("--quiet", action="store_true", help="no progress bar (default: show it)")
    p.set_defaults(func=run)
