"""The option parsers the commands and the benchmark scripts share (depthfill.commands._args, benchmarks/_args.py):
exact values for good input, one message naming the option for bad input, and a script's exit status 2."""
import subprocess
import sys
from pathlib import Path

import pytest

from depthfill.commands._args import parse_count, parse_size, parse_sizes, parse_slice
from depthfill.errors import InputError

REPO = Path(__file__).resolve().parents[2]


def test_parse_size_values():
    assert parse_size("320x240") == (320, 240)
    assert parse_size(" 64X48 ") == (64, 48)
    assert parse_sizes("320x256,640x480") == [(320, 256), (640, 480)]
    assert parse_slice("500:600:5") == (500, 600, 5)
    assert parse_slice("0:3") == (0, 3, 1)
    assert parse_count("3", option="--n") == 3


@pytest.mark.parametrize("call, match", [
    (lambda: parse_size("320", option="--size"), r"--size must be WIDTHxHEIGHT"),
    (lambda: parse_size("320x240x3"), r"WIDTHxHEIGHT"),
    (lambda: parse_size("0x240"), r"1 to 8192"),
    (lambda: parse_size("8x8", option="--output-size", minimum=16), r"--output-size: width and height must be 16"),
    (lambda: parse_size("9000x10"), r"8192"),
    (lambda: parse_sizes(","), r"at least one"),
    (lambda: parse_slice("5"), r"--frames must be START:STOP"),
    (lambda: parse_slice("5:3"), r"START < STOP"),
    (lambda: parse_slice("0:10:0"), r"STEP >= 1"),
    (lambda: parse_slice("-1:10"), r"0 <= START"),
    (lambda: parse_count("0", option="--repeats"), r"--repeats must be at least 1, got 0"),
    (lambda: parse_count("two", option="--repeats"), r"--repeats must be an integer"),
])
def test_bad_values_name_the_option(call, match):
    with pytest.raises(InputError, match=match):
        call()


def test_cli_size_messages(capsys, tmp_path):
    """make-dataset's --size and complete's --output-size go through parse_size (one line, status 2)."""
    from depthfill.cli import main

    assert main(["make-dataset", "synth", str(tmp_path / "out"), "--scenes", "1", "--views-per-scene", "1",
                 "--seed", "0", "--size", "10"]) == 2
    assert "--size must be WIDTHxHEIGHT (e.g. 320x240), got '10'" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()
    assert main(["complete", "--color", "c.png", "--depth", "d.png", "--camera", "kinect-v1", "-o",
                 str(tmp_path / "o.png"), "--output-size", "8x8"]) == 2
    assert "--output-size: width and height must be 16 to 1000000 pixels, got '8x8'" in capsys.readouterr().err


@pytest.mark.parametrize("argv, message", [
    (["bench_solver.py", "--sizes", "320"], "argument --sizes: must be WIDTHxHEIGHT"),
    (["bench_solver.py", "--repeats", "0"], "argument --repeats: must be at least 1, got 0"),
    (["bench_complete.py", "--frames", "5"], "argument --frames: must be START:STOP[:STEP]"),
    (["heldout_rooms.py", "--model", "m", "--data", "d", "--every", "0"], "argument --every: must be at least 1"),
    (["heldout_rooms.py", "--model", "compact", "--data", "/nonexistent-dataset"], "no such dataset folder"),
])
def test_benchmark_scripts_bad_values(argv, message):
    """A benchmark script's bad flag or input is one line on stderr and status 2, not a traceback."""
    r = subprocess.run([sys.executable, str(REPO / "benchmarks" / argv[0]), *argv[1:]], capture_output=True,
                       text=True, timeout=120)
    assert r.returncode == 2, r.stderr
    assert message in r.stderr
    assert "Traceback" not in r.stderr


def test_sigterm_exits_through_cleanup_and_the_old_handler_comes_back():
    """SIGTERM (timeout, kill) killed a command where it stood, leaving e.g. make-dataset's hidden staging folder
    beside OUT; now it raises SystemExit in the main thread, so the BaseException cleanups run."""
    import os
    import signal

    import pytest

    from depthfill.cli import _exit_on_sigterm

    before = signal.signal(signal.SIGTERM, signal.SIG_DFL)  # (a library imported by another test may hold it)
    restore = _exit_on_sigterm()
    try:
        with pytest.raises(SystemExit) as exc:
            os.kill(os.getpid(), signal.SIGTERM)  # (the handler runs at the next bytecode)
            for _ in range(1000):
                pass
        assert exc.value.code == 128 + signal.SIGTERM
    finally:
        restore()
        assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL
        signal.signal(signal.SIGTERM, before)
    signal.signal(signal.SIGTERM, lambda *a: None)  # someone else's handler is left alone
    try:
        _exit_on_sigterm()()
        assert signal.getsignal(signal.SIGTERM) is not signal.SIG_DFL
    finally:
        signal.signal(signal.SIGTERM, before)
