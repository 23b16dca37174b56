"""Where the per-item work of the folder commands runs: ``local`` (a process pool on this machine, the default)
or ``ray`` (actors on a Ray cluster: this machine's own, or an existing one at ``address``).

Both engines run the *same* worker function on the *same* jobs, so their outputs are identical; only the
scheduling differs. A worker is set up once (``initializer(*initargs)``: threads, the network) and then runs
job after job::

    for i, ok, value in map_jobs(do_frame, jobs, engine="ray", workers=4, initializer=init, initargs=(...)):
        ...   # i: the job's index; ok False: value is the exception (the worker died ``retries + 1`` times)

Ray is an optional extra (``pip install 'depthfill[ray]'``); without it ``engine="ray"`` raises InputError
saying so. Fault tolerance on Ray: each worker is an actor restarted when its process dies (any number of
times); the jobs it held are retried on the restarted actor up to ``retries`` times, then reported failed
(ok False), so one frame that kills every worker it lands on (out of memory) cannot stall a run.
"""
from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Callable, Iterator, Sequence

from .errors import InputError

ENGINES = ("local", "ray")
RAY_MISSING = ("--engine ray needs Ray, an optional extra: pip install 'depthfill[ray]' "
               "(or pip install 'ray[data]>=2.40')")


def require_ray():
    """The ``ray`` module; InputError with the install command when it is not installed."""
    try:
        import ray
    except ImportError:
        raise InputError(RAY_MISSING) from None
    return ray


@contextlib.contextmanager
def ray_session(*, address: str | None = None, num_cpus: int | None = None, **init_kwargs):
    """A connected Ray: the one already initialised in this process (left running), else ``ray.init`` at
    ``address`` (an existing cluster: "auto", "ray://HOST:10001", "HOST:6379") or, without one, a private
    local cluster of ``num_cpus`` CPUs, shut down on exit."""
    ray = require_ray()
    if ray.is_initialized():
        yield ray
        return
    kw = dict(include_dashboard=False, log_to_driver=True, configure_logging=True, logging_level="warning")
    if address:
        kw["address"] = address
    elif not os.environ.get("RAY_ADDRESS"):  # (set by `ray job submit`, KubeRay: ray.init joins that cluster,
        # where num_cpus may not be given)
        kw["num_cpus"] = num_cpus
    kw.update(init_kwargs)
    try:
        ray.init(**kw)
    except ConnectionError as exc:
        raise InputError(f"--address {address}: cannot connect to a Ray cluster ({exc})") from None
    try:
        yield ray
    finally:
        ray.shutdown()


class _Worker:
    """A Ray actor: set up once, then runs jobs (module-level functions, pickled by reference)."""

    def __init__(self, initializer, initargs) -> None:
        os.environ.setdefault("OMP_NUM_THREADS", "1")
        if initializer is not None:
            initializer(*initargs)

    def pid(self) -> int:
        return os.getpid()

    def run(self, fn, job):
        return fn(job)


def map_jobs(fn: Callable, jobs: Sequence, *, engine: str = "local", workers: int = 2,
             initializer: Callable | None = None, initargs: tuple = (), address: str | None = None,
             retries: int = 3, on_start: Callable | None = None) -> Iterator[tuple[int, bool, object]]:
    """Run ``fn(job)`` for every job; yields ``(index, ok, result or exception)`` as jobs finish.

    Args:
        fn: a module-level function (it is pickled by reference); its own errors should be returned, not raised.
        jobs: picklable job objects.
        engine: "local" (``workers`` processes, or this process when workers is 1; results in job order)
            or "ray" (``workers`` actors of 1 CPU each; results in completion order).
        initializer, initargs: run once in each worker before its first job.
        address: Ray only: the cluster to join (default: the running one in this process, else a new local
            one with ``workers`` CPUs).
        retries: Ray only: how many times a job is retried when its worker process dies.
        on_start: Ray only: called with the list of actor handles once they exist (tests use it to kill one).
    """
    if engine not in ENGINES:
        raise InputError(f"--engine must be one of {', '.join(ENGINES)}, got {engine!r}")
    if workers < 1:
        raise InputError(f"--workers must be >= 1, got {workers}")
    if engine == "ray":
        yield from _map_ray(fn, jobs, workers=workers, initializer=initializer, initargs=initargs,
                            address=address, retries=retries, on_start=on_start)
        return
    if workers <= 1 or len(jobs) <= 1:
        if initializer is not None:
            initializer(*initargs)
        for i, job in enumerate(jobs):
            yield i, True, fn(job)
        return
    import multiprocessing as mp

    with mp.get_context("spawn").Pool(workers, initializer=initializer, initargs=initargs) as pool:
        for i, res in enumerate(pool.imap(fn, jobs)):
            yield i, True, res


def _map_ray(fn, jobs, *, workers, initializer, initargs, address, retries, on_start):
    if not jobs:
        return
    with ray_session(address=address, num_cpus=workers) as ray:
        from ray.exceptions import RayActorError, RayTaskError

        Actor = ray.remote(num_cpus=1, max_restarts=-1, max_task_retries=int(retries))(_Worker)
        # an actor the cluster cannot place never starts, and the jobs handed to it would wait for ever: at most
        # as many actors as the cluster has CPUs
        cpus = int(ray.cluster_resources().get("CPU", workers) or workers)
        if workers > cpus:
            print(f"[ray] --workers {workers}: the cluster has {cpus} CPUs, so {cpus} workers run", file=sys.stderr)
        actors = [Actor.remote(initializer, initargs) for _ in range(max(1, min(workers, cpus, len(jobs))))]
        if on_start is not None:
            on_start(actors)
        # two jobs in flight per actor: the next one is already there when one ends (no idle round trip)
        depth = 2
        pending: dict = {}
        queue = list(range(len(jobs)))[::-1]
        load = {k: 0 for k in range(len(actors))}

        def submit(k: int) -> None:
            i = queue.pop()
            pending[actors[k].run.remote(fn, jobs[i])] = (i, k)
            load[k] += 1

        for _ in range(depth):
            for k in range(len(actors)):
                if queue:
                    submit(k)
        try:
            while pending:
                done, _ = ray.wait(list(pending), num_returns=1)
                ref = done[0]
                i, k = pending.pop(ref)
                load[k] -= 1
                try:
                    yield i, True, ray.get(ref)
                except (RayActorError, RayTaskError) as exc:  # the worker died retries + 1 times
                    yield i, False, exc
                if queue:
                    submit(k)
        finally:
            for a in actors:
                ray.kill(a, no_restart=True)
