"""What the benchmark scripts share at their command line: argparse types for sizes, frame slices and counts
(depthfill's own parsers: a bad value is argparse's one-line usage error), and `run_script`, which prints an input
error (a dataset folder that is not one, a checkpoint that does not load) on one line and exits with status 2,
as the `depthfill` command does, instead of a traceback."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from depthfill.commands._args import parse_count, parse_size, parse_sizes, parse_slice
from depthfill.errors import InputError, SolverError


def _arg_type(fn, name: str):
    def parse(text):
        try:
            return fn(text, option="VALUE")
        except InputError as exc:  # argparse prints "PROG: error: argument --X: MESSAGE" and exits 2
            message = str(exc)
            for head in ("VALUE: ", "VALUE "):
                message = message.removeprefix(head)
            raise argparse.ArgumentTypeError(message) from None
    parse.__name__ = name  # what argparse names in its message when the type raises something else
    return parse


size_arg = _arg_type(lambda t, option: parse_size(t, option=option, minimum=16), "size")
sizes_arg = _arg_type(parse_sizes, "sizes")
slice_arg = _arg_type(parse_slice, "frames")
positive_int = _arg_type(lambda t, option: parse_count(t, option=option), "positive int")


def run_script(main) -> int:
    """``sys.exit(run_script(main))``: main's status; an InputError / SolverError / OSError is one line and status 2."""
    prog = Path(sys.argv[0]).name
    try:
        return int(main() or 0)
    except (InputError, SolverError) as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
    except OSError as exc:
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"{prog}: error: {where}{exc.strerror or exc}", file=sys.stderr)
    return 2
