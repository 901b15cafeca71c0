"""The solver's OpenMP wait policy follows what runs now (solver.threads)."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

import solver.threads as threads


def test_machine_busy_counts_our_threads(monkeypatch):
    seen = {}

    def fake(n, cores=None):
        seen["threads"] = n
        return None

    monkeypatch.setattr("xmlcase.processes.cores_busy", fake)
    monkeypatch.setenv("NUMBA_NUM_THREADS", "3")
    assert threads.machine_busy() is False and seen["threads"] == 3
    monkeypatch.delenv("NUMBA_NUM_THREADS")
    threads.machine_busy()
    assert seen["threads"] == (os.cpu_count() or 1)
    monkeypatch.setattr("xmlcase.processes.cores_busy", lambda n, cores=None: (2.0, 2))
    assert threads.machine_busy() is True


def test_user_setting_wins():
    env = {**os.environ, "OMP_WAIT_POLICY": "PASSIVE", "KMP_BLOCKTIME": "7"}
    out = subprocess.run([sys.executable, "-c", "import json, os, solver.threads; print(json."
                          "dumps({k: os.environ[k] for k in ('OMP_WAIT_POLICY', "
                          "'KMP_BLOCKTIME')}))"], env=env, capture_output=True, text=True,
                         check=True).stdout
    assert json.loads(out) == {"OMP_WAIT_POLICY": "PASSIVE", "KMP_BLOCKTIME": "7"}


def test_spinning_is_bounded_only_under_an_active_policy():
    """GOMP_SPINCOUNT bounds an active policy's spinning (a worker the governor leaves idle
    sleeps); with a passive policy it is left unset, since an explicit count would make GNU
    OpenMP spin there too; a count the user set wins."""
    code = ("import json, os, solver.threads; print(json.dumps(os.environ.get("
            "'GOMP_SPINCOUNT')))")

    def spin(**env):
        full = {k: v for k, v in os.environ.items() if k != "GOMP_SPINCOUNT"} | env
        return json.loads(subprocess.run([sys.executable, "-c", code], env=full,
                                         capture_output=True, text=True, check=True).stdout)

    assert spin(OMP_WAIT_POLICY="ACTIVE") == threads.SPIN_BOUND["GOMP_SPINCOUNT"]
    assert spin(OMP_WAIT_POLICY="PASSIVE") is None
    assert spin(OMP_WAIT_POLICY="ACTIVE", GOMP_SPINCOUNT="5") == "5"


def test_threads_for_leaves_the_cores_others_take():
    # the rule of xmlcase.processes.cores_busy: all threads while within half a core
    assert threads.threads_for(0.0, 2, 2) == 2
    assert threads.threads_for(0.4, 2, 2) == 2
    assert threads.threads_for(1.0, 2, 2) == 1
    assert threads.threads_for(5.0, 2, 2) == 1
    assert threads.threads_for(3.0, 16, 16) == 13
    assert threads.threads_for(3.0, 4, 16) == 4


def test_governor_follows_the_median_of_its_samples():
    """A busy process seen at the start takes a core at once; a short command seen at one
    sample does not; the cores come back once the median of the window is free again."""
    feed = iter([1.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0])
    calls = []
    gov = threads.ThreadGovernor(2, cores=2, every_s=0.25, window=5,
                                 sample=lambda: next(feed), set_threads=calls.append, first=1.0,
                                 watch=True)
    assert gov.current == 1 and calls == [1]
    assert gov.poll(0.0) is None  # window 1, 1, 1, 1, 1
    assert gov.poll(0.1) is None  # not due: no sample taken
    assert gov.poll(0.25) is None  # 1, 1, 1, 1, 0
    assert gov.poll(0.5) is None  # 1, 1, 1, 0, 0
    assert gov.poll(0.75) == 2 and calls == [1, 2]  # 1, 1, 0, 0, 0: free again
    assert gov.poll(1.0) is None  # 1, 0, 0, 0, 1: one busy sample does not count
    assert gov.poll(1.25) is None  # 0, 0, 0, 1, 1
    assert gov.poll(1.5) == 1  # 0, 0, 1, 1, 1: busy again
    s = gov.summary(2.0)
    assert s["switches"] == 3 and s["fewest"] == 1 and s["requested"] == 2
    assert s["seconds_reduced"] == pytest.approx(0.75 + 0.5)
    gov.restore()
    assert gov.current == 2 and calls == [1, 2, 1, 2]


def test_governor_leaves_a_one_thread_run_alone():
    """Nothing to take from one thread; and inside a cpuset or under a CPU quota the machine's
    runnable count says nothing of the process's own cores (``watch`` False)."""
    calls = []
    for requested, watch in ((1, True), (2, False)):
        gov = threads.ThreadGovernor(requested, cores=2, sample=lambda: 5.0,
                                     set_threads=calls.append, first=5.0, watch=watch)
        assert gov.poll(0.0) is None and gov.poll(10.0) is None and calls == []
        assert gov.summary(1.0)["switches"] == 0 and not gov.summary(1.0)["watching"]


def test_others_running_reads_proc_stat():
    if not os.path.exists("/proc/stat"):
        pytest.skip("no /proc")
    assert threads.own_running_tasks() >= 1
    others = threads.others_running()
    assert others is not None and others >= 0.0


def test_a_cpuset_smaller_than_the_machine_is_not_watched(monkeypatch):
    if not hasattr(os, "sched_getaffinity"):
        pytest.skip("no sched_getaffinity")
    monkeypatch.setattr(os, "cpu_count", lambda: 64)
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {0, 1})
    assert threads.sees_its_cores() is False
