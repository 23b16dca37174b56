"""Thread counts for torch and BLAS that survive a busy machine (no torch import here).

Why: on 2 cores shared with other work, 2 torch intra-op threads made one network call take 424-1707 ms
against 75-100 ms with 1 thread, because an OpenMP team that waits on a descheduled thread stalls as a
whole. OpenBLAS's spinning workers did the same to the solve and to the network call after it. So on small
machines a frame takes every core only when the machine was measured idle over the last quarter second or more
(:func:`measured_threads`, what ``threads=None`` means for ``complete()`` and ``Completer``), else one thread;
larger machines get a quarter of their cores (at most 8) for torch, and BLAS stays on one thread in the solve.
"""
from __future__ import annotations

import contextlib
import functools
import os
import sys
import threading
import time

from .errors import InputError

#: Environment variable that overrides the default thread count (an integer >= 1).
ENV = "DEPTHFILL_THREADS"


def available_cores() -> int:
    """Cores this process may run on (its CPU affinity where the OS reports it)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # pragma: no cover - non-Linux
        return max(1, os.cpu_count() or 1)


#: Where the CPU's model name and instruction-set flags are read (Linux).
CPUINFO = "/proc/cpuinfo"


def cpuinfo_field(key: str) -> str | None:
    """The value of the first ``key`` line of /proc/cpuinfo ("model name", "flags", ...), stripped; None where
    the file cannot be read (not Linux) or has no such line. Read without importing torch."""
    try:
        with open(CPUINFO) as fh:
            for line in fh:
                name, sep, value = line.partition(":")
                if sep and name.strip().lower() == key.lower():
                    return value.strip()
    except OSError:
        pass
    return None


def default_threads() -> int:
    """torch intra-op threads used when none are asked for: $DEPTHFILL_THREADS, else 1 on machines with up
    to 4 cores (measured: degrades gracefully when other work shares the cores), else cores // 4 (1..8)."""
    env = os.environ.get(ENV)
    if env:
        return resolve_threads(env, name=ENV)
    cores = available_cores()
    return 1 if cores <= 4 else max(1, min(8, cores // 4))


class LoadProbe:
    """The CPU time other processes used since the previous look, in cores, from /proc/stat (all CPUs' busy
    time, steal included) minus this process's own CPU time (os.times). Linux only; elsewhere ``None``."""

    def __init__(self, *, min_interval: float = 0.25) -> None:
        self.min_interval = float(min_interval)
        self._last: tuple[float, float, float] | None = None
        self._value: float | None = None
        try:
            self._hz = float(os.sysconf("SC_CLK_TCK"))
        except (AttributeError, ValueError, OSError):  # pragma: no cover - non-POSIX
            self._hz = 100.0

    def _sample(self) -> tuple[float, float, float] | None:
        try:
            with open("/proc/stat", "rb") as f:
                fields = f.readline().split()
        except OSError:  # pragma: no cover - not Linux
            return None
        if not fields or fields[0] != b"cpu":  # pragma: no cover
            return None
        v = [float(x) for x in fields[1:9]]  # user nice system idle iowait irq softirq steal
        busy = (v[0] + v[1] + v[2] + v[5] + v[6] + v[7]) / self._hz
        t = os.times()
        return time.monotonic(), busy, t.user + t.system

    def other_cores(self) -> float | None:
        """Cores' worth of CPU that other processes used since the last measurement (None until the first one or
        where /proc/stat is missing). A measurement spans at least ``min_interval`` seconds (default 0.25): a
        call sooner returns the previous value. Both counters tick every 10 ms, so over the ~50 ms of one frame
        one tick is 0.2 cores of noise (measured on the idle 2-core VM, 40 frames at 320x256: up to 0.25 cores
        with 20 ms windows, at most 0.04 with 250 ms), two ticks would cross IDLE_BELOW."""
        now = self._sample()
        if now is None:
            return None
        if self._last is None:
            self._last = now
            return None
        dt = now[0] - self._last[0]
        if dt < self.min_interval:
            return self._value
        self._value = max(0.0, (now[1] - self._last[1]) - (now[2] - self._last[2])) / dt
        self._last = now
        return self._value


_PROBE = LoadProbe()
_IN_FLIGHT: dict = {}  # thread id -> depth of thread_limits(None) blocks it is inside right now
_IN_FLIGHT_LOCK = threading.Lock()

#: Other processes' CPU use (cores) below which the measured rule takes every core.
IDLE_BELOW = 0.5


def measured_threads(*, probe: LoadProbe | None = None) -> int:
    """The thread count ``threads=None`` means on each call: $DEPTHFILL_THREADS if set; on machines with more
    than 4 cores :func:`default_threads`; else every core when, over the probe's last measurement (at least its
    ``min_interval``, 0.25 s), other processes used under IDLE_BELOW cores and no other thread of this process is
    completing a frame, and 1 otherwise (also before the first measurement). Measured on 2 cores
    (benchmarks/bench_complete.py): 2 threads 7-18% faster than 1 on the idle machine, 1.4-7.5x slower with a
    busy process on every core."""
    if os.environ.get(ENV):
        return resolve_threads(os.environ[ENV], name=ENV)
    cores = available_cores()
    if cores > 4 or cores == 1:
        return default_threads()
    other = (probe or _PROBE).other_cores()
    with _IN_FLIGHT_LOCK:
        busy_here = any(k != threading.get_ident() for k in _IN_FLIGHT)
    return cores if (other is not None and other < IDLE_BELOW and not busy_here) else 1


def resolve_threads(threads, *, name: str = "threads") -> int:
    """``threads`` as an int >= 1; None or 0 = :func:`default_threads`."""
    if threads is None or threads == 0:
        return default_threads()
    try:
        value = int(threads)
    except (TypeError, ValueError, OverflowError):
        raise InputError(f"{name} must be a positive integer, got {threads!r}") from None
    if isinstance(threads, bool) or value != float(threads) or value < 1:
        raise InputError(f"{name} must be a positive integer, got {threads!r}")
    cores = os.cpu_count() or 1
    if value > MAX_THREADS_PER_CORE * cores:
        raise InputError(f"{name} = {value} on a machine with {cores} cores: more threads than cores only wait for "
                         f"each other (at most {MAX_THREADS_PER_CORE * cores} here; None measures it)")
    return value


#: resolve_threads refuses more than this many threads per core (a typo such as 1000 ran 10x slower, silently).
MAX_THREADS_PER_CORE = 4


_CONTROLLER: list = [None, -1]  # [threadpoolctl.ThreadpoolController, len(sys.modules) when it was built]


_PROCESS_LOCK = threading.Lock()
#: The process-wide settings (BLAS's thread pool, OpenCV's) are shared by every thread: the first of overlapping
#: blocks sets them, the last one to leave restores them (saved and restored per block, two overlapping calls left
#: them at 1 for good and put them back to the old count while the other was still solving).
_PROCESS = {"blas_depth": 0, "blas": None, "cv2_depth": 0, "cv2_previous": None}


def _blas_limiter():
    try:
        from threadpoolctl import ThreadpoolController
    except ImportError:  # pragma: no cover
        return None
    if _CONTROLLER[0] is None or _CONTROLLER[1] != len(sys.modules):
        _CONTROLLER[0] = ThreadpoolController()
        _CONTROLLER[1] = len(sys.modules)
    return _CONTROLLER[0].limit(limits=1, user_api="blas")


@contextlib.contextmanager
def one_blas_thread():
    """A context manager limiting BLAS (numpy's, SuiteSparse's OpenBLAS, MKL) to one thread, for this block and
    any overlapping one in other threads (the limit is process-wide: set by the first, restored by the last).

    threadpoolctl's ``threadpool_limits`` scans the loaded libraries on every call (0.5 ms with torch
    loaded, several times per frame); the controller is kept and rebuilt only when modules were imported
    since (a new import may have loaded another BLAS)."""
    with _PROCESS_LOCK:
        if _PROCESS["blas_depth"] == 0:
            _PROCESS["blas"] = _blas_limiter()
        _PROCESS["blas_depth"] += 1
    try:
        yield
    finally:
        with _PROCESS_LOCK:
            _PROCESS["blas_depth"] -= 1
            if _PROCESS["blas_depth"] == 0 and _PROCESS["blas"] is not None:
                _PROCESS["blas"].restore_original_limits()
                _PROCESS["blas"] = None


@contextlib.contextmanager
def _cv2_threads(n: int):
    """OpenCV's (process-wide) thread count at ``n`` for the block and overlapping ones: set by the first, restored
    by the last."""
    try:  # every frame uses OpenCV (resizes, distance transforms); its pool stalls like torch's
        import cv2
    except ImportError:  # pragma: no cover
        cv2 = None
    if cv2 is None or not hasattr(cv2, "setNumThreads"):
        yield
        return
    with _PROCESS_LOCK:
        if _PROCESS["cv2_depth"] == 0:
            _PROCESS["cv2_previous"] = cv2.getNumThreads()
            if _PROCESS["cv2_previous"] != n:
                cv2.setNumThreads(n)
        _PROCESS["cv2_depth"] += 1
    try:
        yield
    finally:
        with _PROCESS_LOCK:
            _PROCESS["cv2_depth"] -= 1
            if _PROCESS["cv2_depth"] == 0 and cv2.getNumThreads() != _PROCESS["cv2_previous"]:
                cv2.setNumThreads(_PROCESS["cv2_previous"])


def with_one_blas_thread(func):
    """Decorator: run ``func`` inside :func:`one_blas_thread`. functools.wraps keeps the name, the docstring and
    (via ``__wrapped__``) the real signature."""

    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        with one_blas_thread():
            return func(*args, **kwargs)

    return wrapper


_CURRENT = threading.local()


def current_threads() -> int:
    """The thread count of the innermost :func:`thread_limits` block on this thread (what a network engine
    other than torch, e.g. ONNX Runtime, should use), else :func:`default_threads`."""
    n = getattr(_CURRENT, "n", None)
    return default_threads() if n is None else int(n)


@contextlib.contextmanager
def thread_limits(threads=None):
    """Run the block with ``threads`` torch intra-op threads and OpenCV threads (each when imported) and one
    BLAS thread; the previous settings are restored afterwards.

    ``threads`` None: :func:`measured_threads`, decided per call. torch.set_num_threads is only called when
    the count differs, so a loop of calls with the same setting pays nothing after the first."""
    me = threading.get_ident()
    if threads is None:
        n = measured_threads()
        with _IN_FLIGHT_LOCK:
            _IN_FLIGHT[me] = _IN_FLIGHT.get(me, 0) + 1
    else:
        n = resolve_threads(threads)
    torch = _imported_torch()
    previous = None
    if torch is not None:  # (per thread: OpenMP's setting)
        previous = torch.get_num_threads()
        if previous != n:
            torch.set_num_threads(n)
    outer = getattr(_CURRENT, "n", None)
    _CURRENT.n = n
    try:
        with _cv2_threads(n), one_blas_thread():
            yield n
    finally:
        _CURRENT.n = outer
        if threads is None:
            with _IN_FLIGHT_LOCK:
                if _IN_FLIGHT.get(me, 0) <= 1:
                    _IN_FLIGHT.pop(me, None)
                else:
                    _IN_FLIGHT[me] -= 1
        torch = _imported_torch()
        if torch is not None and previous is not None and torch.get_num_threads() != previous:
            torch.set_num_threads(previous)


def _imported_torch():
    """torch when some thread has imported it (None otherwise; torch is never imported here). ``import`` waits
    for a half-done import in another thread to finish (sys.modules holds the module before it is initialised:
    its attributes are missing until then)."""
    if "torch" not in sys.modules:
        return None
    import torch

    return torch


def limit_threads(func):
    """Decorator: run ``func`` inside :func:`thread_limits` with its ``threads=`` keyword argument.

    functools.wraps keeps the name, the docstring and (via ``__wrapped__``) the real signature, so
    help(func) and inspect.signature show the keyword arguments themselves."""
    import inspect

    default = inspect.signature(func).parameters.get("threads")
    if default is None:
        raise TypeError(f"{func.__name__} has no 'threads' parameter")

    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        with thread_limits(kwargs.get("threads", default.default)):
            return func(*args, **kwargs)

    return wrapper
