"""Score networks on a room they never saw: normals (all pixels / raw holes), boundaries, and completion of the
unobserved pixels against Smooth and TGV, per room, with and without scene adaptation and the reliability rule.

A dataset is one room built by `depthfill make-dataset fuse` (D* rendered from the room's fused mesh). Methods
(comma-separated ``--methods``):

    smooth, tgv                      the baselines
    ours                             the network + the paper's energy (hole tangent scale 1, set explicitly)
    ours+rel                         ... with the reliability-weighted tangent term (hole_reliability=True)
    ours+holeX                       ... with the tangent weight at missing pixels x X
    ours+bandF                       ... with no tangent term at the missing pixels within F x the image width of the
                                     image's edge (border_band=F; ours+hole0.1+band0.05 = complete()'s default)
    ours+adaptK[+rel]                the network adapted to each frame for K Adam steps first (a fresh copy per frame)
    ours+adaptdecK                   ... its decoder and heads only (the encoder's features computed once)
    ours+onlineK[+rel]               adapted online along the room's frames in order, K steps per frame
    ours+seqS[+adaptK]               the network adapted first to all the split's frames for S steps (raw depth only,
                                     adapt_to_sequence), then used as is or adapted per frame
    oracle                           the solve fed the true normals and boundaries (an upper bound)
    oraclen[+adaptK]                 the true normals with the network's boundaries (which of the two limits)
    oracleb[+adaptK]                 the network's normals with the true boundaries

    .venv/bin/python benchmarks/heldout_rooms.py --model runs/train/rooms_holdout_fr1/model.pt \\
        --data runs/data/tum-fr1-rpy --split train --every 6 --methods smooth,tgv,ours,ours+rel,ours+adapt20 \\
        --out out/heldout/fr1.json

Writes a JSON (pooled metrics per method, per-frame Rel) and prints a markdown table. The unobserved pixels are
those with D* > 0 and raw depth 0 (the paper's protocol); Rel = median |D - D*| / D*, RMSE = the true RMSE.
"""
from __future__ import annotations

import argparse
import sys
import copy
import json
import time
from pathlib import Path

import numpy as np
import torch

from depthfill._sampling import evenly_spaced
from depthfill.io.atomic import write_text
from depthfill.model import Predictor
from depthfill.core import adapt_width
from depthfill.model.adapt import adapt_predictor, adapt_to_sequence
from depthfill.model.device import cpu_summary
from depthfill.model.predictor import predict_frame
from depthfill.pipeline import complete
from depthfill.train.data import DatasetFrames
from depthfill.train.metrics import BoundaryAccumulator, NormalAccumulator, depth_metrics
from heldout_table import completion_table  # benchmarks/, beside this script
from _args import positive_int, run_script


class Cached:
    """A predictor stand-in that returns one stored prediction (so every solve variant reuses it)."""

    def __init__(self, pred: dict) -> None:
        self.pred = pred

    def predict(self, color, depth=None, **kw) -> dict:
        return self.pred


def parse_method(name: str) -> dict:
    parts = name.split("+")
    spec = {"name": name, "base": parts[0], "adapt": 0, "online": 0, "rel": False, "hole": 1.0, "band": 0.0,
            "seq": 0}
    for p in parts[1:]:
        if p == "rel":
            spec["rel"] = True
        elif p.startswith("seq"):
            spec["seq"] = int(p[3:])
        elif p.startswith("adaptdec"):  # the decoder and heads alone (adapt_predictor(layers="decoder"))
            spec["adapt"], spec["layers"] = int(p[8:]), "decoder"
        elif p.startswith("adapt"):
            spec["adapt"] = int(p[5:])
        elif p.startswith("online"):
            spec["online"] = int(p[6:])
        elif p.startswith("hole"):
            spec["hole"] = float(p[4:])
        elif p.startswith("band"):
            spec["band"] = float(p[4:])
        else:
            raise SystemExit(f"unknown method part {p!r} in {name!r}")
    if spec["base"] not in ("ours", "smooth", "tgv", "oracle", "oraclen", "oracleb"):
        raise SystemExit(f"unknown method {spec['base']!r}")
    return spec


def network_key(spec: dict) -> str:
    if spec["adapt"]:
        key = f"adapt{'dec' if spec.get('layers') == 'decoder' else ''}{spec['adapt']}"
    elif spec["online"]:
        key = f"online{spec['online']}"
    else:
        key = "base"
    return key + f"+seq{spec['seq']}" if spec["seq"] else key


def uses_network(spec: dict) -> bool:
    return spec["base"] in ("ours", "oraclen", "oracleb")


def _width(arg: str, config):
    """--adapt-width / --seq-width: pixels, "auto" (complete()'s adaptation width) or "native" (None)."""
    if arg == "auto":
        return adapt_width(config)
    return None if arg == "native" else int(arg)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--model", required=True, help="checkpoint")
    ap.add_argument("--data", required=True, help="dataset folder (one room)")
    ap.add_argument("--split", default="train", help="split (default train: all frames of a held-out room)")
    ap.add_argument("--every", type=positive_int, default=1, help="every Nth frame (default 1)")
    ap.add_argument("--methods", default="smooth,tgv,ours,ours+rel,ours+adapt20,ours+adapt20+rel")
    ap.add_argument("--lr", type=float, default=3e-4, help="per-frame adaptation learning rate")
    ap.add_argument("--adapted-boundaries", choices=("base", "adapted"), default="base",
                    help="boundaries of an adapted network: the unadapted network's (default) or its own")
    ap.add_argument("--adapt-boundary-weight", type=float, default=0.0,
                    help="adaptation's raw-depth-jump boundary term weight (default 0: normals only)")
    ap.add_argument("--seq-lr", type=float, default=1e-3, help="+seqS: the learning rate at the first step")
    ap.add_argument("--seq-lr-final", type=lambda v: None if v == "none" else float(v), default=1e-4,
                    help="+seqS: ... at the last step, along a cosine ('none': --seq-lr throughout); the defaults "
                         "are adapt_to_sequence's")
    ap.add_argument("--seq-max-frames", type=positive_int, default=10 ** 6,
                    help="+seqS: fit to at most this many of the split's frames, evenly spaced (default: all; "
                         "--adapt-sequence uses 200)")
    ap.add_argument("--seq-seed", type=int, default=0,
                    help="+seqS: the seed of the frames each step draws (default 0, adapt_to_sequence's)")
    ap.add_argument("--adapt-width", default="auto",
                    help="width (px) of the images the per-frame adaptation's steps see: auto = complete()'s "
                         "(depthfill.core.adapt_width: 224 for the 320-wide networks), native = the network's")
    ap.add_argument("--seq-width", default="native",
                    help="+seqS: the same for the sequence fit: native (default, adapt_to_sequence's) or pixels")
    ap.add_argument("--threads", type=positive_int, default=1)
    ap.add_argument("--out", default=None, help="JSON output (default: print only)")
    args = ap.parse_args(argv)
    torch.set_num_threads(args.threads)

    frames = DatasetFrames(args.data, args.split)
    idx = list(range(0, len(frames), max(1, args.every)))
    specs = [parse_method(m) for m in args.methods.split(",") if m]
    base = Predictor.load(args.model)
    width, seq_width = (_width(w, base.config) for w in (args.adapt_width, args.seq_width))
    nets = sorted({network_key(s) for s in specs if uses_network(s)} | {"base"}, key=lambda k: k != "base")
    sources = {"": base}
    seq_seconds = {}
    for S in sorted({s["seq"] for s in specs if s["seq"]}):
        t = time.perf_counter()
        n = len(frames)  # at most --seq-max-frames of them, evenly spaced, as Completer.adapt_to_sequence takes
        pick = evenly_spaced(n, args.seq_max_frames)
        seq_frames = [(g["color"], np.asarray(g["raw_depth"], np.float32), g["intrinsics"])
                      for g in (frames[int(i)] for i in pick)]
        sources[f"seq{S}"], seq_info = adapt_to_sequence(base, seq_frames, steps=S, lr=args.seq_lr,
                                                         lr_final=args.seq_lr_final,
                                                         boundary_weight=args.adapt_boundary_weight,
                                                         seed=args.seq_seed, width=seq_width)
        seq_seconds[f"seq{S}"] = time.perf_counter() - t
        print(f"sequence adaptation, {S} steps on {len(seq_frames)} frames: {seq_seconds[f'seq{S}']:.0f} s, "
              f"loss {seq_info.losses[0]:.3f} -> {np.mean(seq_info.losses[-10:]):.3f}", flush=True)
    online = {k: (copy.deepcopy(base), None) for k in nets if k.startswith("online")}
    nacc = {k: NormalAccumulator() for k in nets}
    bacc = {k: BoundaryAccumulator() for k in nets}
    parts = {s["name"]: ([], [], []) for s in specs}
    per_frame = {s["name"]: [] for s in specs}
    net_seconds = {k: [] for k in nets}
    t_start = time.perf_counter()
    for j, i in enumerate(idx):
        f = frames[i]
        color, raw, gt, K = f["color"], np.asarray(f["raw_depth"], np.float32), f["depth"], f["intrinsics"]
        if not np.any(raw > 0):
            continue
        preds = {}
        for k in nets:
            t = time.perf_counter()
            net = sources[k.split("+")[1] if "+" in k else ""]
            if k.split("+")[0] == "base":
                p = net
            elif k.startswith("adapt"):
                dec = k.startswith("adaptdec")
                p, _ = adapt_predictor(net, color, raw, K, steps=int(k.split("+")[0][8 if dec else 5:]), lr=args.lr,
                                       boundary_weight=args.adapt_boundary_weight,
                                       layers="decoder" if dec else "all", width=width)
            else:
                if "+" in k:
                    raise SystemExit("online adaptation after sequence adaptation is not offered")
                p, opt = online[k]
                p, _ = adapt_predictor(p, color, raw, K, steps=int(k[6:]), lr=args.lr, inplace=True, optimizer=opt,
                                       width=width,
                                       boundary_weight=args.adapt_boundary_weight)
                online[k] = (p, p.adapt_optimizer)
            preds[k] = predict_frame(p, color, raw, K)
            if k.split("+")[0] != "base" and args.adapted_boundaries == "base":
                preds[k]["boundary_probs"] = preds["base"]["boundary_probs"]
            net_seconds[k].append(time.perf_counter() - t)
            nacc[k].add(preds[k]["normals"], np.asarray(f["normals"], np.float32), raw)
            bacc[k].add(preds[k]["boundary_probs"], f["boundaries"], gt > 0)
        m = gt > 0
        for s in specs:
            if s["base"] == "ours":
                res = complete(color, raw, K, predictor=Cached(preds[network_key(s)]), hole_reliability=s["rel"],
                               hole_tangent_scale=s["hole"], border_band=s["band"])
            elif s["base"].startswith("oracle"):  # the solve fed the true normals and/or boundaries
                lab = np.asarray(f["boundaries"])
                probs = np.stack([lab == 0, lab == 1, lab == 2], -1).astype(np.float32)
                normals = np.asarray(f["normals"], np.float32)
                if s["base"] == "oraclen":
                    probs = preds[network_key(s)]["boundary_probs"]
                elif s["base"] == "oracleb":
                    normals = preds[network_key(s)]["normals"]
                res = complete(color, raw, K, predictor=Cached({"normals": normals, "boundary_probs": probs}),
                               hole_reliability=s["rel"], hole_tangent_scale=s["hole"], border_band=s["band"])
            else:
                res = complete(color, raw, K, method=s["base"])
            d = res.depth
            p_, g_, u_ = parts[s["name"]]
            p_.append(d[m])
            g_.append(gt[m])
            u_.append((raw == 0)[m])
            um = m & (raw == 0)
            per_frame[s["name"]].append(float(np.median(np.abs(d[um] - gt[um]) / gt[um])) if um.any() else None)
        if (j + 1) % 10 == 0:
            print(f"[{j + 1}/{len(idx)}] {time.perf_counter() - t_start:.0f} s", flush=True)

    out = {"model": str(args.model), "data": str(args.data), "split": args.split, "frames": len(idx),
           "every": args.every, "normals": {k: nacc[k].result() for k in nets},
           "boundaries": {k: bacc[k].result() for k in nets},
           "network_seconds_median": {k: float(np.median(v)) for k, v in net_seconds.items() if v},
           "sequence_adaptation_seconds": seq_seconds, "cpu": cpu_summary(),  # the seconds depend on it
           "completion": {}, "per_frame_rel": per_frame}
    for name, (p_, g_, u_) in parts.items():
        p_, g_, u_ = np.concatenate(p_), np.concatenate(g_), np.concatenate(u_)
        out["completion"][name] = depth_metrics(p_, g_, u_)
    print(f"\n{args.data} ({args.split}, {len(idx)} frames)\n")
    for k in nets:
        n = out["normals"][k]
        b = out["boundaries"][k]["occlusion"]
        print(f"normals [{k}]: all {n['all']['median']:.1f} deg, holes {n['holes']['median']:.1f} deg; "
              f"occlusion P/R {b['precision']:.2f}/{b['recall']:.2f}; net {out['network_seconds_median'][k]:.2f} s")
    print("\n" + "\n".join(completion_table(out)))
    if args.out:
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        write_text(Path(args.out), json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(run_script(main))
