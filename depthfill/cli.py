"""The `depthfill` command line: argparse at the edge, library calls only.

Each subcommand lives in depthfill/commands/<name>.py and provides ``register(subparsers)``, which adds
its parser and sets ``func`` (called with the parsed namespace, returning an exit status).
"""
from __future__ import annotations

import argparse
import importlib
import sys

from ._version import __version__
from .errors import InputError, SolverError

#: Subcommand modules (depthfill/commands/<name>.py), in help order.
COMMANDS = ("complete", "depth2depth", "demo", "make_dataset", "calibrate_rig", "train", "benchmark")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="depthfill", description="Complete the holes of RGB-D depth images.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="examples:\n"
               "  depthfill demo                       # the bundled frames -> out/demo/\n"
               "  depthfill complete --color color.png --depth depth.png --camera kinect-v1 -o completed.png\n"
               "  depthfill complete --input SEQUENCE_DIR --out OUT_DIR --save panel,ply,json\n"
               "  depthfill COMMAND --help             # every command's options and examples")
    parser.add_argument("--version", action="version", version=f"depthfill {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMANDS:
        importlib.import_module(f"depthfill.commands.{name}").register(sub)
    return parser


#: Options whose value may start with "-" (a negative number first): "--intrinsics -525,..." is read as
#: "--intrinsics=-525,..." instead of argparse's "expected one argument".
NEGATIVE_VALUE_OPTIONS = ("--intrinsics",)


def _join_negative_values(argv: list[str]) -> list[str]:
    out, i = [], 0
    while i < len(argv):
        a = argv[i]
        if a in NEGATIVE_VALUE_OPTIONS and i + 1 < len(argv) and argv[i + 1][:1] == "-" \
                and argv[i + 1][1:2].isdigit() | (argv[i + 1][1:2] == "."):
            out.append(f"{a}={argv[i + 1]}")
            i += 2
            continue
        out.append(a)
        i += 1
    return out


def _command_parser(parser: argparse.ArgumentParser, command: str | None) -> argparse.ArgumentParser | None:
    """The subcommand's own parser (None for no or an unknown command)."""
    sub = next((a for a in parser._actions if isinstance(a, argparse._SubParsersAction)), None)
    return sub.choices.get(command) if sub is not None and command else None


def _with_flag(parser: argparse.ArgumentParser, command: str, message: str) -> str:
    """A library message that opens with an option's Python name ("adapt_threshold (degrees) must be ...") with
    the command's flag for it in front ("--adapt-threshold: adapt_threshold ..."), so the user sees what to change."""
    cmd = _command_parser(parser, command)
    if cmd is None:
        return message
    head = message.split(" ", 1)[0].rstrip(":")
    for action in cmd._actions:
        if action.dest == head and action.option_strings and not message.startswith("-"):
            return f"{action.option_strings[-1]}: {message}"
    return message


def main(argv=None) -> int:
    parser = build_parser()
    argv = _join_negative_values(list(sys.argv[1:] if argv is None else argv))
    args, extra = parser.parse_known_args(argv)
    if extra:  # said by the command's own parser (its usage line, not the top level's)
        (_command_parser(parser, getattr(args, "command", None)) or parser).error(
            f"unrecognized arguments: {' '.join(extra)}")
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    from .commands import cli_warnings

    cli_warnings(args.command)
    restore = _exit_on_sigterm()
    try:
        return int(args.func(args) or 0)
    except (InputError, SolverError) as exc:
        print(f"depthfill {args.command}: error: {_with_flag(parser, args.command, str(exc))}", file=sys.stderr)
        return 2
    except OSError as exc:  # a path the user gave: an existing file where a folder goes, no permission, no space
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"depthfill {args.command}: error: {where}{exc.strerror or exc}", file=sys.stderr)
        return 2
    except RuntimeError as exc:
        if not str(exc).startswith("Symlink loop"):  # pathlib's resolve() of a path the user gave
            raise
        print(f"depthfill {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    finally:
        restore()


def _exit_on_sigterm():
    """SIGTERM (``timeout``, ``kill``, a scheduler's stop) raises SystemExit(143) in the main thread, so that a
    command cleans up as on Ctrl-C (its staging folders, temporary files, worker processes) instead of dying where
    it stands; only where nobody else handles SIGTERM. Returns the function that puts the old handler back."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread() \
            or signal.getsignal(signal.SIGTERM) is not signal.SIG_DFL:
        return lambda: None

    def on_term(signum, frame):
        raise SystemExit(128 + signum)

    signal.signal(signal.SIGTERM, on_term)
    return lambda: signal.signal(signal.SIGTERM, signal.SIG_DFL)


if __name__ == "__main__":
    sys.exit(main())
