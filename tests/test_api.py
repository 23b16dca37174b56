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
