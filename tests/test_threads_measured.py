"""depthfill._threads: measured_threads (every core only when the machine was idle, else one thread) and the
/proc/cpuinfo reader."""
import os
import threading

import pytest

from depthfill import _threads


class FakeProbe:
    def __init__(self, value):
        self.value = value

    def other_cores(self):
        return self.value


@pytest.fixture
def two_cores(monkeypatch):
    monkeypatch.setattr(_threads, "available_cores", lambda: 2)
    monkeypatch.delenv(_threads.ENV, raising=False)


def test_idle_machine_gets_every_core_busy_one_gets_one(two_cores):
    assert _threads.measured_threads(probe=FakeProbe(0.1)) == 2
    assert _threads.measured_threads(probe=FakeProbe(1.5)) == 1
    assert _threads.measured_threads(probe=FakeProbe(None)) == 1  # first call: no history


def test_env_overrides_and_big_machines_keep_their_rule(two_cores, monkeypatch):
    monkeypatch.setenv(_threads.ENV, "3")
    assert _threads.measured_threads(probe=FakeProbe(0.0)) == 3
    monkeypatch.delenv(_threads.ENV)
    monkeypatch.setattr(_threads, "available_cores", lambda: 32)
    assert _threads.measured_threads(probe=FakeProbe(0.0)) == _threads.default_threads() == 8


def test_another_frame_in_flight_in_this_process_means_one_thread(two_cores, monkeypatch):
    monkeypatch.setattr(_threads, "_PROBE", FakeProbe(0.0))
    inside, release = threading.Event(), threading.Event()

    def other():
        with _threads.thread_limits(None):
            inside.set()
            release.wait(5)

    t = threading.Thread(target=other)
    t.start()
    try:
        assert inside.wait(5)
        assert _threads.measured_threads() == 1
        with _threads.thread_limits(None) as n:  # this thread's own nesting does not count
            assert n == 1
    finally:
        release.set()
        t.join(5)
    assert _threads.measured_threads() == 2
    with _threads.thread_limits(None) as n:
        with _threads.thread_limits(None) as inner:
            assert n == inner == 2
    assert _threads._IN_FLIGHT == {}


def test_probe_reads_this_machine():
    probe = _threads.LoadProbe(min_interval=0.05)
    assert probe.other_cores() is None  # the first look has nothing to compare with
    import time

    time.sleep(0.06)
    value = probe.other_cores()
    if not os.path.exists("/proc/stat"):
        pytest.skip("no /proc/stat here: the probe reports None")
    assert isinstance(value, float) and value >= 0.0


def test_cpuinfo_field_reads_the_first_matching_line(tmp_path, monkeypatch):
    from depthfill import _threads
    from depthfill.model import ort

    info = tmp_path / "cpuinfo"
    info.write_text("processor\t: 0\nmodel name\t: Test CPU 9000\nflags\t\t: fpu avx2 avx512_bf16\n\n"
                    "processor\t: 1\nmodel name\t: Other\nflags\t\t: fpu\n")
    monkeypatch.setattr(_threads, "CPUINFO", str(info))
    assert _threads.cpuinfo_field("model name") == "Test CPU 9000"
    assert _threads.cpuinfo_field("Flags") == "fpu avx2 avx512_bf16"
    assert _threads.cpuinfo_field("microcode") is None
    assert ort.cpu_has_bf16()
    info.write_text("flags\t\t: fpu avx2 fma\n")
    assert not ort.cpu_has_bf16()
    monkeypatch.setattr(_threads, "CPUINFO", str(tmp_path / "absent"))
    assert _threads.cpuinfo_field("flags") is None and not ort.cpu_has_bf16()


def test_probe_measures_over_at_least_its_interval():
    """Samples (seconds, all CPUs' busy seconds, this process's CPU seconds): a call within min_interval of the
    last measurement returns that measurement, not the noise of a few clock ticks."""
    probe = _threads.LoadProbe(min_interval=0.25)
    samples = iter([(0.0, 0.0, 0.0), (0.05, 0.09, 0.05), (0.30, 0.55, 0.50), (0.35, 0.70, 0.52), (0.70, 1.25, 1.20)])
    probe._sample = lambda: next(samples)
    assert probe.other_cores() is None  # the first look
    assert probe.other_cores() is None  # 50 ms later: too soon for a first measurement
    assert abs(probe.other_cores() - 0.05 / 0.30) < 1e-9  # other processes: 0.55 - 0.50 busy seconds in 0.3 s
    assert abs(probe.other_cores() - 0.05 / 0.30) < 1e-9  # 50 ms later: the previous measurement again
    assert abs(probe.other_cores() - (0.70 - 0.70) / 0.40) < 1e-9  # measured from 0.30, not from 0.35


def test_overlapping_thread_limits_restore_the_process_wide_settings():
    """OpenCV's and BLAS's thread counts are process-wide: saved and restored per call, overlapping calls from
    several threads left them at 1 for good (and put them back to 2 while another call was still solving)."""
    import threading
    import time

    import cv2
    from threadpoolctl import threadpool_info, threadpool_limits

    from depthfill._threads import thread_limits

    def blas():
        return [i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"]

    old_cv2 = cv2.getNumThreads()
    cv2.setNumThreads(2)
    with threadpool_limits(limits=2, user_api="blas"):
        before = blas()
        barrier = threading.Barrier(3)
        seen = []

        def work(delay):
            with thread_limits(1):
                barrier.wait()
                time.sleep(delay)  # the others leave meanwhile: the settings must hold for the last one
                seen.append((cv2.getNumThreads(), blas()))

        threads = [threading.Thread(target=work, args=(d,)) for d in (0.0, 0.1, 0.3)]
        for t in threads:
            t.start()
        for t in threads:
            t.join(30)
        after = blas()
    try:
        assert len(seen) == 3 and all(c == 1 for c, _ in seen), seen  # (BLAS as each thread sees it varies)
        assert cv2.getNumThreads() == 2 and after == before
    finally:
        cv2.setNumThreads(old_cv2)
