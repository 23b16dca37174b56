"""The stable top-level API, and the inference path's import hygiene."""
import subprocess
import sys


def test_top_level_api():
    import depthfill

    for name in ("complete", "Completion", "solve_depth", "Intrinsics", "SolverInfo", "InputError"):
        assert hasattr(depthfill, name)


def test_import_depthfill_does_not_import_torch_or_training_code():
    code = "import sys, depthfill, depthfill.solve, depthfill.io, depthfill.geometry; " \
           "print('torch' in sys.modules, any(m.startswith('depthfill.train') for m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out == ["False", "False"]


def test_inference_path_never_imports_training_code():
    code = "import sys, depthfill.model.predictor, depthfill.pipeline; " \
           "print(any(m.startswith('depthfill.train') for m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out == ["False"]


def test_quantize_like_depth2depth_truncates_and_clamps():
    import numpy as np

    from depthfill.samples import quantize_like_depth2depth

    q = quantize_like_depth2depth(np.array([0.00049, 1.00012, -1.0, 20.0]), scale=4000)
    np.testing.assert_allclose(q, [1 / 4000, 1.0, 0.0, 65535 / 4000])  # 1.96 -> 1, 4000.48 -> 4000
