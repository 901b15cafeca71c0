"""Tiny cases for the GPU-vs-CPU tests, and the steppers they compare.

* :func:`tank_case`: a dam-break-like column in a tank (2-D or 3-D) with jittered positions,
  velocities and densities, so that every branch of the pair terms is taken (approaching and
  receding pairs, pressures above and below zero).
* :func:`channel_case`: the channel template at dp 0.02 (109 particles, 2-D): an inlet with a
  fixed velocity, hydrostatic density, fixed zsurf, refilling 1 and inputtreatment 2; an
  outlet with extrapolated velocity and density, a computed zsurf, removal above it and
  inputtreatment 1.
* :func:`tray_case`: the same two zones in 3-D (zone3d boxes) on a tray with side walls at
  y = 0 and 0.15, dp 0.05 (153 particles), h = 1.3 dp.
* :func:`zone_state`: such a case's state with the zones attached and the inlet buffer, the
  outlet buffer and the fluid in front of the outlet moved along +x by ``shift`` (towards the
  inlet plane, the back of the outlet and into the outlet's buffer), so that conversions,
  spawns, removals and fluid entering a buffer happen within the first steps; its particle
  arrays are cut to the particle count, so that the first exchange grows them.
* :func:`reference_stepper`: the CPU stepper whose pair kernel is the Python source of the CPU
  pair kernel (``solver.interact.make_interact(...).py_func``, run by the interpreter; every
  other stage compiled), so that every feature combination can be checked without compiling
  a CPU pair kernel for each (tens of seconds apiece).
"""

from __future__ import annotations

import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

BIN = Path(sys.executable).parent
TESTS = Path(__file__).resolve().parents[1]

#: the zone elements of :func:`tray_case` (those of the channel template, in 3-D)
TRAY_ZONES = """<inoutzone><refilling value="1" /><inputtreatment value="2" /><layers value="2" />
  <zone3d><box><point x="0.025" y="0.025" z="0.025" /><size x="0" y="0.1" z="0.15" />
    <direction x="1" y="0" z="0" /></box></zone3d>
  <imposevelocity mode="0"><velocity v="0.5" /></imposevelocity>
  <imposerhop mode="1" /><imposezsurf mode="0"><zsurf value="0.15" /></imposezsurf></inoutzone>
  <inoutzone><refilling value="1" /><inputtreatment value="1" /><layers value="2" />
  <zone3d><box><point x="0.275" y="0.025" z="0.025" /><size x="0" y="0.1" z="0.15" />
    <direction x="-1" y="0" z="0" /></box></zone3d>
  <imposevelocity mode="2" /><imposerhop mode="2" />
  <imposezsurf mode="2"><remove value="true" /></imposezsurf></inoutzone>"""


def tank_case(f, seed: int = 1, tiny: bool = False):
    """``(cfg, particle arrays)`` of the tank for features ``f`` at dp 0.05: in 2-D 84
    particles, in 3-D 246 (``tiny``: 148)."""
    sys.path.insert(0, str(TESTS / "solver"))
    from lattice import config_2d, tank_2d, tank_3d

    from solver.features import ViscoTreatment

    rng = np.random.default_rng(seed)
    if f.dim == 2:
        arrs, c = tank_2d(0.05, 0.5, 0.3, column=0.25, layers=2)
        domain = ((-0.15, 0.0, -0.15), (0.65, 0.0, 0.5))
    else:
        size = (0.15, 0.1, 0.1) if tiny else (0.2, 0.15, 0.15)
        arrs, c = tank_3d(0.05, *size, layers=2)
        domain = ((-0.1, -0.1, -0.1), (0.3, 0.25, 0.3))
    pos, vel, rho, mass, ptype, mk, idp = (a.copy() for a in arrs)
    fl = ptype == 1
    axes = [0, 2] if f.dim == 2 else [0, 1, 2]
    jit = np.zeros_like(pos)
    jit[:, axes] = rng.uniform(-0.15, 0.15, (len(pos), len(axes))) * 0.05
    pos[fl] += jit[fl]
    vel[np.ix_(fl, axes)] = rng.uniform(-0.3, 0.3, (int(fl.sum()), len(axes)))
    rho[fl] *= 1.0 + rng.uniform(-3e-3, 3e-3, int(fl.sum()))
    cfg = replace(config_2d(c, f, domain=domain), dp=0.05)  # (3-D: h = sqrt(3) dp from c)
    artificial = f.viscosity == ViscoTreatment.ARTIFICIAL
    cfg = replace(cfg, visco=0.05 if artificial else 1e-3, visco_bound_factor=0.5)
    return cfg, (pos, vel, rho, mass, ptype, mk, idp)


def channel_case(root: Path) -> Path:
    """Render and build the 2-D channel case in ``root``; returns its gencase folder."""
    subprocess.run([str(BIN / "stepsph"), "render", "channel", "-o", str(root / "def"),
                    "--set", "dp=0.02", "--set", "length=0.4", "--set", "depth=0.06",
                    "--set", "q=0.05", "--set", "inlet_layers=2", "--set",
                    "outlet=extrapolated"], check=True, capture_output=True)
    (xml,) = (root / "def").glob("*_Def.xml")
    subprocess.run([str(BIN / "gencase"), str(xml), str(root / "out")], check=True,
                   capture_output=True)
    return root / "out"


def tray_case(root: Path) -> Path:
    """Build the 3-D tray case in ``root``; returns its gencase folder."""
    sys.path.insert(0, str(TESTS / "xmlcase"))
    from xmlcase_helpers import write_case

    from xmlcase.cli import main as gencase

    cmds = ('<setmkfluid mk="0" /><drawbox><boxfill>solid</boxfill>'
            '<point x="0.05" y="0.05" z="0.05" /><size x="0.2" y="0.05" z="0.1" /></drawbox>'
            '<setmkbound mk="0" /><drawbox><boxfill>bottom | front | back</boxfill>'
            '<point x="-0.1" y="0" z="0" /><size x="0.5" y="0.2" z="0.25" /></drawbox>')
    xml = write_case(root, cmds, dp=0.05, pmin="-0.1 0 0", pmax="0.45 0.2 0.3",
                     execution_extra=f"<special><inout>{TRAY_ZONES}</inout></special>")
    # h = 1.3 dp instead of 1.73 dp: 2.4 times fewer pairs for the simulator to go through
    xml.write_text(xml.read_text().replace('<coefh value="1.0" />', '<coefh value="0.75" />'))
    assert gencase([str(xml), str(root / "out"), "-save:-all"]) == 0
    return root / "out"


def zone_state(case_dir: Path, features: dict, shift: float):
    """The case's state with ``features`` replaced, shifted as the module docstring says."""
    from solver import inflow
    from solver.config import config_from_case
    from solver.state import make_state
    from xmlcase.case import load_case
    from xmlcase.particleset import read_particleset

    (xml,) = case_dir.glob("*.xml")
    p = read_particleset(next(case_dir.glob("*.particles.npz")))
    cfg = config_from_case(load_case(xml), p.pos, None)
    cfg = replace(cfg, features=replace(cfg.features, **features))
    pos = p.pos.copy()
    outlet_x = cfg.inout_zones[1].origin[0]
    move = (p.ptype == 3) | ((p.ptype == 1) & (pos[:, 0] > outlet_x - cfg.dp))
    pos[move, 0] += shift  # +x: forwards through the inlet, backwards through the outlet
    st = make_state(cfg, pos, p.vel, p.rho, p.mass, p.ptype, p.mk, p.idp)
    inflow.attach(st, p.zone)
    for k, a in st.arrays.items():
        st.arrays[k] = a[:st.n].copy()  # no spare room: the first exchange must grow them
    return st


def reference_stepper(st):
    """The CPU stepper of ``st`` with the pair kernel's Python source (module docstring)."""
    from solver.assemble import float_dtype
    from solver.features import StepAlgorithm
    from solver.interact import make_interact
    from solver.stepper import NO_ZONES, PairWork, SymplecticStepper, VerletStepper

    f = st.cfg.features
    kernel = make_interact(int(f.dim), int(f.kernel), int(f.viscosity),
                           int(f.density_diffusion), bool(f.tensile_correction),
                           f.precision == 32, f.inflow is not None, False)
    zones = NO_ZONES
    if f.inflow is not None:
        from solver.inflow import ZoneRunner

        zones = ZoneRunner(st)
    cls = VerletStepper if f.integrator == StepAlgorithm.VERLET else SymplecticStepper
    return cls(st, kernel.py_func, PairWork(f.dim, float_dtype(f)), zones=zones)


def by_id(st, fields) -> dict[str, np.ndarray]:
    """``fields`` of the active particles (float64), ordered by id; also ptype and zone."""
    order = np.argsort(st.idp[:st.n])
    out = {k: st.arrays[k][:st.n][order].astype(np.float64) for k in fields}
    out["ptype"] = st.ptype[:st.n][order]
    if "zone" in st.arrays:
        out["zone"] = st.zone[:st.n][order]
    return out
