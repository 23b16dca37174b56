"""Where the per-item work of the folder commands runs: ``local`` (a process pool on this machine, the default)
or ``ray`` (actors on a Ray cluster: this machine's own, or an existing one at ``address``).

Both engines run the *same* worker function on the *same* jobs, so their outputs are identical; only the
scheduling differs. A worker is set up once (``initializer(*initargs)``: threads, the network) and then runs
job after job::

    for i, ok, value in map_jobs(do_frame, jobs, engine="ray", workers=4, initializer=init, initargs=(...)):
        ...   # i: the job's index; ok False: value is the exception (WorkerDied, WorkerStartError, or fn's own)

Ray is an optional extra (``pip install 'depthfill[ray]'``); without it ``engine="ray"`` raises InputError
saying so. Fault tolerance, the same on both engines: a job whose worker process dies (out of memory, a crash)
is run again on a new worker, up to ``retries`` more times, then reported failed (``WorkerDied``), so one frame
that kills every worker it lands on cannot stall a run. Only the job that was running when a worker died is
charged: the jobs waiting behind it are put back without a count (the local pool, which cannot tell which of its
jobs killed it, runs them one at a time until it knows). A worker whose initializer fails raises
``WorkerStartError`` from every job instead of being restarted for ever.
"""
from __future__ import annotations

import contextlib
import os
import socket
import sys
from collections import deque
from collections.abc import Callable, Iterator, Sequence

from .errors import InputError

ENGINES = ("local", "ray")
RAY_MISSING = ("{what} needs Ray, an optional extra: pip install 'depthfill[ray]' "
               "(or pip install 'ray[data]>=2.40')")
RAY_CLIENT_MISSING = ("a ray:// address needs the Ray Client: pip install 'depthfill[ray-client]' "
                      "(or pip install 'ray[client]'); or give the cluster's GCS address HOST:6379 instead")
CONNECT_TIMEOUT_S = 10.0
IN_FLIGHT = 2  # jobs handed to each worker at a time: the next one is already there when one ends


class WorkerDied(RuntimeError):
    """A job whose worker process died each of the ``attempts`` times it ran it (out of memory, a crash)."""

    def __init__(self, attempts: int) -> None:
        super().__init__(f"its worker died {attempts} time{'s' if attempts != 1 else ''}")
        self.attempts = attempts


class WorkerStartError(RuntimeError):
    """A worker's initializer failed (its network, its threads): raised by every job given to it, with the
    reason as the message."""


def require_ray(what: str = "--engine ray"):
    """The ``ray`` module; InputError with the install command when it is not installed (``what`` needs it: the
    command's flag, or the Python function called)."""
    try:
        import ray
    except ImportError:
        raise InputError(RAY_MISSING.format(what=what)) from None
    return ray


def check_ray(address: str | None) -> None:
    """Before a command changes any folder for ``--engine ray``: Ray is installed (:func:`require_ray`) and
    ``address`` answers (:func:`check_address`); InputError otherwise."""
    require_ray()
    check_address(address)


def check_address(address: str | None, *, timeout: float = CONNECT_TIMEOUT_S) -> None:
    """Fail fast (InputError) on a Ray ``address`` nothing answers at: ``HOST:PORT`` is tried with one TCP
    connection of at most ``timeout`` seconds (``ray.init`` retries such an address for ever); a ``ray://``
    address needs the Ray Client package. None, "auto" and "local" are left to ``ray.init``."""
    if not address or address in ("auto", "local"):
        return
    if address.startswith("ray://"):
        try:
            import grpc  # noqa: F401 - what ray[client] adds
        except ImportError:
            raise InputError(f"--address {address}: {RAY_CLIENT_MISSING}") from None
        return
    host, sep, port = address.rpartition(":")
    if not sep or not port.isdigit() or not host:
        raise InputError(f"--address must be 'auto', HOST:PORT (e.g. 10.0.0.5:6379) or ray://HOST:10001, "
                         f"got {address!r}")
    try:
        with socket.create_connection((host.strip("[]"), int(port)), timeout=timeout):
            pass
    except OSError as exc:
        raise InputError(f"--address {address}: cannot connect to a Ray cluster there ({exc}); is `ray start "
                         "--head` running on that machine, and is the port the GCS port (6379 by default)?") from None


@contextlib.contextmanager
def ray_session(*, address: str | None = None, num_cpus: int | None = None, **init_kwargs):
    """A connected Ray: the one already initialised in this process (left running), else ``ray.init`` at
    ``address`` (an existing cluster: "auto", "ray://HOST:10001", "HOST:6379"; checked first by
    :func:`check_address`) or, without one, a private local cluster of ``num_cpus`` CPUs, shut down on exit."""
    ray = require_ray()
    if ray.is_initialized():
        yield ray
        return
    kw = dict(include_dashboard=False, log_to_driver=True, configure_logging=True, logging_level="warning")
    if address:
        check_address(address)
        kw["address"] = address
    elif not os.environ.get("RAY_ADDRESS"):  # (set by `ray job submit`, KubeRay: ray.init joins that cluster,
        # where num_cpus may not be given)
        kw["num_cpus"] = num_cpus
    kw.update(init_kwargs)
    try:
        ray.init(**kw)
    except ConnectionError as exc:
        raise InputError(f"--address {address}: cannot connect to a Ray cluster ({exc})") from None
    except ValueError as exc:
        if "ray[client]" in str(exc):
            raise InputError(f"--address {address}: {RAY_CLIENT_MISSING}") from None
        raise
    try:
        yield ray
    finally:
        ray.shutdown()


# --- the worker side (both engines) ---------------------------------------------------------------------------
_START: dict = {}


def _start_worker(initializer, initargs, pool_worker: bool = False) -> None:
    """Set a worker up: ``initializer(*initargs)``, its failure kept for :func:`_run_job` to raise. A local pool's
    worker leaves Ctrl-C (SIGINT to the whole process group) to the main process, which stops the pool and
    prints one line (no traceback per worker)."""
    if pool_worker:
        import signal

        signal.signal(signal.SIGINT, signal.SIG_IGN)
        die_with_parent()
    try:
        if initializer is not None:
            initializer(*initargs)
    except Exception as exc:  # noqa: BLE001 - reported by every job, in the main process
        _START["error"] = str(exc) if isinstance(exc, InputError) else f"{type(exc).__name__}: {exc}"


def die_with_parent(poll_s: float = 1.0) -> None:
    """End this worker process when the process that started it is gone: a main process killed with SIGKILL (the
    OOM killer, a scheduler's hard stop) otherwise leaves its pool's workers waiting on their queue for ever. A
    daemon thread checks the parent's pid every ``poll_s`` seconds (Linux's PR_SET_PDEATHSIG would fire when the
    *thread* that started the worker ends: a server's request thread that opened a stream)."""
    import threading
    import time

    parent = os.getppid()
    if parent == 1:  # the parent died already
        os._exit(1)

    def watch() -> None:
        while True:
            time.sleep(poll_s)
            if os.getppid() != parent:
                os._exit(1)

    threading.Thread(target=watch, name="depthfill-parent-watch", daemon=True).start()


def _run_job(fn, job):
    if "error" in _START:
        raise WorkerStartError(_START["error"])
    return fn(job)


class _Worker:
    """A Ray actor: set up once, then runs jobs (module-level functions, pickled by reference)."""

    def __init__(self, initializer, initargs) -> None:
        os.environ.setdefault("OMP_NUM_THREADS", "1")
        _start_worker(initializer, initargs)

    def pid(self) -> int:
        return os.getpid()

    def run(self, fn, job):
        return _run_job(fn, job)


def map_jobs(fn: Callable, jobs: Sequence, *, engine: str = "local", workers: int = 2,
             initializer: Callable | None = None, initargs: tuple = (), address: str | None = None,
             retries: int = 3, on_start: Callable | None = None) -> Iterator[tuple[int, bool, object]]:
    """Run ``fn(job)`` for every job; yields ``(index, ok, result or exception)`` as jobs finish.

    Args:
        fn: a module-level function (it is pickled by reference). An exception it raises is yielded as
            ``(index, False, exception)`` and the run goes on.
        jobs: picklable job objects.
        engine: "local" (``workers`` spawned processes, or this process when workers is 1 or there is one job:
            results in job order) or "ray" (``workers`` actors of 1 CPU each); with several workers results come
            in completion order.
        initializer, initargs: run once in each worker before its first job. Run in this process (one worker),
            its exception propagates; in a worker process, every job of that worker yields WorkerStartError.
        address: Ray only: the cluster to join (default: the running one in this process, else a new local
            one with ``workers`` CPUs).
        retries: how many more times a job is run when its worker process dies (then ``WorkerDied``).
        on_start: Ray only: called with the list of actor handles once they exist (tests use it to kill one).
    """
    if engine not in ENGINES:
        raise InputError(f"--engine must be one of {', '.join(ENGINES)}, got {engine!r}")
    if workers < 1:
        raise InputError(f"--workers must be >= 1, got {workers}")
    if retries < 0:
        raise InputError(f"--retries must be >= 0, got {retries}")
    if engine == "ray":
        yield from _map_ray(fn, jobs, workers=workers, initializer=initializer, initargs=initargs,
                            address=address, retries=retries, on_start=on_start)
        return
    if workers <= 1 or len(jobs) <= 1:
        if initializer is not None:
            initializer(*initargs)
        for i, job in enumerate(jobs):
            try:
                value = fn(job)
            except Exception as exc:  # noqa: BLE001 - as a worker process's exception is reported
                yield i, False, exc
            else:
                yield i, True, value
        return
    yield from _map_local(fn, jobs, workers=workers, initializer=initializer, initargs=initargs, retries=retries)


def _map_local(fn, jobs, *, workers, initializer, initargs, retries):
    """A spawn process pool (concurrent.futures, which notices a worker that died: multiprocessing.Pool waits for
    its job for ever). When one dies the pool is broken and every job in it is lost: the pool is started again
    and those jobs run one at a time, so that a death is charged to the job that caused it."""
    import multiprocessing as mp
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
    from concurrent.futures.process import BrokenProcessPool

    deaths = [0] * len(jobs)
    todo = deque(range(len(jobs)))
    suspects: deque = deque()  # in flight when a worker died: run alone until the one that kills is known
    while todo or suspects:
        pool = ProcessPoolExecutor(min(workers, len(todo) + len(suspects)), mp_context=mp.get_context("spawn"),
                                   initializer=_start_worker, initargs=(initializer, initargs, True))
        inflight: dict = {}
        lost: list[int] = []
        finished = False
        try:
            while True:
                if suspects:
                    if not inflight:
                        i = suspects.popleft()
                        inflight[pool.submit(_run_job, fn, jobs[i])] = i
                else:
                    while todo and len(inflight) < IN_FLIGHT * workers:
                        i = todo.popleft()
                        inflight[pool.submit(_run_job, fn, jobs[i])] = i
                if not inflight:
                    break
                alone = len(inflight) == 1
                done, _ = wait(inflight, return_when=FIRST_COMPLETED)
                for f in sorted(done, key=inflight.get):
                    i = inflight.pop(f)
                    exc = f.exception()
                    if isinstance(exc, BrokenProcessPool):
                        lost.append(i)
                    elif exc is not None:
                        yield i, False, exc
                    else:
                        yield i, True, f.result()
                if lost:  # the pool is broken: every job still in it fails the same way
                    lost += sorted(inflight.values())
                    inflight.clear()
                    break
            finished = True
        finally:
            _stop_pool(pool, wait=finished)
        if len(lost) == 1 and alone:
            i = lost[0]
            deaths[i] += 1
            if deaths[i] > retries:
                yield i, False, WorkerDied(deaths[i])
            else:
                suspects.appendleft(i)
        else:
            suspects.extend(lost)


def _stop_pool(pool, *, wait: bool) -> None:
    """Shut a ProcessPoolExecutor down: after the last job, waiting for its workers; otherwise (Ctrl-C, the
    consumer stopped, the pool broke) at once, its workers terminated, their queued jobs dropped."""
    if wait:
        pool.shutdown(wait=True)
        return
    processes = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for p in processes:
        with contextlib.suppress(Exception):
            p.terminate()
    for p in processes:
        with contextlib.suppress(Exception):
            p.join(5)


RESTART_TIMEOUT_S = 120.0


def _wait_alive(ray, actor, actor_error, timeout: float = RESTART_TIMEOUT_S) -> bool:
    """Whether a restarted Ray actor answers within ``timeout`` seconds (calls made while it restarts fail)."""
    import time

    t_end = time.monotonic() + timeout
    while time.monotonic() < t_end:
        try:
            ray.get(actor.pid.remote(), timeout=max(1.0, t_end - time.monotonic()))
            return True
        except actor_error:
            time.sleep(0.2)
        except Exception:  # noqa: BLE001 - GetTimeoutError and the like: not back
            return False
    return False


def _map_ray(fn, jobs, *, workers, initializer, initargs, address, retries, on_start):
    if not jobs:
        return
    with ray_session(address=address, num_cpus=workers) as ray:
        from ray.exceptions import RayActorError, RayTaskError

        # restarted for ever; a job is not retried by Ray but by the loop below, which charges a death to the
        # job that was running only (Ray's own retries charge every job queued on the actor)
        Actor = ray.remote(num_cpus=1, max_restarts=-1, max_task_retries=0)(_Worker)
        # an actor the cluster cannot place never starts, and the jobs handed to it would wait for ever: at most
        # as many actors as the cluster has CPUs
        cpus = int(ray.cluster_resources().get("CPU", workers) or workers)
        if workers > cpus:
            print(f"[ray] --workers {workers}: the cluster has {cpus} CPUs, so {cpus} workers run", file=sys.stderr)
        actors = [Actor.remote(initializer, initargs) for _ in range(max(1, min(workers, cpus, len(jobs))))]
        if on_start is not None:
            on_start(actors)
        pending: dict = {}
        todo = deque(range(len(jobs)))
        deaths = [0] * len(jobs)
        order = {k: deque() for k in range(len(actors))}  # each actor's jobs in flight, oldest (running) first
        draining: dict = {}  # actor -> the job charged with its death; no new jobs until its old ones are back

        dead: set = set()  # actors that did not come back after a restart

        def feed(k: int) -> None:
            while todo and k not in draining and k not in dead and len(order[k]) < IN_FLIGHT:
                i = todo.popleft()
                pending[actors[k].run.remote(fn, jobs[i])] = (i, k)
                order[k].append(i)

        for k in range(len(actors)):
            feed(k)
        try:
            while pending:
                done, _ = ray.wait(list(pending), num_returns=1)
                ref = done[0]
                i, k = pending.pop(ref)
                try:
                    value = ray.get(ref)
                except RayTaskError as exc:  # the job raised: its own exception, as the local engine gives it
                    yield i, False, getattr(exc, "cause", None) or exc
                except RayActorError:  # the actor's process died (Ray restarts it)
                    if k not in draining:  # the first of this death's errors: the oldest job was running
                        draining[k] = order[k][0]
                        deaths[order[k][0]] += 1
                    if i == draining[k] and deaths[i] > retries:
                        yield i, False, WorkerDied(deaths[i])
                    else:
                        todo.appendleft(i)
                else:
                    yield i, True, value
                order[k].remove(i)
                if not order[k] and k in draining:  # every job of the dead process is back: once the restarted
                    del draining[k]  # actor answers (jobs sent while it restarts fail as well), it gets jobs again
                    if not _wait_alive(ray, actors[k], RayActorError):
                        dead.add(k)
                if k not in dead:
                    feed(k)
                if len(dead) == len(actors):  # no actor came back: what is left cannot run
                    while todo:
                        i = todo.popleft()
                        yield i, False, WorkerDied(deaths[i] + 1)
                for k2 in range(len(actors)):  # a job put back may go to any idle actor
                    if k2 not in dead:
                        feed(k2)
        finally:
            for a in actors:
                ray.kill(a, no_restart=True)
