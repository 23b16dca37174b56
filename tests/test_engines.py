"""depthfill.engines and `depthfill complete --input --engine ray`: the same files as the local engine, a killed
worker's frames retried, resumable; depthfill.ray.complete_dataset on a Ray dataset.

The Ray tests start one local cluster (2 CPUs, a small object store) for the module and shut it down."""
from __future__ import annotations

import os
import signal
import threading
import time

import numpy as np
import pytest

from depthfill.cli import main
from depthfill.errors import InputError
from depthfill.io import write_color, write_depth

N_FRAMES = 10


def _frames(root, n=N_FRAMES, H=60, W=80):
    """n frames of a tilted plane with a hole that moves, NAME_color/NAME_depth pairs."""
    rng = np.random.default_rng(0)
    root.mkdir()
    yy, xx = np.mgrid[0:H, 0:W]
    for i in range(n):
        depth = (1.5 + 0.01 * xx + 0.005 * yy + 0.02 * i).astype(np.float32)
        depth[5 + i:25 + i, 20:40] = 0
        write_color(root / f"f{i:02d}_color.png", rng.integers(0, 255, (H, W, 3), dtype=np.uint8))
        write_depth(root / f"f{i:02d}_depth.png", depth, scale=1000)
    return root


@pytest.fixture(scope="module")
def tiny_model(tmp_path_factory):
    import torch

    from depthfill.model.checkpoint import save_model
    from depthfill.model.config import ModelConfig
    from depthfill.model.nets import build_model

    torch.manual_seed(0)
    cfg = ModelConfig(arch="compact", width=4, levels=2, native_width=32)
    return save_model(tmp_path_factory.mktemp("m") / "tiny.pt", build_model(cfg), cfg)


def _args(seq, out, model, *extra):
    return ["complete", "--input", str(seq), "--out", str(out), "--intrinsics", "70,70,39.5,29.5",
            "--model", str(model), "--save", "confidence,json", "--workers", "2", *extra]


def _untimed(rec):
    """A JSON record less its timings (keys ending in _s: the only part that differs run to run)."""
    if isinstance(rec, dict):
        return {k: _untimed(v) for k, v in rec.items() if not k.endswith("_s")}
    return rec


def _files(folder) -> dict[str, bytes]:
    """Output files by name, the JSON records less their timings."""
    import json

    out = {}
    for p in sorted(folder.iterdir()):
        data = p.read_bytes()
        if p.suffix == ".json":
            data = json.dumps(_untimed(json.loads(data)), sort_keys=True).encode()
        out[p.name] = data
    return out


def test_map_jobs_local_in_order_and_bad_engine():
    from depthfill.engines import map_jobs

    assert list(map_jobs(abs, [-1, 2, -3], engine="local", workers=1)) == [(0, True, 1), (1, True, 2), (2, True, 3)]
    with pytest.raises(InputError, match="--engine"):
        list(map_jobs(abs, [1], engine="dask"))


def test_engine_ray_without_ray_says_how_to_install(tmp_path, monkeypatch, capsys):
    import builtins

    real_import = builtins.__import__

    def no_ray(name, *a, **kw):
        if name == "ray" or name.startswith("ray."):
            raise ImportError("No module named 'ray'")
        return real_import(name, *a, **kw)

    seq = _frames(tmp_path / "seq", n=2)
    monkeypatch.setattr(builtins, "__import__", no_ray)
    assert main(["complete", "--input", str(seq), "--out", str(tmp_path / "o"), "--intrinsics", "70,70,39.5,29.5",
                 "--method", "smooth", "--engine", "ray"]) == 2
    assert "pip install 'depthfill[ray]'" in capsys.readouterr().err


@pytest.mark.slow
def test_engine_ray_equals_local_and_resumes(tmp_path, tiny_model, ray_cluster, capsys):
    seq = _frames(tmp_path / "seq")
    assert main(_args(seq, tmp_path / "local", tiny_model)) == 0
    capsys.readouterr()
    assert main(_args(seq, tmp_path / "ray", tiny_model, "--engine", "ray")) == 0
    assert f"{N_FRAMES} done, 0 skipped (already done), 0 failed" in capsys.readouterr().out
    local, ray_files = _files(tmp_path / "local"), _files(tmp_path / "ray")
    assert len(local) == 3 * N_FRAMES + 2 and local == ray_files  # byte for byte (json: less the timings), + settings
    # and the (free) folder lock
    # resumable: remove two frames' outputs, run again: only those are redone
    for p in (tmp_path / "ray").glob("f0[37].*"):
        p.unlink()
    mtime = (tmp_path / "ray" / "f00.depth.png").stat().st_mtime_ns
    assert main(_args(seq, tmp_path / "ray", tiny_model, "--engine", "ray")) == 0
    assert f"{N_FRAMES} frame(s): 2 done, {N_FRAMES - 2} skipped (already done), 0 failed" in capsys.readouterr().out
    assert (tmp_path / "ray" / "f00.depth.png").stat().st_mtime_ns == mtime
    assert _files(tmp_path / "ray") == local


@pytest.mark.slow
def test_engine_ray_killed_worker_frames_are_retried(tmp_path, tiny_model, ray_cluster, monkeypatch, capsys):
    """SIGKILL one worker as soon as the first frame is written: every frame still ends written once, with the
    local engine's bytes, and the summary counts them all done."""
    import depthfill.engines as engines

    seq = _frames(tmp_path / "seq", n=16)
    out = tmp_path / "ray"
    killed = {}

    def kill_first_worker(actors):
        pid = ray_cluster.get(actors[0].pid.remote())

        def killer():
            t_end = time.time() + 120
            while time.time() < t_end and not any(out.glob("*.depth.png")):
                time.sleep(0.01)
            os.kill(pid, signal.SIGKILL)
            killed["pid"] = pid

        threading.Thread(target=killer, daemon=True).start()

    real = engines.map_jobs
    monkeypatch.setattr(engines, "map_jobs", lambda *a, **kw: real(*a, on_start=kill_first_worker, **kw))
    assert main(_args(seq, out, tiny_model, "--engine", "ray")) == 0
    assert killed, "the worker was not killed"
    assert "16 frame(s): 16 done, 0 skipped (already done), 0 failed" in capsys.readouterr().out
    names = sorted(p.name for p in out.glob("f*"))
    assert names == sorted(f"f{i:02d}.{k}" for i in range(16) for k in ("depth.png", "confidence.png", "json"))
    monkeypatch.setattr(engines, "map_jobs", real)
    assert main(_args(seq, tmp_path / "local", tiny_model)) == 0
    assert _files(out) == _files(tmp_path / "local")


@pytest.mark.slow
def test_complete_dataset_on_a_ray_dataset(ray_cluster, tiny_model):
    import depthfill
    import depthfill.ray
    from depthfill.types import Intrinsics

    rng = np.random.default_rng(1)
    H, W = 48, 64
    yy, xx = np.mgrid[0:H, 0:W]
    rows = []
    for i in range(5):
        d = (2.0 + 0.01 * xx + 0.01 * i).astype(np.float32)
        d[10:20, 10 + i:30 + i] = 0
        rows.append({"id": i, "color": rng.integers(0, 255, (H, W, 3), dtype=np.uint8), "depth": d,
                     "intrinsics": np.array([60.0, 60.0, 31.5, 23.5])})
    ds = ray_cluster.data.from_items(rows)
    out = depthfill.ray.complete_dataset(ds, model=tiny_model, workers=2, batch_size=2).take_all()
    out = sorted(out, key=lambda r: int(r["id"]))  # Ray Data need not keep the order (a restarted actor reorders)
    assert [r["id"] for r in out] == list(range(5))
    for r, src in zip(out, rows):
        ref = depthfill.complete(src["color"], src["depth"], Intrinsics(60.0, 60.0, 31.5, 23.5, W, H),
                                 model=tiny_model, threads=1)
        np.testing.assert_array_equal(r["completed_depth"], ref.depth)
        assert r["confidence"].shape == (H, W) and r["error"] == ""
    # integer millimetres with depth_scale (they used to be cast to float and read as metres), a preset's name as
    # the intrinsics, and one bad row (no observed depth) reported in its own "error" column, the others completed
    mm = [dict(r, depth=np.rint(r["depth"] * 1000).astype(np.uint16)) for r in rows[:2]]
    mm[1] = dict(mm[1], depth=np.zeros((H, W), np.uint16))
    got = depthfill.ray.complete_dataset(ray_cluster.data.from_items(mm), model=tiny_model, workers=1, batch_size=2,
                                         depth_scale=1000).take_all()
    got = sorted(got, key=lambda r: int(r["id"]))
    ref = depthfill.complete(rows[0]["color"], mm[0]["depth"], Intrinsics(60.0, 60.0, 31.5, 23.5, W, H),
                             model=tiny_model, threads=1, depth_scale=1000)
    np.testing.assert_array_equal(got[0]["completed_depth"], ref.depth)
    assert got[0]["error"] == "" and "no observed pixel" in got[1]["error"] and not got[1]["completed_depth"].any()
    with pytest.raises(InputError, match="smoothness_weight"):
        depthfill.ray.complete_dataset(ds, model=tiny_model, smoothness_weight=-1)
    with pytest.raises(InputError, match="not a camera preset"):
        depthfill.ray.complete_dataset(ds, model=tiny_model, intrinsics="tumm")


def test_ray_actors_load_the_fcn_given_and_a_missing_checkpoint_fails_upfront(monkeypatch, tmp_path):
    import depthfill.pipeline
    import depthfill.ray
    from depthfill.errors import InputError

    loaded = []
    monkeypatch.setattr(depthfill.pipeline, "load_predictor", lambda path, **kw: loaded.append(path) or "net")
    depthfill.ray.DepthCompleter(method="fcn", model="my_fcn.pt")       # the FCN given (it was dropped)
    depthfill.ray.DepthCompleter(method="fcn")                           # else the bundled one
    depthfill.ray.DepthCompleter(method="smooth", model="x.pt")          # no network: nothing loaded
    assert loaded == ["my_fcn.pt", depthfill.pipeline.FCN_CHECKPOINT]
    pytest.importorskip("ray")
    with pytest.raises(InputError, match="does not exist"):
        depthfill.ray.complete_dataset(None, model=tmp_path / "missing.pt", intrinsics=(60, 60, 31.5, 23.5))


def test_ray_session_joins_the_cluster_ray_address_names(monkeypatch):
    """Under `ray job submit` / KubeRay RAY_ADDRESS names the cluster and ray.init refuses num_cpus there: the
    session passes num_cpus only for a private local cluster."""
    import depthfill.engines as engines

    calls = []

    class FakeRay:
        @staticmethod
        def is_initialized():
            return False

        @staticmethod
        def init(**kw):
            calls.append(kw)

        @staticmethod
        def shutdown():
            pass
    monkeypatch.setattr(engines, "require_ray", lambda: FakeRay)
    monkeypatch.delenv("RAY_ADDRESS", raising=False)
    with engines.ray_session(num_cpus=2):
        pass
    monkeypatch.setenv("RAY_ADDRESS", "10.0.0.1:6379")
    with engines.ray_session(num_cpus=2):
        pass
    with engines.ray_session(address="auto", num_cpus=2):
        pass
    assert calls[0]["num_cpus"] == 2 and "address" not in calls[0]
    assert "num_cpus" not in calls[1] and "address" not in calls[1]      # ray.init reads RAY_ADDRESS itself
    assert calls[2]["address"] == "auto" and "num_cpus" not in calls[2]


def test_more_ray_workers_than_the_cluster_has_cpus_still_finish(ray_cluster, capsys):
    """An actor the cluster cannot place never starts, and the jobs handed to it waited for ever (a 64-worker
    command on a smaller cluster): the actors are capped at the cluster's CPUs, with a note."""
    from depthfill.engines import map_jobs

    results = []
    worker = threading.Thread(target=lambda: results.extend(
        map_jobs(abs, [-1, 2, -3, 4, -5, 6], engine="ray", workers=5)), daemon=True)
    worker.start()
    worker.join(timeout=120)
    assert not worker.is_alive(), "map_jobs on Ray waits for actors the cluster cannot place"
    jobs = [-1, 2, -3, 4, -5, 6]
    assert sorted(results) == [(i, True, abs(v)) for i, v in enumerate(jobs)]
    assert "--workers 5: the cluster has 2 CPUs, so 2 workers run" in capsys.readouterr().err


# --- a worker that dies, a worker that cannot start, a job that raises: the same on both engines -------------
def _die_on_kill(v):
    """A job: the value, except "kill", which SIGKILLs its own worker process (as the OOM killer would)."""
    if v == "kill":
        os.kill(os.getpid(), signal.SIGKILL)
    if v == "raise":
        raise ValueError("a job's own error")
    return v


def _bad_start():
    raise InputError("no network here")


def _in_thread(fn, timeout=150):
    """fn() in a thread; fails (instead of hanging the suite) when it does not end within timeout."""
    out = []
    t = threading.Thread(target=lambda: out.append(fn()), daemon=True)
    t.start()
    t.join(timeout)
    assert not t.is_alive(), "map_jobs did not finish: it waits for a job that will never come back"
    return out[0]


def _by_index(results):
    return {i: (ok, v) for i, ok, v in results}


def test_local_pool_a_job_that_kills_its_worker_fails_alone_and_nothing_hangs():
    """multiprocessing.Pool waited for ever for the job of a worker killed by the OOM killer. Now the killer is
    reported failed after retries + 1 deaths, every other job (those in the pool with it too) completes, and a
    job's own exception is reported as such (the run goes on)."""
    from depthfill.engines import WorkerDied, map_jobs

    jobs = [0, 1, "kill", 3, 4, "raise", 6, 7]
    got = _by_index(_in_thread(lambda: list(map_jobs(_die_on_kill, jobs, engine="local", workers=2, retries=1))))
    assert sorted(got) == list(range(len(jobs)))
    assert got[2][0] is False and isinstance(got[2][1], WorkerDied) and got[2][1].attempts == 2
    assert got[5][0] is False and isinstance(got[5][1], ValueError) and "own error" in str(got[5][1])
    assert {i: v for i, (ok, v) in got.items() if ok} == {i: v for i, v in enumerate(jobs) if i not in (2, 5)}
    with pytest.raises(InputError, match="--retries must be >= 0"):
        list(map_jobs(abs, [1, 2], workers=2, retries=-1))


def test_local_pool_a_worker_that_cannot_start_raises_start_error_from_its_jobs():
    from depthfill.engines import WorkerStartError, map_jobs

    got = _in_thread(lambda: list(map_jobs(abs, [1, 2, 3], engine="local", workers=2, initializer=_bad_start)))
    assert len(got) == 3 and all(not ok and isinstance(v, WorkerStartError) for _, ok, v in got)
    assert str(got[0][2]) == "no network here"
    with pytest.raises(InputError, match="no network here"):  # in this process (one worker): raised as it is
        list(map_jobs(abs, [1], engine="local", workers=1, initializer=_bad_start))


@pytest.mark.slow
@pytest.mark.parametrize("workers", [1, 2])
def test_ray_a_job_that_kills_its_worker_does_not_fail_the_jobs_queued_behind_it(ray_cluster, workers):
    """Ray's own retries charged an actor's death to every job queued on it, so the job behind a killer failed with
    it; the engine charges only the job that was running."""
    from depthfill.engines import WorkerDied, WorkerStartError, map_jobs

    jobs = [0, "kill", 2, 3, "raise", 5]
    got = _by_index(_in_thread(lambda: list(map_jobs(_die_on_kill, jobs, engine="ray", workers=workers,
                                                     retries=1))))
    assert sorted(got) == list(range(len(jobs)))
    assert got[1][0] is False and isinstance(got[1][1], WorkerDied) and got[1][1].attempts == 2
    assert got[4][0] is False and isinstance(got[4][1], ValueError)
    assert {i: v for i, (ok, v) in got.items() if ok} == {0: 0, 2: 2, 3: 3, 5: 5}
    got = _in_thread(lambda: list(map_jobs(abs, [1, 2], engine="ray", workers=workers, initializer=_bad_start)))
    assert all(not ok and isinstance(v, WorkerStartError) and "no network here" in str(v) for _, ok, v in got)


def test_a_ray_address_nothing_answers_at_fails_at_once():
    """ray.init retried HOST:PORT with nothing listening for ever (SIGTERM did not stop it); ray:// without the
    Ray Client was a traceback."""
    import builtins

    from depthfill.engines import check_address

    with socket_listening() as port:  # a port that answers: accepted
        check_address(f"127.0.0.1:{port}")
    t0 = time.perf_counter()
    with pytest.raises(InputError, match="cannot connect to a Ray cluster there"):
        check_address(f"127.0.0.1:{port}", timeout=2)  # closed again: nothing listens
    assert time.perf_counter() - t0 < 5
    with pytest.raises(InputError, match="HOST:PORT"):
        check_address("10.0.0.5")
    check_address("auto")
    check_address(None)
    real_import = builtins.__import__

    def no_grpc(name, *a, **kw):
        if name == "grpc":
            raise ImportError("No module named 'grpc'")
        return real_import(name, *a, **kw)

    builtins.__import__ = no_grpc
    try:
        with pytest.raises(InputError, match=r"ray\[client\]"):
            check_address("ray://10.0.0.5:10001")
    finally:
        builtins.__import__ = real_import


class socket_listening:
    """A TCP port on 127.0.0.1 that accepts connections while the block runs."""

    def __enter__(self):
        import socket

        self.sock = socket.socket()
        self.sock.bind(("127.0.0.1", 0))
        self.sock.listen(1)
        return self.sock.getsockname()[1]

    def __exit__(self, *exc):
        self.sock.close()


def test_complete_folder_refuses_an_unreachable_ray_address_before_writing(tmp_path, capsys):
    pytest.importorskip("ray", reason="needs the ray extra: pip install 'depthfill[ray]'")
    seq = _frames(tmp_path / "seq", n=2)
    with socket_listening() as port:
        pass  # closed: nothing listens there now
    rc = main(["complete", "--input", str(seq), "--out", str(tmp_path / "o"), "--intrinsics", "70,70,39.5,29.5",
               "--method", "smooth", "--engine", "ray", "--address", f"127.0.0.1:{port}"])
    assert rc == 2 and "cannot connect to a Ray cluster there" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


@pytest.mark.slow
def test_engine_ray_a_worker_that_cannot_start_is_one_error(tmp_path, ray_cluster, capsys):
    """Each Ray actor that could not load --model was reported as 'its worker died 4 times' for every frame."""
    seq = _frames(tmp_path / "seq", n=4)
    (tmp_path / "bad.pt").write_text("not a checkpoint")
    assert main(_args(seq, tmp_path / "o", tmp_path / "bad.pt", "--engine", "ray")) == 2
    err = capsys.readouterr().err
    assert "a worker could not start: checkpoint" in err and "died" not in err


def _sleep_job(seconds):
    time.sleep(seconds)
    return os.getpid()


def test_pool_workers_end_when_their_main_process_is_killed(tmp_path):
    """A main process killed with SIGKILL (the OOM killer) left its spawn workers waiting on their queue for ever."""
    import subprocess
    import sys

    script = tmp_path / "main.py"
    script.write_text(
        "import sys, time\n"
        "from depthfill.engines import map_jobs\n"
        "from tests.test_engines import _sleep_job\n"
        "if __name__ == '__main__':\n"
        "    for i, ok, pid in map_jobs(_sleep_job, [0.1, 0.1] + [60] * 4, workers=2):\n"
        "        print(pid, flush=True)\n")
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    p = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE, text=True, cwd=root,
                         env={**os.environ, "PYTHONPATH": root})
    pids = {int(p.stdout.readline()) for _ in range(2)}  # both workers have run a job
    p.kill()
    p.wait()
    t_end = time.time() + 20
    while time.time() < t_end and any(os.path.exists(f"/proc/{pid}") and
                                      "Z" not in open(f"/proc/{pid}/stat").read().split()[2] for pid in pids):
        time.sleep(0.2)
    alive = [pid for pid in pids if os.path.exists(f"/proc/{pid}")
             and open(f"/proc/{pid}/stat").read().split()[2] != "Z"]
    for pid in alive:
        os.kill(pid, signal.SIGKILL)
    assert not alive, "pool workers outlived their killed main process"
