"""Safe file writing: the one helper every depthfill writer uses, and output-path checks done before computing.

A file is written to a temporary name in its own directory (``.NAME.tmpPID.SUFFIX``), flushed and fsync'ed,
then moved onto its name with ``os.replace`` (atomic on POSIX): a reader, or a run resumed after a kill, sees
either the old complete file or the new complete file, never a partial one. On any exception (including
KeyboardInterrupt) the temporary file is removed. A SIGKILL can leave a temporary file behind; folder runs
remove those of dead processes (:func:`remove_stale_temporaries`).

Write errors (permission denied, read-only file system, disk full, a parent that is a file) become
:class:`~depthfill.errors.InputError` naming the path.
"""
from __future__ import annotations

import contextlib
import errno
import math
import os
import re
from pathlib import Path

from ..errors import InputError

#: Temporary names made by :func:`temporary_path`: ".NAME.tmpPID" + the suffix of NAME.
TEMP_RE = re.compile(r"^\.(?P<name>.+)\.tmp(?P<pid>\d+)(?P<suffix>\.[^./]*)?$")


def temporary_path(path) -> Path:
    """The temporary name beside ``path`` used while it is written (keeps the suffix: image and HDF5 writers
    pick the format from it)."""
    path = Path(path)
    return path.with_name(f".{path.name}.tmp{os.getpid()}{path.suffix}")


def why_not_written(exc: OSError) -> str:
    """The reason an OSError gives, in the words of depthfill's messages ("permission denied", ...)."""
    return _why(exc)


def _why(exc: OSError) -> str:
    if exc.errno == errno.EROFS:
        return "read-only file system"
    if exc.errno in (errno.EACCES, errno.EPERM):
        return "permission denied"
    if exc.errno == errno.ENOSPC:
        return "no space left on device"
    if exc.errno in (errno.ENOTDIR,):
        return "a parent folder is a file"
    if exc.errno == errno.EISDIR:
        return "is a directory"
    return exc.strerror or str(exc)


def _fsync(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _fsync_dir(path: Path) -> None:
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:  # pragma: no cover - some file systems do not open directories
        return
    try:
        os.fsync(fd)
    except OSError:  # pragma: no cover
        pass
    finally:
        os.close(fd)


def make_parent(path) -> None:
    """Create the parent folders of ``path``; InputError (naming it) when that is impossible."""
    parent = Path(path).parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
    except FileExistsError:
        raise InputError(f"cannot write {path}: {parent} is a file, not a folder") from None
    except OSError as exc:
        raise InputError(f"cannot write {path}: cannot create folder {parent} ({_why(exc)})") from None


@contextlib.contextmanager
def temporary_output(path, *, mkdir: bool = True):
    """``with temporary_output(path) as tmp: write(tmp)``: ``tmp`` becomes ``path`` (fsync + os.replace) when
    the block ends normally; on any exception ``tmp`` is removed and ``path`` is left as it was.

    OSErrors (raised by the block or by the move) become InputError naming ``path``."""
    path = Path(path)
    if path.is_dir():
        raise InputError(f"cannot write {path}: it is a directory (give a file name)")
    if mkdir:
        make_parent(path)
    tmp = temporary_path(path)
    try:
        yield tmp
        _fsync(tmp)
        os.replace(tmp, path)
        _fsync_dir(path.parent)
    except OSError as exc:
        raise InputError(f"cannot write {path}: {_why(exc)}") from None
    finally:
        try:
            if tmp.exists():
                tmp.unlink()
        except OSError:  # pragma: no cover - nothing more can be done
            pass


@contextlib.contextmanager
def atomic_open(path, mode: str = "w", **kwargs):
    """``open()`` for writing, atomically: ``with atomic_open(p, "w") as fh: fh.write(...)``."""
    if not any(c in mode for c in "wx"):
        raise ValueError(f"atomic_open is for writing ('w' modes), got {mode!r}")
    with temporary_output(path) as tmp:
        with open(tmp, mode, **kwargs) as fh:
            yield fh
            fh.flush()


def write_text(path, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    with atomic_open(path, "w", encoding="utf-8") as fh:
        fh.write(text)


def write_bytes(path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically."""
    with atomic_open(path, "wb") as fh:
        fh.write(data)


def check_output_path(path, *, suffixes=None, what: str = "output") -> Path:
    """Check, before any computation, that ``path`` can be written: not a directory, a known suffix (when
    ``suffixes`` is given), and its nearest existing parent a writable folder (missing folders are created
    by the writers). Returns ``path`` as a Path; InputError otherwise."""
    path = Path(path)
    if path.is_dir() or str(path).endswith(os.sep):
        raise InputError(f"{what} {path} is a directory: give a file name"
                         + (f" ending in {', '.join(suffixes)}" if suffixes else ""))
    if suffixes is not None and path.suffix.lower() not in suffixes:
        raise InputError(f"{what} {path}: unknown format {path.suffix or '(no suffix)'!r}; use one of "
                         f"{', '.join(suffixes)}")
    _check_writable_ancestor(path.absolute().parent, f"{what} {path}")
    return path


def _check_writable_ancestor(folder: Path, shown: str) -> None:
    """InputError "cannot write SHOWN: ..." unless the nearest existing ancestor of ``folder`` (itself included)
    is a writable folder (the writers create the missing ones)."""
    probe = folder
    while not probe.exists():
        probe = probe.parent
    if not probe.is_dir():
        raise InputError(f"cannot write {shown}: {probe} is a file, not a folder")
    if not os.access(probe, os.W_OK | os.X_OK):
        raise InputError(f"cannot write {shown}: folder {probe} is not writable (permission denied or "
                         "read-only file system)")


def check_output_folder(folder, *, what: str = "--out folder") -> Path:
    """Check, before any computation, that files can be written into ``folder`` (existing or to be created):
    not a file, and its nearest existing ancestor a writable folder. Returns it as a Path; InputError naming
    ``what`` and ``folder`` otherwise."""
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise InputError(f"{what} {folder} is a file, not a folder")
    _check_writable_ancestor(folder.absolute(), f"{what} {folder}")
    return folder


def remove_stale_temporaries(folder) -> list[Path]:
    """Remove the temporary files (see :func:`temporary_path`) that dead processes left in ``folder`` (a run
    killed by SIGKILL); files of live processes are kept. Returns the removed paths."""
    folder = Path(folder)
    removed = []
    if not folder.is_dir():
        return removed
    for p in folder.iterdir():
        m = TEMP_RE.match(p.name)
        if not m or not p.is_file():
            continue
        pid = int(m["pid"])
        if pid != os.getpid() and _alive(pid):
            continue
        try:
            p.unlink()
            removed.append(p)
        except OSError:
            pass
    return removed


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


LOCK_NAME = ".depthfill.lock"


@contextlib.contextmanager
def folder_lock(folder, *, what: str = "a depthfill run"):
    """Hold ``folder``'s lock (an exclusive ``flock`` on FOLDER/.depthfill.lock, which names the holder: pid and
    host) while the block runs: a second run writing into the same folder meanwhile is refused (InputError naming
    the holder) instead of completing the same frames twice or deleting the other's files with --overwrite. The
    kernel releases the lock when its process ends, however it ends, so there is nothing stale to take over; the
    file stays (empty when free). Where ``fcntl`` is missing (Windows) the block runs unlocked."""
    import socket

    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX
        yield None
        return
    folder = Path(folder)
    path = folder / LOCK_NAME
    try:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    except OSError as exc:
        raise InputError(f"cannot lock {folder}: {_why(exc)}") from None
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 200, 0).decode("utf-8", "replace").strip() or "another process"
            raise InputError(f"{folder} is in use by {what} ({holder}; {path}): wait for it, or give another "
                             "folder") from None
        try:
            os.ftruncate(fd, 0)
            os.pwrite(fd, f"process {os.getpid()} on {socket.gethostname()}".encode(), 0)
        except OSError:  # (only information for the next one)
            pass
        try:
            yield path
        finally:
            try:
                os.ftruncate(fd, 0)
            except OSError:
                pass
            fcntl.flock(fd, fcntl.LOCK_UN)
    finally:
        os.close(fd)


def json_safe(value):
    """``value`` with every non-finite float (NaN: a precision with no predicted pixel; inf: no validation yet)
    as None, so that the JSON written is JSON (null), not Python's NaN / Infinity."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    return value
