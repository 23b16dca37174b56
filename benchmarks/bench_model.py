"""Inference time of the normal/boundary networks: median ms per 320x256 image, batch size 1.

Usage (from the repository root):
    .venv/bin/python benchmarks/bench_model.py [--checkpoint PATH] [--arch compact paper] [--repeats 20]
        [--threads 2] [--json OUT]

Each network's line also gives its convolution FLOPs at 320x256 and the rate its forward achieves (those FLOPs
over the "network" time), beside the rate of a 2048x2048 fp32 matmul with the same threads (median of the
repeats), to compare CPUs.

Times the network forward alone (input already 320x256) and Predictor.predict end to end (uint8 in,
resized numpy out, here for a 320x256 image so no resizing) in fp32 (channels_last) and bf16 autocast where
the CPU supports it. "plain" is the trained module itself, "network" the inference copy prediction runs
(depthfill.model.inference: BatchNorm folded, fused convolution + ReLU), timed round-robin in one run. Without --checkpoint the bundled default model is used for compact if present,
else random weights (time does not depend on the weights).
"""
from __future__ import annotations

import argparse
import sys
import json
import statistics
import time

import numpy as np
import torch

from depthfill.model.device import cpu_summary
from depthfill.model import DEFAULT_CHECKPOINT, ModelConfig, Predictor, bf16_supported, build_model, count_parameters
from _args import positive_int, run_script


def _round_robin_ms(fns: dict, repeats: int, warmup: int = 3) -> dict:
    """Median ms of each function, called in turn so machine noise hits them alike."""
    for fn in fns.values():
        for _ in range(warmup):
            fn()
    times: dict = {k: [] for k in fns}
    for _ in range(repeats):
        for k, fn in fns.items():
            t = time.perf_counter()
            fn()
            times[k].append(1e3 * (time.perf_counter() - t))
    return {k: statistics.median(v) for k, v in times.items()}


def conv_flops(model: torch.nn.Module, x: torch.Tensor) -> int:
    """Floating-point operations (2 per multiply-add) of ``model``'s Conv2d layers on input ``x``, by forward
    hooks: 2 * C_in / groups * k_h * k_w * C_out * H_out * W_out per layer."""
    total = [0]

    def hook(m, _inp, out):
        kh, kw = m.kernel_size
        total[0] += 2 * (m.in_channels // m.groups) * kh * kw * out.numel()

    handles = [m.register_forward_hook(hook) for m in model.modules() if isinstance(m, torch.nn.Conv2d)]
    try:
        with torch.no_grad():
            model(x)
    finally:
        for h in handles:
            h.remove()
    return total[0]


def matmul_gflops(repeats: int, n: int = 2048) -> float:
    """The median fp32 rate of an n x n matmul, GFLOP/s (torch's current thread count)."""
    a, b = torch.randn(n, n), torch.randn(n, n)
    ms = _round_robin_ms({"mm": lambda: a @ b}, repeats)["mm"]
    return 2 * n ** 3 / (ms * 1e-3) / 1e9


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--checkpoint", default=None, help="checkpoint to time (default: bundled compact, if any)")
    ap.add_argument("--arch", nargs="+", default=["compact"], help="architectures (default: compact)")
    ap.add_argument("--repeats", type=positive_int, default=20, help="timed runs (default 20)")
    ap.add_argument("--threads", type=positive_int, default=2, help="torch threads (default 2)")
    ap.add_argument("--json", default=None, help="also write results to this file")
    a = ap.parse_args(argv)
    torch.set_num_threads(a.threads)
    color = np.random.default_rng(0).integers(0, 256, (256, 320, 3), dtype=np.uint8)
    precisions = ["fp32"] + (["bf16"] if bf16_supported() else [])
    gflops = matmul_gflops(a.repeats)
    print(f"fp32 matmul (2048x2048, {a.threads} threads): {gflops:.0f} GFLOP/s")
    rows = []
    for arch in a.arch:
        path = a.checkpoint if a.checkpoint else (DEFAULT_CHECKPOINT if arch == "compact" and DEFAULT_CHECKPOINT.is_file() else None)
        for prec in precisions:
            if path:
                pred = Predictor.load(path, precision=prec)
            else:
                cfg = ModelConfig(arch=arch)
                pred = Predictor(build_model(cfg), cfg, precision=prec)
            x = torch.randn(1, pred.config.in_channels, 256, 320)
            xc = x.contiguous(memory_format=torch.channels_last)

            def plain(pred=pred, xc=xc):
                with torch.no_grad(), torch.autocast("cpu", dtype=torch.bfloat16, enabled=pred.bf16):
                    return pred.model(xc)

            t = _round_robin_ms({"plain": plain, "network": lambda pred=pred, x=x: pred.forward(x),
                                 "predict": lambda pred=pred: pred.predict(color)}, a.repeats)
            row = {"arch": pred.config.arch, "params": count_parameters(pred.model), "precision": prec,
                   "batch": 1, "size": "320x256", "threads": a.threads, "plain_ms": round(t["plain"], 1),
                   "network_ms": round(t["network"], 1), "predict_ms": round(t["predict"], 1),
                   "checkpoint": str(path) if path else None}
            flops = conv_flops(pred.model, x)
            row.update(conv_gflops=round(flops / 1e9, 2), achieved_gflops_per_s=round(flops / t["network"] / 1e6, 1))
            rows.append(row)
            print(f"{row['arch']:8s} {row['params'] / 1e6:5.1f}M  {prec}  plain {t['plain']:7.1f} ms  network "
                  f"{t['network']:7.1f} ms ({t['plain'] / t['network']:.2f}x)  predict {t['predict']:7.1f} ms  "
                  f"(median of {a.repeats}, batch 1, 320x256, {a.threads} threads); {flops / 1e9:.2f} GFLOPs, "
                  f"{row['achieved_gflops_per_s']:.0f} GFLOP/s")
    cpu = cpu_summary()
    print(f"CPU: {cpu['cpu']} ({cpu['capability']}, bf16 {'yes' if cpu['bf16'] else 'no'})")
    if a.json:
        with open(a.json, "w") as fh:
            json.dump({"cpu": cpu, "matmul_gflops": round(gflops, 1), "rows": rows}, fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(run_script(main))
