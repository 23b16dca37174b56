"""Folder mode (issue 14): every frame that can be done is done, every bad one is reported by name with its
reason, the run exits non-zero, and a summary says how many were done / skipped / failed."""
import os
import subprocess
import sys

import pytest

from tests.conftest import pair_folder

from .conftest import K_ARGS


def _seq(d, n=4):
    return pair_folder(d, n)


def _run(cli, seq, out, *extra):
    return cli("complete", "--input", seq, "--out", out, *K_ARGS, "--method", "smooth", *extra)


def test_bad_first_frame_does_not_abort_the_run(frame, cli):
    d, _ = frame
    seq = _seq(d)
    (seq / "f0_depth.png").write_bytes(b"\x89PNG\r\n\x1a\ntruncated")
    rc, out, err = _run(cli, seq, d / "res", "--workers", "1")
    assert rc == 1
    assert "f0: error:" in err and "unreadable" in err
    assert sorted(p.name for p in (d / "res").glob("f*")) == [f"f{i}.depth.png" for i in (1, 2, 3)]
    assert "4 frame(s): 3 done, 0 skipped (already done), 1 failed" in out


def test_unexpected_error_in_one_frame_does_not_end_the_run(frame, cli, monkeypatch):
    import depthfill.pipeline as pipeline

    real = pipeline.complete
    calls = []

    def flaky(color, raw, K, **kw):
        calls.append(1)
        if len(calls) == 2:
            raise ZeroDivisionError("a bug")
        return real(color, raw, K, **kw)
    monkeypatch.setattr(pipeline, "complete", flaky)
    d, _ = frame
    seq = _seq(d)
    rc, out, err = _run(cli, seq, d / "res", "--workers", "1")
    assert rc == 1
    assert "f1: error: unexpected ZeroDivisionError: a bug" in err
    assert sorted(p.name for p in (d / "res").glob("f*")) == [f"f{i}.depth.png" for i in (0, 2, 3)]
    assert "3 done, 0 skipped (already done), 1 failed" in out


@pytest.mark.slow
def test_bad_pfm_in_a_worker_pool_is_reported_and_later_frames_done(frame):
    d, depth = frame
    seq = d / "seq"
    seq.mkdir()
    from depthfill.io import write_pfm

    raw = depth.copy()
    raw[10:25, 20:40] = 0
    for i in range(4):
        (seq / f"f{i}_color.png").write_bytes((d / "c.png").read_bytes())
        write_pfm(seq / f"f{i}_depth.pfm", raw)
    (seq / "f1_depth.pfm").write_bytes(b"Pf\nnot a size\n-1.0\n")
    r = subprocess.run([sys.executable, "-m", "depthfill.cli", "complete", "--input", str(seq), "--out",
                        str(d / "res"), *K_ARGS, "--method", "smooth", "--workers", "2"],
                       capture_output=True, text=True, env={**os.environ, "OMP_NUM_THREADS": "1"})
    assert r.returncode == 1, r.stderr
    assert "Traceback" not in r.stderr and "f1: error:" in r.stderr and "malformed PFM size line" in r.stderr
    assert sorted(p.name for p in (d / "res").glob("f*")) == [f"f{i}.depth.png" for i in (0, 2, 3)]


def test_stale_temporary_of_a_killed_run_is_removed(frame, cli):
    d, _ = frame
    seq = _seq(d, 2)
    res = d / "res"
    res.mkdir()
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    stale = res / f".f0.depth.png.tmp{dead.pid}.png"
    stale.write_bytes(b"partial")
    keep = res / "notes.txt"
    keep.write_text("mine")
    rc, out, err = _run(cli, seq, res, "--workers", "1")
    assert rc == 0, err
    assert not stale.exists() and keep.exists()
    assert sorted(p.name for p in res.iterdir()) == [".depthfill.lock", "depthfill-run.json", "f0.depth.png",
                                                     "f1.depth.png", "notes.txt"]


def test_resumed_run_counts_skipped_frames(frame, cli):
    d, _ = frame
    seq = _seq(d, 2)
    assert _run(cli, seq, d / "res", "--workers", "1")[0] == 0
    rc, out, _ = _run(cli, seq, d / "res", "--workers", "1")
    assert rc == 0 and "2 frame(s): 0 done, 2 skipped (already done), 0 failed" in out


def test_out_that_is_a_file(frame, cli):
    d, _ = frame
    seq = _seq(d, 1)
    (d / "res").write_text("x")
    rc, _, err = _run(cli, seq, d / "res", "--workers", "1")
    assert rc == 2 and "is a file, not a folder" in err


def test_a_worker_that_cannot_start_stops_the_run_with_its_reason(frame):
    """A multiprocessing.Pool restarts a worker whose initializer raised, for ever (each printing a traceback): the
    worker keeps its start error and the first frame it is given stops the run with it, one line, exit 2."""
    d, _ = frame
    seq = _seq(d)
    (d / "bad.pt").write_text("not a checkpoint")
    r = subprocess.run([sys.executable, "-m", "depthfill.cli", "complete", "--input", str(seq), "--out",
                        str(d / "res"), *K_ARGS, "--model", str(d / "bad.pt"), "--workers", "2"],
                       capture_output=True, text=True, timeout=120, env={**os.environ, "OMP_NUM_THREADS": "1"})
    assert r.returncode == 2, r.stderr
    assert "Traceback" not in r.stderr
    assert "error: a worker could not start: checkpoint" in r.stderr and "bad.pt cannot be read" in r.stderr
    assert "weights_only=False" not in r.stderr  # torch's advice to run the file's code is not passed on
    r = subprocess.run([sys.executable, "-m", "depthfill.cli", "complete", "--input", str(seq), "--out",
                        str(d / "res2"), *K_ARGS, "--method", "smooth", "--threads", "-3", "--workers", "2"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "threads must be a positive integer" in r.stderr and "Traceback" not in r.stderr


def test_a_resume_with_other_settings_is_refused_not_mixed(frame, cli):
    """Finished frames are skipped on a resume, so a resume with other settings would leave the old results beside
    new ones: refused, naming what differs, unless --overwrite (which redoes every frame)."""
    d, _ = frame
    seq, res = _seq(d), d / "res"
    rc, out, err = _run(cli, seq, res, "--workers", "1", "--limit", "2")
    assert rc == 0, err
    rc, out, err = _run(cli, seq, res, "--workers", "1")  # the same settings, more frames: resumed
    assert rc == 0 and "2 skipped (already done)" in out, err
    mtime = (res / "f0.depth.png").stat().st_mtime_ns
    rc, out, err = _run(cli, seq, res, "--workers", "1", "--max-range", "2")
    assert rc == 2 and "holds frames completed with other settings (options.max_range differ)" in err
    assert (res / "f0.depth.png").stat().st_mtime_ns == mtime
    rc, out, err = _run(cli, seq, res, "--workers", "1", "--max-range", "2", "--overwrite")
    assert rc == 0 and "4 done" in out and (res / "f0.depth.png").stat().st_mtime_ns != mtime
    rc, out, err = _run(cli, seq, res, "--workers", "1", "--max-range", "2")  # the new settings were recorded
    assert rc == 0 and "4 skipped" in out


def test_an_interrupted_overwrite_resumes_without_mixing_settings(frame, cli, monkeypatch):
    """--overwrite removes the earlier outputs of the frames it redoes before starting, so a run interrupted half
    way and resumed without --overwrite redoes the rest instead of keeping the old settings' frames as done."""
    import depthfill.commands.complete as cmd

    d, _ = frame
    seq, res = _seq(d), d / "res"
    assert _run(cli, seq, res, "--workers", "1")[0] == 0
    real, calls = cmd._do_frame, []

    def interrupted_after_two(job):
        if len(calls) == 2:
            raise KeyboardInterrupt
        calls.append(job.name)
        return real(job)
    monkeypatch.setattr(cmd, "_do_frame", interrupted_after_two)
    rc, out, err = _run(cli, seq, res, "--workers", "1", "--max-range", "2", "--overwrite")
    assert rc == 130 and "removed the earlier outputs of 4 frame(s) (4 files)" in out
    assert "the same command without --overwrite resumes" in err
    monkeypatch.setattr(cmd, "_do_frame", real)
    rc, out, err = _run(cli, seq, res, "--workers", "1", "--max-range", "2")
    assert rc == 0 and "4 frame(s): 2 done, 2 skipped (already done), 0 failed" in out, err


def test_outputs_that_no_run_recorded_are_not_taken_as_done(frame, cli):
    """An --out holding files with the outputs' names but no run record (a copy of the sequence, a deleted
    record) is refused: those files are not known to be completions."""
    import shutil

    d, _ = frame
    seq, res = _seq(d), d / "res"
    res.mkdir()
    shutil.copy(seq / "f0_depth.png", res / "f0.depth.png")  # a raw depth under an output's name
    rc, out, err = _run(cli, seq, res, "--workers", "1")
    assert rc == 2 and "holds files with this run's output names that no depthfill run recorded (1, e.g. " \
                       "f0.depth.png" in err
    assert not (res / "depthfill-run.json").exists()
    rc, out, err = _run(cli, seq, res, "--workers", "1", "--overwrite")
    assert rc == 0 and "4 done" in out


def test_overwrite_with_other_settings_leaves_no_frame_of_the_earlier_run(frame, cli):
    """--overwrite removed only the files the new run writes (its --save kinds, its --limit frames) and then recorded
    the new settings: the earlier run's other files were taken as done by the next resume."""
    d, _ = frame
    seq, res = _seq(d), d / "res"
    assert _run(cli, seq, res, "--workers", "1", "--save", "json")[0] == 0
    rc, out, err = _run(cli, seq, res, "--workers", "1", "--max-range", "2", "--overwrite", "--limit", "1")
    assert rc == 0 and "removed the earlier outputs of 4 frame(s) (8 files)" in out, err
    assert sorted(p.name for p in res.glob("f*")) == ["f0.depth.png"]
    rc, out, err = _run(cli, seq, res, "--workers", "1", "--max-range", "2", "--save", "json")
    assert rc == 0 and "4 frame(s): 4 done, 0 skipped" in out, err  # f0 again too: its json was not there
    rc, out, err = _run(cli, seq, res, "--workers", "1", "--max-range", "2", "--save", "json", "--overwrite",
                        "--limit", "1")  # the same settings: only the frame to redo
    assert rc == 0 and "removed the earlier outputs of 1 frame(s) (2 files)" in out
    assert len(list(res.glob("f*.json"))) == 4


def test_a_resume_from_another_input_or_edited_frames_is_not_taken_as_done(frame, cli):
    """The run record names the input folder (another sequence with the same frame names was 'already done') and
    each finished frame's input files (size and time): a frame whose inputs changed is completed again."""
    import shutil

    d, _ = frame
    seq, res = _seq(d, 3), d / "res"
    assert _run(cli, seq, res, "--workers", "1")[0] == 0
    other = d / "other"
    shutil.copytree(seq, other)
    rc, out, err = _run(cli, other, res, "--workers", "1")
    assert rc == 2 and "(input differ)" in err
    st = (seq / "f1_depth.png").stat()
    os.utime(seq / "f1_depth.png", ns=(st.st_atime_ns, st.st_mtime_ns + 10 ** 9))
    rc, out, err = _run(cli, seq, res, "--workers", "1")
    assert rc == 0 and "1 frame(s) whose input files changed since they were completed, or that the run" in err
    assert "3 frame(s): 1 done, 2 skipped" in out
    rc, out, err = _run(cli, seq, res, "--workers", "1")
    assert rc == 0 and "0 done, 3 skipped" in out  # recorded again


def test_two_frames_of_one_name_and_out_among_the_inputs_are_refused(frame, cli, tmp_path):
    d, _ = frame
    seq = _seq(d, 2)
    rc, out, err = _run(cli, seq, seq / "sub", "--workers", "1")  # a subfolder of its own: fine
    assert rc == 0, err
    rw = tmp_path / "rw"
    for sub in ("color", "depth"):
        (rw / sub).mkdir(parents=True)
    (rw / "color" / "000000.png").write_bytes((d / "c.png").read_bytes())
    (rw / "depth" / "000000.png").write_bytes((d / "d.png").read_bytes())
    rc, out, err = _run(cli, rw, rw / "depth", "--workers", "1")
    assert rc == 2 and "holds input files (000000.png)" in err
    from depthfill.commands.complete import _check_unique_names
    from depthfill.errors import InputError
    from depthfill.io.layouts import FrameFiles

    with pytest.raises(InputError, match="two frames are both named 'a__b__f'"):
        _check_unique_names(rw, [FrameFiles("a__b__f", rw / "1.png", rw / "1d.png"),
                                 FrameFiles("a__b__f", rw / "2.png", rw / "2d.png")])


def test_a_folder_of_one_color_and_one_depth_is_one_frame_and_second_files_are_named(frame, cli, tmp_path):
    """The README's own sample folder (color.png + depth.png) is one frame named as the folder; x_color.jpg beside
    x_color.png is listed as not used, not silently dropped."""
    d, _ = frame
    one = tmp_path / "scene"
    one.mkdir()
    (one / "color.png").write_bytes((d / "c.png").read_bytes())
    (one / "depth.png").write_bytes((d / "d.png").read_bytes())
    rc, out, err = _run(cli, one, tmp_path / "o1", "--workers", "1")
    assert rc == 0 and (tmp_path / "o1" / "scene.depth.png").is_file(), err
    seq = _seq(d, 2)
    (seq / "f0_color.jpg").write_bytes((d / "c.png").read_bytes())
    rc, out, err = _run(cli, seq, tmp_path / "o2", "--workers", "1")
    assert rc == 0 and "f0_color.jpg (a second color file for f0_color.png's frame)" in err  # the PNG is used


def test_the_run_record_and_frame_json_say_the_depth_files_units(frame, cli):
    import json

    d, _ = frame
    seq, res = _seq(d, 1), d / "res"
    assert _run(cli, seq, res, "--workers", "1", "--save", " json, panel")[0] == 0  # spaces in --save
    rec = json.loads((res / "depthfill-run.json").read_text())
    assert rec["out_scale"] == 1000.0 and rec["depth_scale"] == 1000.0 and rec["input"] == str(seq.resolve())
    assert json.loads((res / "f0.json").read_text())["depth_file_scale"] == 1000.0


def test_a_frame_of_another_size_is_completed_with_the_intrinsics_fitted_to_it(frame, cli):
    """As one frame or complete() takes intrinsics stated for another size of the same aspect (rescaled), so does
    a folder whose frames are not all of the first one's size; another aspect is refused for that frame only."""
    import cv2

    d, _ = frame
    seq = _seq(d, 3)
    c, dep = cv2.imread(str(d / "c.png")), cv2.imread(str(d / "d.png"), cv2.IMREAD_UNCHANGED)
    h, w = dep.shape
    cv2.imwrite(str(seq / "f1_color.png"), cv2.resize(c, (w // 2, h // 2), interpolation=cv2.INTER_AREA))
    cv2.imwrite(str(seq / "f1_depth.png"), cv2.resize(dep, (w // 2, h // 2), interpolation=cv2.INTER_NEAREST))
    cv2.imwrite(str(seq / "f2_color.png"), c[:, : w // 2])
    cv2.imwrite(str(seq / "f2_depth.png"), dep[:, : w // 2])
    rc, out, err = _run(cli, seq, d / "res", "--workers", "1")
    assert rc == 1 and "3 frame(s): 2 done" in out and "f2: error:" in err and "another" in err, err
    assert cv2.imread(str(d / "res" / "f1.depth.png"), cv2.IMREAD_UNCHANGED).shape == (h // 2, w // 2)


def test_a_run_recorded_by_an_older_depthfill_resumes(frame, cli):
    """Records written before the input folder, the resolved units and the network's digest were kept (depth_scale
    "auto", out_scale null, fewer options) resume as before instead of 'out_scale differ'."""
    import json

    d, _ = frame
    seq, res = _seq(d, 2), d / "res"
    assert _run(cli, seq, res, "--workers", "1")[0] == 0
    rec = json.loads((res / "depthfill-run.json").read_text())
    old = {k: rec[k] for k in ("options", "model", "adapt_sequence", "intrinsics", "depth_encoding", "rig",
                               "resize", "out_ext")}
    old.update(depth_scale="auto", out_scale=None)
    old["options"] = {k: v for k, v in old["options"].items() if k != "border_band"}
    (res / "depthfill-run.json").write_text(json.dumps(old))
    rc, out, err = _run(cli, seq, res, "--workers", "1")
    assert rc == 0 and "0 done, 2 skipped" in out, err
    (res / "depthfill-run.json").write_text("{not json")
    rc, out, err = _run(cli, seq, res, "--workers", "1")
    assert rc == 2 and "is unreadable" in err
    rc, out, err = _run(cli, seq, res, "--workers", "1", "--overwrite")  # replaces it
    assert rc == 0 and "2 done" in out, err


def test_a_changed_frame_whose_redo_fails_is_not_taken_as_done(frame, cli, monkeypatch):
    import depthfill.commands.complete as cmd

    d, _ = frame
    seq, res = _seq(d, 2), d / "res"
    assert _run(cli, seq, res, "--workers", "1")[0] == 0
    st = (seq / "f1_depth.png").stat()
    os.utime(seq / "f1_depth.png", ns=(st.st_atime_ns, st.st_mtime_ns + 10 ** 9))
    real = cmd._do_frame
    monkeypatch.setattr(cmd, "_do_frame", lambda job: (job.name, "disk on fire", 0.0))
    rc, out, err = _run(cli, seq, res, "--workers", "1")
    assert rc == 1 and "f1: error: disk on fire" in err
    monkeypatch.setattr(cmd, "_do_frame", real)
    rc, out, err = _run(cli, seq, res, "--workers", "1")  # f1's old outputs are still there: done again
    assert rc == 0 and "2 frame(s): 1 done, 1 skipped" in out, err


def test_sigterm_says_it_stopped_and_cleans_up(frame, cli, monkeypatch):
    import depthfill.commands.complete as cmd

    d, _ = frame
    seq, res = _seq(d, 3), d / "res"
    real, calls = cmd._do_frame, []

    def stopped_after_one(job):
        if calls:
            raise SystemExit(143)  # what cli._exit_on_sigterm raises
        calls.append(job.name)
        return real(job)
    monkeypatch.setattr(cmd, "_do_frame", stopped_after_one)
    rc, out, err = _run(cli, seq, res, "--workers", "1", "--quiet")
    assert rc == 143 and "[complete] stopped: 1 of 3 frames finished in this run" in err
    assert not [p for p in res.glob(".*") if p.name != ".depthfill.lock"] and "%|" not in err  # no temporaries;
    # no progress bar with --quiet
    monkeypatch.setattr(cmd, "_do_frame", real)
    rc, out, err = _run(cli, seq, res, "--workers", "1")
    assert rc == 0 and "2 done, 1 skipped" in out


def test_input_dot_and_symlinked_inputs(frame, cli, tmp_path, monkeypatch):
    """`--input .` on a folder of one color.png + depth.png names the frame after the folder (it was '', written as
    OUT.depth.png beside OUT); an --out holding symlinks to the inputs is refused like one holding the files."""
    d, _ = frame
    one = tmp_path / "scene"
    one.mkdir()
    (one / "color.png").write_bytes((d / "c.png").read_bytes())
    (one / "depth.png").write_bytes((d / "d.png").read_bytes())
    monkeypatch.chdir(one)
    rc, out, err = _run(cli, ".", tmp_path / "o", "--workers", "1")
    assert rc == 0 and (tmp_path / "o" / "scene.depth.png").is_file(), err
    rw = tmp_path / "rw"  # a Redwood-style sequence of symlinks
    for sub, name in (("color", "color.png"), ("depth", "depth.png")):
        (rw / sub).mkdir(parents=True)
        (rw / sub / "000000.png").symlink_to(one / name)
    rc, out, err = _run(cli, rw, rw / "depth", "--workers", "1")  # the folder the links are listed in
    assert rc == 2 and "holds input files (000000.png)" in err
    rc, out, err = _run(cli, rw, one, "--workers", "1")  # the links' targets' folder
    assert rc == 2 and "holds input files" in err


def test_a_resume_over_an_edited_rig_file_is_refused(frame, cli, tmp_path):
    """The run record kept only the rig's path: a re-calibrated rig file resumed over frames of the old rig."""
    import json

    import numpy as np

    from depthfill.geometry.register import Rig, write_rig_json
    from depthfill.types import Intrinsics

    d, _ = frame
    seq, res = _seq(d, 2), d / "res"
    K = Intrinsics(60.0, 60.0, 31.5, 23.5, 64, 48)
    T = np.eye(4)
    T[0, 3] = -0.001
    write_rig_json(tmp_path / "rig.json", Rig(K, K, T, "mine"))
    rc, out, err = cli("complete", "--input", seq, "--out", res, "--method", "smooth", "--rig", tmp_path / "rig.json",
                       "--workers", "1")
    assert rc == 0, err
    rec = json.loads((tmp_path / "rig.json").read_text())
    rec["color_from_depth"][0][3] = -0.002
    (tmp_path / "rig.json").write_text(json.dumps(rec))
    rc, out, err = cli("complete", "--input", seq, "--out", res, "--method", "smooth", "--rig", tmp_path / "rig.json",
                       "--workers", "1")
    assert rc == 2 and "rig_record differ" in err


def test_a_second_run_into_the_same_out_is_refused_while_the_first_runs(frame, cli):
    """Nothing stopped two runs writing into one --out (both completed the same frames; an --overwrite of one could
    delete the other's files): the first holds a flock on OUT/.depthfill.lock, which names it; the kernel frees it
    when that process ends, however it ends."""
    d, _ = frame
    seq, res = _seq(d, 2), d / "res"
    res.mkdir()
    code = ("import fcntl, os, sys, time; fd = os.open(sys.argv[1], os.O_RDWR | os.O_CREAT); "
            "fcntl.flock(fd, fcntl.LOCK_EX); os.write(fd, b'process 4242 on elsewhere'); print('held', flush=True); "
            "time.sleep(60)")
    holder = subprocess.Popen([sys.executable, "-c", code, str(res / ".depthfill.lock")], stdout=subprocess.PIPE,
                              text=True)
    try:
        assert holder.stdout.readline().strip() == "held"
        rc, out, err = _run(cli, seq, res, "--workers", "1")
        assert rc == 2 and "is in use by depthfill complete --input (process 4242 on elsewhere" in err
        assert not list(res.glob("f*"))
    finally:
        holder.kill()  # SIGKILL: no cleanup of its own, the kernel releases the lock
        holder.wait()
    rc, out, err = _run(cli, seq, res, "--workers", "1")
    assert rc == 0 and "2 done" in out and (res / ".depthfill.lock").read_text() == ""  # free again


def test_overwrite_with_limit_keeps_the_record_honest(frame, cli):
    """--overwrite --limit 1 with the same settings dropped the other frames' stamps (their later edits were never
    seen); with an unreadable record and another method, the other frames' old outputs were later skipped as done.
    A record lists the frames it vouches for; a frame it does not list is completed again."""
    d, _ = frame
    seq, res = _seq(d, 3), d / "res"
    assert _run(cli, seq, res, "--workers", "1")[0] == 0
    assert _run(cli, seq, res, "--workers", "1", "--overwrite", "--limit", "1")[0] == 0
    st = (seq / "f2_depth.png").stat()
    os.utime(seq / "f2_depth.png", ns=(st.st_atime_ns, st.st_mtime_ns + 10 ** 9))
    rc, out, err = _run(cli, seq, res, "--workers", "1")
    assert rc == 0 and "3 frame(s): 1 done, 2 skipped" in out, err  # f2's edit seen
    (res / "depthfill-run.json").write_text("{broken")
    rc, out, err = _run(cli, seq, res, "--workers", "1", "--overwrite", "--limit", "1", "--method", "tgv")
    assert rc == 0, err
    rc, out, err = _run(cli, seq, res, "--workers", "1", "--method", "tgv")
    assert rc == 0 and "3 frame(s): 2 done, 1 skipped" in out, err  # f1, f2 were smooth's: done again with tgv


def test_a_dataset_folder_completes_its_raw_depth_with_its_own_camera(tmp_path, cli):
    """A folder make-dataset built has color/ and depth/: it was read as a Redwood sequence, so its *targets*
    (depth/, 4000 per metre) were completed as millimetres (4x too far) with a preset camera. Its raw depth (raw/)
    is what is completed, at 4000 per metre, with the manifest's intrinsics."""
    import json

    import numpy as np

    from depthfill.data.format import write_manifest, write_sample
    from depthfill.io import read_depth
    from depthfill.types import Intrinsics

    H, W = 24, 32
    K = Intrinsics(30.0, 30.0, 15.5, 11.5, W, H)
    gt = np.full((H, W), 1.5, np.float32)
    raw = gt.copy()
    raw[8:12, 10:14] = 0
    normals = np.zeros((H, W, 3), np.float32)
    normals[..., 2] = -1
    root = tmp_path / "ds"
    write_sample(root, "f000", color=np.full((H, W, 3), 90, np.uint8), raw=raw, depth=gt, normals=normals,
                 boundary=np.zeros((H, W), np.uint8), color_ext="png")
    write_manifest(root, kind="synth", intrinsics=K, samples=[{"name": "f000", "split": "val"}], color_ext="png")
    rc, out, err = cli("complete", "--input", root, "--out", tmp_path / "o", "--method", "smooth", "--workers", "1")
    assert rc == 0 and "layout dataset" in out, err
    done = read_depth(tmp_path / "o" / "f000.depth.png", scale=4000)
    np.testing.assert_allclose(done, 1.5, atol=1e-3)
    assert json.loads((tmp_path / "o" / "depthfill-run.json").read_text())["intrinsics"]["fx"] == 30.0
