"""What sets the time step of the two-phase dam break: the force term or the sound/velocity term,
and in which phase (issue 13, "air that costs what physics asks").

DualSPHysics' variable step (``solver.integrators.dt_variable``) is
``dt = CFL min(sqrt(h / max|a|), h / (max(c_max, 10 max|v|) + h max viscdt))``. This script
builds the ``dambreak2d`` two-phase case of ``bench_two_phase.py``, steps it, and prints every
``--every`` steps both parts of the formula for the water and for the air separately (each
phase's largest |a|, |v| and viscdt), so one sees whether the air's sound speed, its velocity
or its acceleration limits dt.

    .venv/bin/python benchmarks/two_phase_dt.py --dp 0.05 --air-c0 150 --steps 4000
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))


def phase_limits(st, cfg, mask: np.ndarray) -> dict[str, float]:
    """Largest |a|, |v|, viscdt of the particles in ``mask`` and the two dt bounds they set."""
    a = st.arrays
    n = st.n
    a2 = float((a["ace"][:n][mask] ** 2).sum(1).max())
    v2 = float((a["vel"][:n][mask] ** 2).sum(1).max())
    visc = float(a["viscdt"][:n][mask].max())
    amax, vmax = math.sqrt(a2), math.sqrt(v2)
    return {"amax": amax, "vmax": vmax, "viscdt": visc,
            "dt_force": cfg.cflnumber * math.sqrt(cfg.h / amax) if amax > 0 else math.inf,
            "dt_sound": cfg.cflnumber * cfg.h / (max(cfg.c_max, 10.0 * vmax) + cfg.h * visc)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dp", type=float, default=0.05)
    ap.add_argument("--air-c0", type=float, default=None,
                    help="air speed of sound [m/s] (default: the template's; 0: B-matching)")
    ap.add_argument("--steps", type=int, default=4000)
    ap.add_argument("--every", type=int, default=200)
    args = ap.parse_args()

    import bench_two_phase as btp

    from solver.assemble import make_stepper
    from solver.config import config_from_case
    from solver.inflow import attach
    from solver.run import find_case
    from solver.state import make_state
    from xmlcase.case import load_case
    from xmlcase.particleset import read_particleset

    folder = Path(tempfile.mkdtemp(prefix="two_phase_dt_"))
    out = btp.build(folder, args.dp, 1.0, 0.1, 4.0, True, args.air_c0)
    xml, pset_path = find_case(out)
    ps = read_particleset(pset_path)
    cfg = config_from_case(load_case(xml), ps.pos)
    st = make_state(cfg, ps.pos, ps.vel, ps.rho, ps.mass, ps.ptype, ps.mk, ps.idp,
                    phase=ps.phase)
    if cfg.features.inflow is not None:
        attach(st, ps.zone)
    stepper = make_stepper(st)
    print(f"c_max {cfg.c_max:g} m/s  h {cfg.h:.5f} m  CFL {cfg.cflnumber:g}")
    t = 0.0
    for k in range(args.steps):
        res = stepper.step(st)
        t += res.dt
        if k % args.every:
            continue
        fluid = st.arrays["ptype"][:st.n] == 1
        phase = st.arrays["phase"][:st.n]
        parts = []
        for name, m in (("water", fluid & (phase == 0)), ("air", fluid & (phase == 1))):
            lim = phase_limits(st, cfg, m)
            parts.append(f"{name}: |a| {lim['amax']:.3g} |v| {lim['vmax']:.3g} viscdt "
                         f"{lim['viscdt']:.3g} -> dt_force {lim['dt_force']:.2e} dt_sound "
                         f"{lim['dt_sound']:.2e}")
        print(f"step {k:6d} t {t:.4f} s dt {res.dt:.2e} | " + " | ".join(parts), flush=True)


if __name__ == "__main__":
    main()
