"""`pip install .` into a fresh venv beside a torch the user already has (another minor version), then the
demo frame through the installed command.

No second torch build can be had here (the only local wheel is the pinned 2.13.0, and PyPI's Linux wheels are
multi-GB CUDA builds), so the user's torch is a stand-in: a distribution named torch, version 2.5.0, whose module
refuses to import. What it checks: pyproject's ranges accept the user's torch (pip keeps 2.5.0 instead of pulling
another), the package installs with nothing but pip and the package index (no scikit-sparse, no numba: the
SuperLU and numpy fallbacks), and a single frame completes without importing torch at all (the CLI runs the
bundled network on ONNX Runtime, the `onnx` extra), to the same depths as this environment's `complete()`.
About 25 s (the install from the local wheels).
"""
from __future__ import annotations

import shutil
import subprocess
import venv
import zipfile
from pathlib import Path

import numpy as np
import pytest

import depthfill
from depthfill.frame_io import read_frame
from depthfill.io import read_depth

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "depthfill" / "assets" / "samples" / "tum"
USER_TORCH = "2.5.0"


def _stand_in_torch(folder: Path) -> Path:
    """A wheel of a distribution named torch, version USER_TORCH, whose module raises ImportError."""
    info = f"torch-{USER_TORCH}.dist-info"
    files = {
        "torch/__init__.py": 'raise ImportError("the test\'s stand-in for the user\'s torch: depthfill imported it")\n',
        f"{info}/METADATA": f"Metadata-Version: 2.1\nName: torch\nVersion: {USER_TORCH}\n",
        f"{info}/WHEEL": "Wheel-Version: 1.0\nGenerator: depthfill-tests\nRoot-Is-Purelib: true\nTag: py3-none-any\n",
    }
    files[f"{info}/RECORD"] = "".join(f"{name},,\n" for name in [*files, f"{info}/RECORD"])
    wheel = folder / f"torch-{USER_TORCH}-py3-none-any.whl"
    with zipfile.ZipFile(wheel, "w") as zf:
        for name, text in files.items():
            zf.writestr(name, text)
    return wheel


def _run(cmd, **kw):
    proc = subprocess.run([str(c) for c in cmd], capture_output=True, text=True, **kw)
    assert proc.returncode == 0, f"{' '.join(map(str, cmd))} failed ({proc.returncode}):\n{proc.stdout[-3000:]}\n" \
                                 f"{proc.stderr[-3000:]}"
    return proc


@pytest.fixture(scope="module")
def fresh_install(tmp_path_factory):
    pytest.importorskip("onnxruntime", reason="the comparison run uses ONNX Runtime (the onnx extra)")
    tmp = tmp_path_factory.mktemp("install")
    env_dir = tmp / "venv"
    venv.EnvBuilder(with_pip=True).create(env_dir)
    py = env_dir / "bin" / "python"
    _run([py, "-m", "pip", "install", "-q", _stand_in_torch(tmp)])
    src = tmp / "src"  # a copy, so the build writes nothing into the checkout
    src.mkdir()
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(ROOT / name, src / name)
    shutil.copytree(ROOT / "depthfill", src / "depthfill", ignore=shutil.ignore_patterns("__pycache__"))
    # the exact versions scripts/setup.sh installs, less its torch pin: the user's torch stays
    pins = [line for line in (ROOT / "constraints.txt").read_text().splitlines()
            if not line.strip().lower().startswith("torch")]
    (tmp / "constraints.txt").write_text("\n".join(pins) + "\n")
    _run([py, "-m", "pip", "install", "-q", "-c", tmp / "constraints.txt", f"{src}[onnx]"])
    return env_dir, tmp


def test_pip_keeps_the_users_torch(fresh_install):
    env_dir, _ = fresh_install
    out = _run([env_dir / "bin" / "python", "-m", "pip", "show", "torch"]).stdout
    assert f"Version: {USER_TORCH}" in out
    _run([env_dir / "bin" / "python", "-m", "pip", "check"])  # every requirement met, torch 2.5.0 included


def test_installed_command_completes_the_demo_frame_without_torch(fresh_install):
    env_dir, tmp = fresh_install
    out = tmp / "out.png"
    _run([env_dir / "bin" / "depthfill", "complete", "--color", SAMPLE / "color.png", "--depth",
          SAMPLE / "depth.png", "--depth-scale", "5000", "--camera", "tum", "-o", out], cwd=tmp)
    got = read_depth(out, scale=5000)
    color, depth = read_frame(SAMPLE / "color.png", SAMPLE / "depth.png", depth_scale=5000)
    assert got.shape == depth.shape and np.all(got > 0)  # every pixel completed
    ref = depthfill.complete(color, depth, (525.0, 525.0, 319.5, 239.5), runtime="onnx").depth
    # another solver (SuperLU, no numba) and the PNG's 0.2 mm steps: the same depths
    assert np.median(np.abs(got - ref)) < 2e-4 and np.percentile(np.abs(got - ref), 99.9) < 1e-3


def test_python_m_depthfill_help(fresh_install):
    env_dir, _ = fresh_install
    assert "complete" in _run([env_dir / "bin" / "python", "-m", "depthfill", "--help"]).stdout
