"""The networks shipped with the package and how a ``model=`` argument names one (no torch import here)."""
from __future__ import annotations

from pathlib import Path

from ..errors import InputError

_MODELS = Path(__file__).resolve().parent.parent / "assets" / "models"
#: The default checkpoint shipped with the package (see docs/model.md for how it was trained).
DEFAULT_CHECKPOINT = _MODELS / "compact.pt"
#: The networks shipped with the package, by the name ``model=`` / ``--model`` accepts (docs/model.md):
#: "compact", the default; "fast", the same network narrowed to width 8 (a quarter of the FLOPs: for CPUs without
#: bf16 and for cheaper scene adaptation; worse in the room it was trained in).
BUNDLED_MODELS = {"compact": DEFAULT_CHECKPOINT, "fast": _MODELS / "compact-w8.pt"}


def resolve_checkpoint(model=None) -> Path:
    """The checkpoint file for ``model``: None = the default, a name of BUNDLED_MODELS, or a path. A path that does
    not exist is an InputError that names the bundled networks."""
    if model is None:
        return DEFAULT_CHECKPOINT
    path = Path(model)
    if isinstance(model, str) and model in BUNDLED_MODELS and not path.exists():
        return BUNDLED_MODELS[model]
    if not path.exists():
        raise InputError(f"checkpoint {model} does not exist (a path to a .pt file, or a bundled network: "
                         f"{', '.join(repr(n) for n in BUNDLED_MODELS)})")
    return path
