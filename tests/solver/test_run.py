"""Run loop: restart equivalence, divergence handling, exclusions, output files."""

import csv
import json
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from solver.features import DensityDT, Features, StepAlgorithm
from solver.run import DivergenceError, RunLog, simulate, state_from_snapshot
from solver.snapshot import list_snapshots, read_snapshot, snapshot_path
from solver.state import make_state

sys.path.insert(0, str(Path(__file__).parent))
from lattice import config_2d, tank_2d  # noqa: E402

DOMAIN = ((-0.2, 0.0, -0.2), (1.2, 0.0, 1.0))


def small_dambreak(features, **kw):
    arrs, c = tank_2d(0.04, 1.0, 0.5, column=0.4)
    cfg = config_2d(c, features, domain=DOMAIN, **kw)
    return cfg, arrs


@pytest.mark.parametrize("integrator", [StepAlgorithm.VERLET, StepAlgorithm.SYMPLECTIC])
def test_restart_ends_where_uninterrupted_run_ends(tmp_path, integrator):
    f = Features(dim=2, integrator=integrator, density_diffusion=DensityDT.FOURTAKAS)
    # VerletSteps 7 so the Euler-step counter is mid-cycle at the restart.
    cfg, arrs = small_dambreak(f, time_max=0.06, time_out=0.015, verlet_steps=7)
    full = tmp_path / "full"
    simulate(make_state(cfg, *arrs), full, 0, RunLog(full))
    part_cfg = replace(cfg, time_max=0.03)
    half = tmp_path / "half"
    s1 = simulate(make_state(part_cfg, *arrs), half, 0, RunLog(half))
    assert s1["last_part"] == 2
    snap = read_snapshot(snapshot_path(half / "data", 2), restart=True)
    st = state_from_snapshot(cfg, snap)
    s2 = simulate(st, half, 2, RunLog(half), write_first=False)
    a = read_snapshot(list_snapshots(full / "data")[-1])
    b = read_snapshot(list_snapshots(half / "data")[-1])
    assert a.step == b.step and a.time == b.time and s2["last_part"] == 4
    for key in ("pos", "vel", "rho", "idp"):
        np.testing.assert_array_equal(getattr(a, key), getattr(b, key))


def squeezed_run(root: str) -> dict:
    """Run the small dam break on two threads, then again with the thread governor's samples
    faked (every core but one busy); what the test below checks (in a process with two Numba
    threads, ``NUMBA_NUM_THREADS=2``)."""
    import os

    import numba

    import solver.threads as threads

    numba.set_num_threads(2)
    f = Features(dim=2, density_diffusion=DensityDT.FOURTAKAS)
    cfg, arrs = small_dambreak(f, time_max=0.03, time_out=0.015)
    os.environ["STEPSPH_THREAD_GOVERNOR"] = "0"
    free = Path(root) / "free"
    s_free = simulate(make_state(cfg, *arrs), free, 0, RunLog(free))
    busy = float((os.cpu_count() or 2) - 1)
    os.environ["STEPSPH_THREAD_GOVERNOR"] = "1"
    threads.others_now = lambda: busy
    threads.others_running = lambda: busy
    threads.sees_its_cores = lambda: True  # also where a cpuset or quota would switch it off
    squeezed = Path(root) / "squeezed"
    s_sq = simulate(make_state(cfg, *arrs), squeezed, 0, RunLog(squeezed))
    a = read_snapshot(list_snapshots(free / "data")[-1])
    b = read_snapshot(list_snapshots(squeezed / "data")[-1])
    return {"free_governed": "threads_governor" in s_free, "governor": s_sq["threads_governor"],
            "threads": s_sq["threads"], "threads_after": numba.get_num_threads(),
            "logged": "the step runs on 1 of 2" in (squeezed / "Run.out").read_text(),
            "steps": [a.step, b.step, s_free["steps"]], "times": [a.time, b.time],
            "equal": {k: bool(np.array_equal(getattr(a, k), getattr(b, k)))
                      for k in ("pos", "vel", "rho", "idp")}}


def test_run_squeezed_onto_fewer_threads_gives_the_same_numbers(tmp_path):
    """``solver.threads.ThreadGovernor``: a run that other processes squeeze onto one of its
    two threads ends bit for bit where the run on both ends, since the pair loop's slabs stay
    cut for the threads asked for; the process gets its two threads back afterwards. In a
    process of its own: the suite's processes have one Numba thread (tests/conftest.py)."""
    import os
    import subprocess

    code = (f"import json, sys; sys.path.insert(0, {str(Path(__file__).parent)!r}); "
            "from test_run import squeezed_run; "
            f"print(json.dumps(squeezed_run({str(tmp_path)!r})))")
    env = {**os.environ, "NUMBA_NUM_THREADS": "2"}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr[-3000:]
    r = json.loads(out.stdout.strip().splitlines()[-1])
    assert not r["free_governed"]
    assert r["governor"]["fewest"] == 1 and r["governor"]["seconds_reduced"] > 0
    assert r["threads"] == 2 and r["threads_after"] == 2 and r["logged"]
    assert r["steps"][0] == r["steps"][1] == r["steps"][2] and r["times"][0] == r["times"][1]
    assert r["equal"] == {"pos": True, "vel": True, "rho": True, "idp": True}


def test_divergence_stops_with_message_and_keeps_snapshots(tmp_path):
    # A fixed dt 20 times the stable one blows the run up within a few steps.
    cfg, arrs = small_dambreak(Features(dim=2), time_max=0.5, time_out=0.012, dt_fixed=3e-3)
    with pytest.raises(DivergenceError, match=r"step \d+, t = .* particle id \d+ at \("):
        simulate(make_state(cfg, *arrs), tmp_path, 0, RunLog(tmp_path))
    summary = json.loads((tmp_path / "run.json").read_text())
    assert summary["status"] == "diverged" and "particle id" in summary["message"]
    parts = list_snapshots(tmp_path / "data")
    assert parts and parts[0].name == "Part_0000.npz"
    for p in parts:  # every snapshot kept is a good one
        s = read_snapshot(p)
        assert np.isfinite(s.pos).all() and np.isfinite(s.rho).all()


def test_outputs_and_exclusion(tmp_path):
    # Domain cut at x = 0.6: the surge leaves it and is excluded, as DualSPHysics does.
    cfg, arrs = small_dambreak(Features(dim=2), time_max=0.3, time_out=0.1)
    cfg = replace(cfg, domain_max=(0.6, 0.0, 1.0))
    arrs = list(arrs)
    keep = arrs[0][:, 0] <= 0.6
    arrs = [a[keep] for a in arrs]
    summary = simulate(make_state(cfg, *arrs), tmp_path, 0, RunLog(tmp_path))
    assert summary["particles_out"] > 0
    assert summary["particles_end"] == summary["particles"] - summary["particles_out"]
    with open(tmp_path / "data" / "PartOut.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == summary["particles_out"]
    assert all(r["reason"] == "position" and float(r["x"]) > 0.6 for r in rows)
    with open(tmp_path / "Run.csv") as fh:
        runrows = list(csv.DictReader(fh))
    assert [int(r["part"]) for r in runrows] == [0, 1, 2, 3]
    last = read_snapshot(list_snapshots(tmp_path / "data")[-1])
    assert last.meta["part"] == 3 and last.meta["kernel"] == "wendland"
    for key in ("case", "dim", "data2d_posy", "dp", "h", "rhop0", "gamma", "b", "c0",
                "gravity", "features", "constants", "versions"):
        assert key in last.meta
    assert len(last.idp) == summary["particles_end"]
    for key in ("particles", "steps", "time_simulated", "wall_s", "cpu_s", "compile_s",
                "particle_steps_per_s", "peak_rss_bytes", "features"):
        assert key in summary
    assert 0.0 < summary["cpu_s"]


def test_min_fluid_stop(tmp_path):
    """MinFluidStop (DualSPHysics): stop once the fluid left falls below the fraction."""
    cfg, arrs = small_dambreak(Features(dim=2), time_max=0.3, time_out=0.1)
    cfg = replace(cfg, domain_max=(0.6, 0.0, 1.0), min_fluid_stop=0.99)
    keep = arrs[0][:, 0] <= 0.6
    arrs = [a[keep] for a in arrs]
    with pytest.raises(DivergenceError, match="MinFluidStop"):
        simulate(make_state(cfg, *arrs), tmp_path, 0, RunLog(tmp_path))


def test_precision_32_runs_close_to_64(tmp_path):
    """Precision=32: float32 fields (positions stay float64); same physics within float32."""
    res = {}
    for prec in (64, 32):
        cfg, arrs = small_dambreak(Features(dim=2, precision=prec), time_max=0.05,
                                   time_out=0.05)
        st = make_state(cfg, *arrs)
        assert st.pos.dtype == np.float64
        assert st.vel.dtype == st.rho.dtype == (np.float32 if prec == 32 else np.float64)
        assert "vel_m1" in st.arrays
        simulate(st, tmp_path / str(prec), 0, RunLog(tmp_path / str(prec)))
        order = np.argsort(st.idp[: st.n])
        res[prec] = st.pos[: st.n][order]
    assert np.abs(res[32] - res[64]).max() < 1e-3
