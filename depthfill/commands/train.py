"""`depthfill train CONFIG.yaml [--resume] [--out DIR]`: train a normal/boundary network."""
from __future__ import annotations

import argparse
import json
import sys

from ..errors import InputError


EXAMPLES = """examples:
  # the toy-scene config end to end in seconds, then one stage of a kitchen recipe and a 50-step smoke run of it
  depthfill train configs/train/debug.yaml --out runs/train/debug
  depthfill train configs/train/compact_7scenes.yaml
  depthfill train configs/train/compact_7scenes.yaml --iterations 50 --out runs/train/smoke
  # the bundled compact.pt: the configs its depthfill/assets/models/MANIFEST.json lists, one after the other
  # continue an interrupted run; train on a GPU
  depthfill train configs/train/compact_7scenes.yaml --resume
  depthfill train configs/train/compact_7scenes.yaml --device cuda
  # data-parallel: 2 local processes (gloo on the CPU, nccl on GPUs), or torchrun itself, any number of nodes
  depthfill train configs/train/compact_7scenes.yaml --nproc 2
  torchrun --nproc_per_node 8 -m depthfill train configs/train/compact_7scenes.yaml --device cuda
"""


def _run_torchrun(args) -> int:
    """--nproc N: the same command under torchrun (N local processes, data-parallel)."""
    import subprocess

    from ..train.distributed import torchrun_command

    argv = (["train", args.config] + (["--resume"] if args.resume else []) + (["--overwrite"] if args.overwrite else [])
            + (["--quiet"] if args.quiet else []))
    for flag, value in (("--out", args.out), ("--iterations", args.iterations), ("--threads", args.threads),
                        ("--device", args.device)):
        if value is not None:
            argv += [flag, str(value)]
    return subprocess.call(torchrun_command(args.nproc, argv))


def run(args) -> int:
    from ..train import load_config, train
    from ..train.loop import _check_out, output_folder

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
    if args.resume and args.overwrite:
        raise InputError("give --resume (continue the run in --out) or --overwrite (start it over), not both")
    out = output_folder(cfg, args.out)
    if args.nproc is not None and "WORLD_SIZE" not in __import__("os").environ:
        # what every rank would refuse, said once here before torchrun starts them
        if args.nproc < 1:
            raise InputError("--nproc must be >= 1")
        if cfg["train"]["batch_size"] % args.nproc:
            raise InputError(f"train.batch_size {cfg['train']['batch_size']} is the global batch and must split "
                             f"evenly over --nproc {args.nproc} processes")
        if _check_out(out, cfg, resume=args.resume, overwrite=args.overwrite) is not None:
            return 0  # a complete run: nothing to do
        return _run_torchrun(args)
    existed = out.is_dir()

    def last_checkpoint():
        try:
            st = (out / "last.pt").stat()
        except OSError:
            return None
        return st.st_ino, st.st_mtime_ns
    earlier = last_checkpoint() if args.overwrite else None
    try:
        summary = train(cfg, out=out, resume=args.resume, overwrite=args.overwrite, quiet=args.quiet,
                        device=args.device)
    except KeyboardInterrupt:
        if earlier is not None and last_checkpoint() == earlier:
            print(f"\n[train] interrupted before the new run's first checkpoint: {out} holds the earlier run as it "
                  "was (--overwrite starts over again)", file=sys.stderr)
        elif (out / "last.pt").is_file():
            print(f"\n[train] interrupted: {out}/last.pt holds the last checkpoint (one every train.ckpt_every = "
                  f"{cfg['train']['ckpt_every']} steps); the same command with --resume continues from it",
                  file=sys.stderr)
        raise
    except InputError:
        if not existed and out.is_dir() and not any(out.iterdir()):
            out.rmdir()  # nothing of a run that failed before its first file
        raise
    if int(__import__("os").environ.get("RANK", "0")) != 0:  # torchrun: rank 0 reports
        return 0
    final = summary.get("final_val") or {}
    # the validation of the heads the network has: normals (median angles) or, for a depth network, its depth
    heads = {f"val_{k}": final[k] for k in ("normals", "depth")
             if final.get(k) and (final[k].get("all") or {}).get("n", 1)}  # (a depth network scores no normals)
    print(json.dumps({"name": summary["name"], "iterations": summary["iterations"], "wall_s": summary["wall_s"],
                      **(heads or {"val_normals": None})}, indent=1))
    model = out / "model.pt"
    if model.is_file():  # what to do with it (docs/model.md, "Training on your own recording")
        print(f"[train] the network: {model} (best validation: {out / 'best.pt'}); judge it in a room it never saw: "
              f"depthfill benchmark --dataset OTHER_ROOM --split train --methods smooth,ours:checkpoint={model} --out "
              f"OUT; use it: depthfill complete --model {model} ...", file=sys.stderr)
    return 0


def register(subparsers) -> None:
    p = subparsers.add_parser("train", help="train a normal/boundary network from a YAML config",
                              description="Train a normal/boundary network. Outputs (logs, checkpoints, "
                                          "model.pt) go to --out (default: runs/train/<config name>).",
                              epilog=EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("config", help="YAML training config (configs/train/*.yaml; 'base:' inheritance)")
    p.add_argument("--resume", action="store_true",
                   help="continue the run in OUT from its last.pt (its config may change only in how long it runs "
                        "and how it logs); default: start a new run, in a folder that holds none")
    p.add_argument("--overwrite", action="store_true", help="start over in an OUT that holds a run (its files are "
                                                              "replaced)")
    p.add_argument("--out", default=None, help="output folder (default: the config's out, else runs/train/NAME)")
    p.add_argument("--iterations", type=int, default=None, help="override train.iterations (default: the config's)")
    p.add_argument("--threads", type=int, default=None,
                   help="override train.threads, the torch CPU threads (default: the config's; 1 when another job "
                        "shares a 2-core machine)")
    p.add_argument("--device", default="cpu", choices=("auto", "cpu", "cuda"),
                   help="where to train: cpu (default), cuda, or auto = CUDA when torch sees a GPU")
    p.add_argument("--quiet", action="store_true",
                   help="no progress bar or validation lines (default: the config's train.progress for the bar)")
    p.add_argument("--nproc", type=int, default=None, metavar="N",
                   help="train data-parallel on N local processes (runs torchrun --standalone --nproc_per_node N; "
                        "train.batch_size stays the global batch). Several machines: torchrun --nnodes ... "
                        "-m depthfill train CONFIG (docs/scaling.md)")
    p.set_defaults(func=run)
