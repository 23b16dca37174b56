"""Training configuration: YAML files with ``base:`` inheritance, merged over built-in defaults.

``base:`` is a path or a list of paths relative to the file that names them; later bases and then the file
itself override earlier ones, key by key for mappings (lists and scalars are replaced). Relative data and
checkpoint paths inside a config are resolved against the current directory (run from the repository root).

String values may name environment variables, ``${VAR}`` or ``${VAR:-default}`` (the shell's syntax), so one
config can point at another dataset without an edit: the ablation configs read their data from
``${DEPTHFILL_DATA:-runs/data/7scenes}``. The resolved values are what a run records in its config.yaml.
"""
from __future__ import annotations

import copy
import os
import re
from pathlib import Path

import yaml

from ..errors import InputError

#: Every key a training config may set, with its default (configs/train/base.yaml mirrors this).
DEFAULTS: dict = {
    "name": "run",
    "seed": 0,
    "model": {"arch": "compact", "inputs": "color", "outputs": ["normals", "boundaries"], "width": 16,
              "levels": 4, "native_width": 320},
    "init_from": None,           # checkpoint whose weights start the run (fine-tuning); heads that differ are new
    "data": {
        # sources: {kind: dataset, path, split[, first, last, upright: z]} or {kind: toy, n, seed, height, width}
        "train": [],
        "val": [],
        "normal_target": "rendered",   # "rendered" (dataset normals) or "raw" (normals of the raw depth)
        "size": None,            # [height, width] to resize frames to at load (multiples of 16); None = as stored
        "crop": None,            # [height, width] random training crop; None = whole frames
        "flip": True,            # random left-right flips (normal x negated)
        "color_jitter": 0.2,     # brightness/contrast/saturation jitter amplitude; 0 = off
        "photometric": 0.0,      # another camera's look (white balance, gamma, blur, noise, JPEG), strength; 0 = off
        "roll": 0.0,             # half the frames rolled about the optical axis by up to this many degrees; 0 = off
        "hue": 0.0,              # probability of a frame's hues rotated by a random angle (the grey axis kept); 0 = off
        "cache": True,           # keep decoded training frames in memory
        "val_max_frames": None,  # validate on at most this many frames (evenly spaced)
    },
    "loss": {"weights": {"normals": 1.0, "boundaries": 1.0, "depth": 1.0, "derivatives": 1.0},
             "class_weights": [1.0, 100.0, 100.0], "pixels": "both",
             "unobserved_weight": 1.0, "normal_loss": "cosine"},
    "optim": {"name": "rmsprop", "lr": 1.0e-3, "alpha": 0.99, "eps": 1.0e-8, "momentum": 0.0,
              "weight_decay": 0.0, "decay_every": 100000, "decay_factor": 0.2, "warmup": 0},
    "train": {"iterations": 1000, "batch_size": 4, "precision": "auto", "threads": 2, "log_every": 10,
              "val_every": 500, "ckpt_every": 500, "progress": True, "tensorboard": False},
    "out": None,                 # output folder; None = runs/train/<name>
}


def deep_merge(base: dict, over: dict) -> dict:
    """A copy of ``base`` with ``over`` merged in (mappings recursively, everything else replaced)."""
    out = copy.deepcopy(base)
    for k, v in over.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = deep_merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def _read_yaml(path: Path, seen: tuple) -> dict:
    if path in seen:
        raise InputError(f"config {path}: circular base: chain {[str(p) for p in seen]}")
    if path.is_dir():
        raise InputError(f"config {path} is a folder, not a YAML file")
    if not path.is_file():
        via = f" (the base: of {seen[-1]})" if seen else ""
        hint = ("; the training configs (configs/train/) ship with depthfill's source repository, not with the pip "
                "package: run from a checkout, or write your own (docs/model.md)"
                if "configs" in path.parts and not seen else "")
        raise InputError(f"config {path}{via} does not exist{hint}")
    try:
        data = yaml.safe_load(path.read_text()) or {}
    except yaml.YAMLError as exc:
        raise InputError(f"config {path} is not valid YAML: {exc}") from None
    if not isinstance(data, dict):
        raise InputError(f"config {path} must be a mapping at top level")
    bases = data.pop("base", None) or []
    if isinstance(bases, str):
        bases = [bases]
    if not (isinstance(bases, list) and all(isinstance(b, str) for b in bases)):
        raise InputError(f"config {path}: base must be a path or a list of paths (relative to the file), got "
                         f"{bases!r}")
    merged: dict = {}
    for b in bases:
        merged = deep_merge(merged, _read_yaml((path.parent / b).resolve(), seen + (path,)))
    return deep_merge(merged, data)


def _check_keys(cfg: dict, ref: dict, where: str) -> None:
    for k, v in cfg.items():
        if k not in ref:
            raise InputError(f"unknown config key {where}{k!r} (the keys there: {', '.join(ref)})")
        if isinstance(ref[k], dict) and isinstance(v, dict):
            _check_keys(v, ref[k], f"{where}{k}.")


#: The keys of a data source, by kind (depthfill.train.data.open_source).
SOURCE_KEYS = {"dataset": ("kind", "path", "split", "first", "last", "upright"),
               "toy": ("kind", "n", "seed", "height", "width")}
#: Numbers that must be positive (> 0) or at least 1 (whole numbers), by dotted key; the others only >= 0.
_POSITIVE = ("optim.lr", "optim.decay_factor", "optim.eps")
_AT_LEAST_1 = ("train.iterations", "train.batch_size", "train.log_every", "train.val_every", "train.ckpt_every",
               "train.threads", "optim.decay_every", "model.width", "model.levels", "model.native_width")


#: Text values with a fixed set of choices, by dotted key (depthfill.train.losses.PIXEL_SETS / NORMAL_LOSSES,
#: make_optimizer, use_bf16, prepare_frame; a test holds them equal).
CHOICES = {"optim.name": ("rmsprop", "adam"), "train.precision": ("auto", "bf16", "fp32"),
           "data.normal_target": ("rendered", "raw"), "loss.pixels": ("observed", "unobserved", "both"),
           "loss.normal_loss": ("cosine", "angular")}


def _type_error(where: str, want: str, value) -> InputError:
    hint = ""
    if isinstance(value, str):
        try:
            float(value)
            hint = " (YAML reads a number like 1e-3 as text: write 1.0e-3)"
        except ValueError:
            pass
    return InputError(f"config {where} must be {want}, got {value!r}{hint}")


def _check_value(value, default, where: str) -> None:
    """``value`` has the type of its ``default`` (a number where the default is one, a whole number where it is an
    int, True/False, a list, text) and the range of its key."""
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise _type_error(where, "true or false", value)
    elif isinstance(default, int):
        if isinstance(value, bool) or not isinstance(value, int):
            raise _type_error(where, "a whole number", value)
    elif isinstance(default, float):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or value != value:
            raise _type_error(where, "a number", value)
    elif isinstance(default, str):
        if not isinstance(value, str):
            raise _type_error(where, "text", value)
        if where in CHOICES and (value.lower() if where == "optim.name" else value) not in CHOICES[where]:
            raise InputError(f"config {where} must be one of {', '.join(CHOICES[where])}, got {value!r}")
    elif isinstance(default, list) and not isinstance(value, list):
        raise _type_error(where, "a list", value)
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        if where in _POSITIVE and not value > 0:
            raise InputError(f"config {where} must be > 0, got {value!r}")
        if where in _AT_LEAST_1 and value < 1:
            raise InputError(f"config {where} must be >= 1, got {value!r}")
        if value < 0:
            raise InputError(f"config {where} must be >= 0, got {value!r}")


def _whole(value, *, low: int | None = None) -> bool:
    return isinstance(value, int) and not isinstance(value, bool) and (low is None or value >= low)


def _check_source(src, at: str) -> None:
    """One data source: a mapping with the keys of its kind and values of their types; a dataset source names
    its path and split."""
    if not isinstance(src, dict):
        raise _type_error(at, "a source mapping ({kind: dataset, path: DIR, split: train})", src)
    kind = src.get("kind", "dataset")
    if kind not in SOURCE_KEYS:
        raise InputError(f"{at}.kind must be one of {', '.join(SOURCE_KEYS)}, got {kind!r}")
    unknown = [k for k in src if k not in SOURCE_KEYS[kind]]
    if unknown:
        raise InputError(f"unknown key(s) {', '.join(map(repr, unknown))} in {at} (a {kind} source has "
                         f"{', '.join(SOURCE_KEYS[kind])})")
    if kind == "dataset":
        if not isinstance(src.get("path"), str):
            raise _type_error(f"{at}.path", "a dataset folder (text)", src.get("path"))
        if "split" not in src:
            raise InputError(f"{at} names no split: give split: train or split: val (a dataset folder holds both, "
                             "and without it the source reads every frame)")
        if not isinstance(src["split"], str):
            raise _type_error(f"{at}.split", "text (train or val)", src["split"])
        for k in ("first", "last"):  # a Python slice of the split's frames: first included, last excluded
            if src.get(k) is not None and not _whole(src[k]):
                raise _type_error(f"{at}.{k}", "a whole number (a frame index; or null)", src[k])
        up = src.get("upright")
        if up is not None and not isinstance(up, str) and not (
                isinstance(up, list) and len(up) == 3 and all(isinstance(x, (int, float)) and not isinstance(x, bool)
                                                              for x in up)):
            raise _type_error(f"{at}.upright", "an axis (x, y, z, -z, ...) or 3 numbers (or null)", up)
    else:  # toy
        for k, low in (("n", 1), ("seed", 0), ("height", 16), ("width", 16)):
            if k in src and not _whole(src[k], low=low):
                raise _type_error(f"{at}.{k}", f"a whole number >= {low}", src[k])


def check_values(cfg: dict, ref: dict = DEFAULTS, where: str = "") -> None:
    """The merged config's values: each of the type of its default and in its range, the data sources mappings
    with the keys of their kind, sizes [height, width] pairs of positive whole numbers; InputError naming the
    dotted key."""
    for k, default in ref.items():
        key, value = f"{where}{k}", cfg.get(k)
        if isinstance(default, dict):
            if not isinstance(value, dict):
                raise _type_error(key, "a mapping", value)
            check_values(value, default, key + ".")
        elif default is not None:  # (a None default, e.g. init_from or data.size: checked below where it has rules)
            _check_value(value, default, key)
    if where == "":
        for k in ("init_from", "out"):
            if cfg.get(k) is not None and not isinstance(cfg[k], str):
                raise _type_error(k, "a path (text, or null)", cfg[k])
    if where == "optim." and not cfg["alpha"] < 1:
        raise InputError(f"config optim.alpha (RMSprop's smoothing constant) must be in [0, 1), got {cfg['alpha']!r}")
    if where == "data.":
        v = cfg.get("val_max_frames")
        if v is not None and not _whole(v, low=1):
            raise _type_error("data.val_max_frames", "a whole number >= 1 (or null: every val frame)", v)
        for split in ("train", "val"):  # (lists: checked above)
            for i, src in enumerate(cfg.get(split) or []):
                _check_source(src, f"data.{split}[{i}]")
        for k in ("size", "crop"):
            v = cfg.get(k)
            if v is not None and not (isinstance(v, list) and len(v) == 2 and all(
                    isinstance(x, int) and not isinstance(x, bool) and x > 0 for x in v)):
                raise _type_error(f"data.{k}", "[height, width] in whole pixels (or null)", v)
    if where == "loss.":
        cw = cfg.get("class_weights")
        if len(cw) != 3 or not all(isinstance(x, (int, float)) and not isinstance(x, bool) and x > 0 for x in cw):
            raise _type_error("loss.class_weights", "three positive numbers (none, occlusion, crease)", cw)


_ENV = re.compile(r"\$\{([A-Za-z_][A-Za-z0-9_]*)(:-([^}]*))?\}")


def expand_env(value, environ=None):
    """``value`` with ``${VAR}`` / ``${VAR:-default}`` replaced in every string (recursively through mappings
    and lists). A variable that is unset (or empty, as in the shell's ``:-``) takes its default; without a
    default that is an InputError naming it."""
    env = os.environ if environ is None else environ
    if isinstance(value, dict):
        return {k: expand_env(v, env) for k, v in value.items()}
    if isinstance(value, list):
        return [expand_env(v, env) for v in value]
    if not isinstance(value, str):
        return value

    def sub(m: re.Match) -> str:
        got = env.get(m.group(1))
        if got:
            return got
        if m.group(2) is None:
            raise InputError(f"config value {value!r}: environment variable {m.group(1)} is not set "
                             f"(set it, or write ${{{m.group(1)}:-default}})")
        return m.group(3)

    return _ENV.sub(sub, value)


def load_config(path, overrides: dict | None = None, *, environ=None) -> dict:
    """Read a training config file (following ``base:``), merge it over DEFAULTS, expand ``${VAR:-default}``
    from ``environ`` (default os.environ) and check its keys."""
    cfg = _read_yaml(Path(path).resolve(), ())
    if overrides:
        cfg = deep_merge(cfg, overrides)
    _check_keys(cfg, DEFAULTS, "")
    merged = expand_env(deep_merge(DEFAULTS, cfg), environ)
    check_values(merged)
    return merged


def config_from_dict(d: dict) -> dict:
    """DEFAULTS merged with a dict (for library use and tests)."""
    _check_keys(d, DEFAULTS, "")
    merged = deep_merge(DEFAULTS, d)
    check_values(merged)
    return merged
