"""Option values the commands (and the benchmark scripts) parse the same way: one message per mistake, naming
the option, as an :class:`~depthfill.errors.InputError` (the CLI prints it on one line)."""
from __future__ import annotations

from ..errors import InputError


def parse_size(text: str, *, option: str = "--size", minimum: int = 1, maximum: int = 8192) -> tuple[int, int]:
    """``"WIDTHxHEIGHT"`` (pixels, case-insensitive ``x``) -> ``(width, height)``, each in [minimum, maximum]."""
    try:
        w, h = (int(v) for v in str(text).strip().lower().split("x"))
    except ValueError:
        raise InputError(f"{option} must be WIDTHxHEIGHT (e.g. 320x240), got {text!r}") from None
    if not (minimum <= w <= maximum and minimum <= h <= maximum):
        raise InputError(f"{option}: width and height must be {minimum} to {maximum} pixels, got {text!r}")
    return w, h


def parse_sizes(text: str, *, option: str = "--sizes", minimum: int = 16, maximum: int = 8192
                ) -> list[tuple[int, int]]:
    """A comma-separated list of sizes (``"320x256,640x480"``) -> ``[(width, height), ...]``, at least one."""
    parts = [p for p in str(text).split(",") if p.strip()]
    if not parts:
        raise InputError(f"{option} must list at least one WIDTHxHEIGHT (e.g. 320x256,640x480), got {text!r}")
    return [parse_size(p, option=option, minimum=minimum, maximum=maximum) for p in parts]


def parse_slice(text: str, *, option: str = "--frames") -> tuple[int, int, int]:
    """``"START:STOP:STEP"`` (or ``"START:STOP"``, step 1) -> ``(start, stop, step)``: 0 <= start < stop, step >= 1."""
    parts = str(text).split(":")
    try:
        if len(parts) not in (2, 3):
            raise ValueError
        start, stop = int(parts[0]), int(parts[1])
        step = int(parts[2]) if len(parts) == 3 else 1
    except ValueError:
        raise InputError(f"{option} must be START:STOP[:STEP] (e.g. 500:600:5), got {text!r}") from None
    if start < 0 or stop <= start or step < 1:
        raise InputError(f"{option}: needs 0 <= START < STOP and STEP >= 1, got {text!r}")
    return start, stop, step


def parse_count(text: str, *, option: str, minimum: int = 1) -> int:
    """An integer option that must be at least ``minimum``."""
    try:
        v = int(text)
    except (TypeError, ValueError):
        raise InputError(f"{option} must be an integer, got {text!r}") from None
    if v < minimum:
        raise InputError(f"{option} must be at least {minimum}, got {v}")
    return v


def flag_intrinsics(args, *, width: int = 0, height: int = 0, also: tuple = ()):
    """The camera the flags --intrinsics fx,fy,cx,cy (stated for ``width`` x ``height`` when given), --intrinsics-json
    or --camera give, None when none is; InputError when more than one of them, or of ``also`` ((flag, value)
    pairs of other ways to give it, e.g. --rig), is given."""
    from ..io import camera_preset, parse_intrinsics, read_intrinsics_json

    names = ["--intrinsics", "--intrinsics-json", "--camera", *(flag for flag, _ in also)]
    given = [v for v in (args.intrinsics, args.intrinsics_json, args.camera, *(v for _, v in also)) if v]
    if len(given) > 1:
        raise InputError(f"give only one of {', '.join(names)}")
    if args.intrinsics:
        return parse_intrinsics(args.intrinsics, width=width, height=height)
    if args.intrinsics_json:
        return read_intrinsics_json(args.intrinsics_json)
    if args.camera:
        return camera_preset(args.camera)
    return None
