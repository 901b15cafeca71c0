"""A kernel loaded from Numba's disk cache computes bit for bit what the freshly compiled one did.

A restart in a new process (``sphrun OUT --restart last``) loads the kernels that the first
run compiled and cached; "a restart continues bit for bit" (tests/solver/test_run_faults.py)
then holds only if cached and fresh machine code round alike. With LLVM's ``reassoc`` fast-math
flag on the pair loop they did not (``solver.interact.FASTMATH``): the density rates differed
in the last bits from the second step on. The test suite usually runs with a warm cache, so
this test makes its own: one ``sphrun`` compiles into an empty ``NUMBA_CACHE_DIR``, a second
loads from it, and every float64 array of their last snapshots must agree exactly.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np

from solver.snapshot import list_snapshots, read_snapshot

BIN = Path(sys.executable).parent


def _run(case: Path, out: Path, cache: Path) -> None:
    shutil.copytree(case, out)
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache), "NUMBA_NUM_THREADS": "1"}
    subprocess.run([str(BIN / "sphrun"), str(out), "--tmax", "0.02", "--tout", "0.02",
                    "--quiet", "--threads", "1"], check=True, env=env, capture_output=True,
                   timeout=600)


def test_cached_kernels_round_like_fresh_ones(dambreak_case, tmp_path):
    case = dambreak_case[1]
    cache = tmp_path / "numba-cache"
    _run(case, tmp_path / "fresh", cache)  # empty cache: compiles every kernel, saves them
    assert any(cache.rglob("*.nbi")), "the first run cached nothing"
    _run(case, tmp_path / "cached", cache)  # loads them
    fresh, cached = (read_snapshot(list_snapshots(tmp_path / o / "data")[-1], restart=True)
                     for o in ("fresh", "cached"))
    assert fresh.step == cached.step > 2
    np.testing.assert_array_equal(fresh.pos, cached.pos)
    assert fresh.restart, "no restart arrays in the snapshot"
    for key, value in fresh.restart.items():
        np.testing.assert_array_equal(value, cached.restart[key], err_msg=key)
