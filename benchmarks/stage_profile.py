"""Per-stage timings of the solver's step on a gencase output folder (the benchmarks' profile).

Times the stages of ``solver.stepper`` separately for ``steps`` steps on a fresh state: the
cell sort (with the zones' exchange, if any), EOS + pair interaction ("forces"), the time
step ("dt") and the integrator update with the zones' hooks ("update"). Verlet only (a
Symplectic step is two forces and two updates; its stages are not split).

    python benchmarks/stage_profile.py OUTDIR [--steps 50] [--threads 1]
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path


def profile(outdir: Path, steps: int = 50) -> dict[str, float]:
    """Milliseconds per step of each stage, after a warm-up step."""
    from solver.assemble import make_stepper
    from solver.config import config_from_case
    from solver.integrators import verlet_update
    from solver.run import find_case
    from solver.state import make_state
    from xmlcase.case import load_case
    from xmlcase.particleset import read_particleset

    xml, pset_path = find_case(outdir)
    ps = read_particleset(pset_path)
    cfg = config_from_case(load_case(xml), ps.pos)
    if cfg.features.integrator.name != "VERLET":
        return {}
    st = make_state(cfg, ps.pos, ps.vel, ps.rho, ps.mass, ps.ptype, ps.mk, ps.idp,
                    phase=ps.phase)
    if cfg.features.inflow is not None:
        from solver import inflow

        inflow.attach(st, ps.zone)
    stepper = make_stepper(st)
    stepper.step(st)
    acc = dict.fromkeys(("sort", "forces", "dt", "update"), 0.0)
    for _ in range(steps):
        t0 = time.perf_counter()
        stepper.sort(st)
        t1 = time.perf_counter()
        stepper.forces(st)
        t2 = time.perf_counter()
        dt = stepper.time_step(st)
        t3 = time.perf_counter()
        a = st.arrays
        verlet_update(st.n, False, dt, a["pos"], a["vel"], a["rho"], a["vel_m1"], a["rho_m1"],
                      a["ace"], a["arho"], a["ptype"], st.cst, a["outflag"])
        stepper.zones.after_update(st, dt)
        stepper.finish(st, dt)
        t4 = time.perf_counter()
        for key, dt_s in zip(acc, (t1 - t0, t2 - t1, t3 - t2, t4 - t3), strict=True):
            acc[key] += dt_s
    return {key: 1e3 * v / steps for key, v in acc.items()}


def report(outdir: Path, steps: int) -> None:
    """Print the stage timings as one line each."""
    ms = profile(outdir, steps)
    if not ms:
        print("stages          (Symplectic: not split)")
        return
    total = sum(ms.values())
    for key, v in ms.items():
        print(f"stage {key:<9} {v:8.2f} ms/step  ({100 * v / total:4.1f} %)")


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("outdir", type=Path)
    p.add_argument("--steps", type=int, default=50)
    p.add_argument("--threads", type=int, default=1)
    args = p.parse_args()
    os.environ.setdefault("NUMBA_NUM_THREADS", str(args.threads))
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    report(args.outdir, args.steps)
