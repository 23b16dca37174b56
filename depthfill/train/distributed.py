"""Data-parallel training under torchrun: ``torchrun --nproc_per_node N -m depthfill train CONFIG``.

torchrun starts N processes and sets RANK, LOCAL_RANK, WORLD_SIZE, MASTER_ADDR/PORT; :func:`setup` reads
them and joins the process group (gloo on the CPU, nccl on CUDA, one GPU per local rank). Without them
(``depthfill train`` alone) it returns :data:`SINGLE` and training is exactly the one-process loop.

How the work is split (the one-process run is the reference):
    * the batches: the deterministic BatchSampler still draws the *global* batch of ``train.batch_size``
      frames for step s (the same frames and augmentations whatever the world size); rank r keeps the r-th
      contiguous slice of ``batch_size / N`` frames (``BatchSampler.batch(step, part=(r, N))``);
    * the gradients: DistributedDataParallel averages them over the ranks, so one step moves the weights as
      one step on the global batch does, up to the loss's normalisation (a mean over each slice's valid
      pixels instead of the global batch's) and BatchNorm (statistics per slice on the CPU; SyncBatchNorm,
      the global batch's, on CUDA);
    * the rest is rank 0's: the logs (losses averaged over the ranks), validation, the checkpoints (written
      atomically; ``last.pt`` holds the unwrapped model, so ``--resume`` works with any world size, one
      process included), model.pt and summary.json.

Multi-node is torchrun's: ``torchrun --nnodes 2 --nproc_per_node 8 --rdzv-backend c10d
--rdzv-endpoint HOST:29500 -m depthfill train CONFIG`` on every node.
"""
from __future__ import annotations

import dataclasses
import os

import torch

from ..errors import InputError


@dataclasses.dataclass(frozen=True)
class DistContext:
    """Where this process stands: rank in [0, world_size), local_rank on its node, the backend."""

    rank: int = 0
    world_size: int = 1
    local_rank: int = 0
    backend: str | None = None

    @property
    def is_main(self) -> bool:
        return self.rank == 0

    @property
    def part(self) -> tuple[int, int] | None:
        """(rank, world_size) for BatchSampler.batch, None when alone."""
        return (self.rank, self.world_size) if self.world_size > 1 else None


SINGLE = DistContext()


def setup(device: torch.device, *, batch_size: int) -> tuple[DistContext, torch.device]:
    """Join torchrun's process group when WORLD_SIZE > 1 (else SINGLE, device unchanged).

    Returns the context and the device of this rank (``cuda:LOCAL_RANK`` on CUDA). InputError when the
    global ``batch_size`` does not split evenly over the ranks."""
    world = int(os.environ.get("WORLD_SIZE", "1"))
    if world <= 1:
        return SINGLE, device
    import torch.distributed as dist

    rank, local = int(os.environ["RANK"]), int(os.environ.get("LOCAL_RANK", "0"))
    if batch_size % world:
        raise InputError(f"train.batch_size {batch_size} (the global batch) must be a multiple of the "
                         f"{world} processes")
    if device.type == "cuda":
        device = torch.device("cuda", local)
        torch.cuda.set_device(device)
    backend = "nccl" if device.type == "cuda" else "gloo"
    if not dist.is_initialized():
        dist.init_process_group(backend, device_id=device if device.type == "cuda" else None)
    return DistContext(rank, world, local, backend), device


def wrap(model: torch.nn.Module, ctx: DistContext, device: torch.device) -> torch.nn.Module:
    """The module to call in the training step: DDP around ``model`` (which stays the one to save)."""
    if ctx.world_size <= 1:
        return model
    from torch.nn.parallel import DistributedDataParallel as DDP

    if device.type == "cuda":
        model = torch.nn.SyncBatchNorm.convert_sync_batchnorm(model)  # in place for the BN modules' params
        return DDP(model, device_ids=[device.index])
    return DDP(model)


def mean_over_ranks(values: dict[str, float], ctx: DistContext) -> dict[str, float]:
    """The ranks' average of each value (the same keys on every rank)."""
    if ctx.world_size <= 1 or not values:
        return values
    import torch.distributed as dist

    keys = sorted(values)
    t = torch.tensor([float(values[k]) for k in keys], dtype=torch.float64)
    if ctx.backend == "nccl":
        t = t.cuda()
    dist.all_reduce(t)
    mean = {k: float(v) / ctx.world_size for k, v in zip(keys, t.cpu().tolist())}
    return {k: mean[k] for k in values}  # the caller's order (the CSV columns)


def barrier(ctx: DistContext) -> None:
    if ctx.world_size > 1:
        import torch.distributed as dist

        dist.barrier()


def cleanup(ctx: DistContext) -> None:
    if ctx.world_size > 1:
        import torch.distributed as dist

        if dist.is_initialized():
            dist.destroy_process_group()


class NullLog:
    """Stands in for a CSV log on ranks other than 0."""

    def write(self, row: dict) -> None:
        pass


def torchrun_command(nproc: int, argv: list[str]) -> list[str]:
    """The command line that runs ``depthfill ARGV`` on ``nproc`` local processes (torchrun --standalone)."""
    import sys

    return [sys.executable, "-m", "torch.distributed.run", "--standalone", "--nproc_per_node", str(int(nproc)),
            "-m", "depthfill", *argv]
