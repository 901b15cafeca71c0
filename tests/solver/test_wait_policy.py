"""The solver's OpenMP wait policy follows what runs now (solver.threads)."""

from __future__ import annotations

import json
import os
import subprocess
import sys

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
