"""Shared fixtures: the read-only data folder beside the checkout, tiny synthetic scenes, a tiny frame on disk."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
SHARED_DATA = (REPO.parent / "shared" / "data").resolve()


def shared_data(sub: str) -> Path:
    """Path of a folder in ../shared/data; skips the test with a clear message when it is absent."""
    path = SHARED_DATA / sub
    if not path.exists():
        pytest.skip(f"needs ../shared/data/{sub} beside the checkout (not found at {path})")
    return path


@pytest.fixture(autouse=True)
def _restore_kernel_switch():
    """The single-frame CLI switches the compiled solve kernels off for its process (run_single): restore the
    switch after every test so that one test's CLI run does not decide the path of the tests after it."""
    from depthfill.solve import _kernels

    flag = _kernels.HAVE_NUMBA
    yield
    _kernels.HAVE_NUMBA = flag


def _bf16_runs() -> bool:
    try:
        from depthfill.model import bf16_supported
    except ImportError:  # no torch: the tests that use it skip on their own
        return False
    return bf16_supported("cpu")


#: For the tests that run the network in bf16: oneDNN refuses bf16 convolutions on CPUs without AVX-512 BF16,
#: AMX or AVX-NE-CONVERT (an AVX2-only CPU runs everything in fp32; test_precision checks what it says there).
needs_bf16 = pytest.mark.skipif(not _bf16_runs(), reason="bf16 convolutions need a CPU with AVX-512 BF16, AMX or "
                                                         "AVX-NE-CONVERT; this one has none (fp32 is tested)")


#: The size of the tiny frame on disk (``frame``), pixels.
H, W = 48, 64


def load_benchmark(name: str):
    """The script benchmarks/NAME.py imported as a module (they are scripts, not a package)."""
    import importlib.util

    import sys

    folder = Path(__file__).resolve().parents[1] / "benchmarks"
    if str(folder) not in sys.path:  # as when the script runs: its folder first, for `from _args import ...`
        sys.path.insert(0, str(folder))
    script = folder / f"{name}.py"
    spec = importlib.util.spec_from_file_location(name, script)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def plane(h=H, w=W) -> np.ndarray:
    """(h, w) float32 metres: a tilted plane 1.5-2.4 m (the smooth fill recovers it to < 1 cm)."""
    yy, xx = np.mgrid[0:h, 0:w]
    return (1.5 + 0.01 * xx + 0.005 * yy).astype(np.float32)


def holed(depth: np.ndarray) -> np.ndarray:
    """``depth`` with a 15 x 20 pixel hole (0 = missing)."""
    raw = depth.copy()
    raw[10:25, 20:40] = 0
    return raw


@pytest.fixture
def frame(tmp_path):
    """tmp_path with c.png (random color) and d.png (the holed plane, 16-bit mm); returns (folder, true depth)."""
    from depthfill.io import write_color, write_depth

    rng = np.random.default_rng(0)
    depth = plane()
    write_color(tmp_path / "c.png", rng.integers(0, 255, (H, W, 3), dtype=np.uint8))
    write_depth(tmp_path / "d.png", holed(depth), scale=1000)
    return tmp_path, depth


def pair_folder(d: Path, n: int = 3) -> Path:
    """d/seq with ``n`` frames f{i}_color.png / f{i}_depth.png, copies of the ``frame`` fixture's c.png and d.png
    (the folder layout of ``complete --input``)."""
    seq = d / "seq"
    seq.mkdir()
    for i in range(n):
        (seq / f"f{i}_color.png").write_bytes((d / "c.png").read_bytes())
        (seq / f"f{i}_depth.png").write_bytes((d / "d.png").read_bytes())
    return seq


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


@pytest.fixture(scope="module")
def ray_cluster():
    """A local Ray cluster for one test module (2 CPUs, a 200 MB object store, no dashboard), shut down after
    it; skips without the ray extra."""
    ray = pytest.importorskip("ray", reason="needs the ray extra: pip install 'depthfill[ray]'")
    ray.init(num_cpus=2, object_store_memory=200 * 1024 ** 2, include_dashboard=False, log_to_driver=False,
             logging_level="error")
    try:
        yield ray
    finally:
        ray.shutdown()
