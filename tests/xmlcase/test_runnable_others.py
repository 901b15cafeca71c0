"""What competes for the cores now (xmlcase.processes.runnable_others / cores_busy), the
measure behind the solver's wait policy and the demo's thread count."""

from __future__ import annotations

import math
import os
import subprocess
import sys
import time

import pytest

import xmlcase.processes as proc


def fake_stat(tmp_path, counts):
    """A /proc/stat stand-in whose procs_running takes the values of ``counts`` in turn."""
    files = []
    for k, c in enumerate(counts):
        f = tmp_path / f"stat{k}"
        f.write_text(f"cpu  1 2 3 4\nctxt 99\nprocs_running {c}\nprocs_blocked 0\n")
        files.append(str(f))
    return files


def test_median_ignores_one_transient(tmp_path, monkeypatch):
    files = iter(fake_stat(tmp_path, [1, 1, 5, 1, 1, 1, 1]))
    real_open = open

    def opener(path, *a, **k):
        return real_open(next(files) if path == "STAT" else path, *a, **k)

    monkeypatch.setattr(proc, "PROC_STAT", "STAT")
    monkeypatch.setattr("builtins.open", opener)
    assert proc.runnable_others(samples=7, interval_s=0.0) == 0.0  # the caller alone


def test_busy_and_free(tmp_path, monkeypatch):
    (path,) = fake_stat(tmp_path, [3])  # the caller and two others
    monkeypatch.setattr(proc, "PROC_STAT", path)
    assert proc.runnable_others(samples=3, interval_s=0.0) == 2.0
    assert proc.cores_busy(2, cores=2) == (2.0, 2)      # 2 + 2 threads on 2 cores
    assert proc.cores_busy(1, cores=4) is None          # 2 + 1 on 4 cores: room left
    (path,) = fake_stat(tmp_path, [1])
    monkeypatch.setattr(proc, "PROC_STAT", path)
    assert proc.cores_busy(2, cores=2) is None


def test_without_proc_stat_falls_back_to_load_average(tmp_path, monkeypatch):
    monkeypatch.setattr(proc, "PROC_STAT", str(tmp_path / "absent"))
    assert proc.runnable_others() is None
    monkeypatch.setattr(os, "getloadavg", lambda: (3.0, 0.0, 0.0))
    assert proc.cores_busy(2, cores=2) == (3.0, 2)
    monkeypatch.setattr(os, "getloadavg", lambda: (0.0, 0.0, 0.0))
    assert proc.cores_busy(2, cores=2) is None

    def no_load():
        raise OSError("no load average")

    monkeypatch.setattr(os, "getloadavg", no_load)
    others, cores = proc.cores_busy(1, cores=2)
    assert math.isinf(others) and cores == 2


@pytest.mark.skipif(not os.path.exists("/proc/stat"), reason="needs Linux /proc/stat")
def test_sees_a_busy_process():
    """A real spinning process is counted, and is gone from the count once it ends (where
    the load average would still show it for a minute)."""
    before = proc.runnable_others(samples=9)
    if before >= 1:
        # other jobs already hold the cores: whether one more is runnable at a sample is
        # then up to the scheduler (measured under load: 4 before, 4 during, 4 after)
        pytest.skip(f"needs a quiet machine ({before:g} other runnable processes)")
    spin = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    try:
        time.sleep(0.3)
        during = proc.runnable_others(samples=9)
    finally:
        spin.kill()
        spin.wait()
    time.sleep(0.1)
    after = proc.runnable_others(samples=9)
    assert during >= 1
    assert after <= during - 1
