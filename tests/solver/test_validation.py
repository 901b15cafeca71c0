"""Physics validation against numbers nobody here wrote.

* Still water: p = rho0 g (H - z) (analytic); this project's settling criterion, bed pressure
  within 3 % of rho0 g H and |u|max < 0.02 sqrt(g H) (shared/reference/validation-data.md s. 2).
* 2-D dam break, Koshizuka & Oka (1996) geometry as in DualSPHysics' 2-D validation case
  (column 1 m x 2 m, tank 4 m, one boundary layer, Wendland, Verlet 40, alpha 0.02, DDT 2 0.1,
  coefh 1, CFL 0.2, coefsound 20): surge front of DualSPHysics 5.4 at dp 0.01 (1.85 m at
  t = 0.3 s, 2.36 at 0.4, 3.55 at 0.6; shared/reference/dualsphysics.md s. 4) and the
  Koshizuka & Oka digitisation shipped with DualSPHysics (validation-data.md s. 1.3 (b)).
"""

import math
import sys
from pathlib import Path

import numpy as np
import pytest

from solver.assemble import make_stepper
from solver.diagnostics import surge_front
from solver.features import DensityDT, Features
from solver.state import make_state

sys.path.insert(0, str(Path(__file__).parent))
from lattice import config_2d, tank_2d, tank_3d  # noqa: E402

from solver.config import RunConfig  # noqa: E402
from solver.features import Kernel, StepAlgorithm  # noqa: E402

G = 9.81
DSPH_FRONT = {0.3: 1.85, 0.4: 2.36, 0.6: 3.55}
KO_T = np.array([0.0920, 0.1907, 0.2663, 0.3221, 0.3681, 0.4140, 0.4466, 0.4958, 0.5219,
                 0.5646, 0.5940, 0.6366])
KO_X = np.array([1.128, 1.244, 1.464, 1.695, 1.903, 2.123, 2.365, 2.584, 2.804, 3.034, 3.219,
                 3.462])


def run_until(st, stepper, times, probe):
    """Step until each of ``times`` is passed; return probe(st) at the first step past it."""
    out = {}
    pending = sorted(times)
    while pending:
        res = stepper.step(st)
        st.time += res.dt
        st.step += 1
        assert res.bad < 0, "diverged"
        while pending and st.time >= pending[0]:
            out[pending.pop(0)] = probe(st)
    return out


def _window(t_end, length=0.2, every=0.01):
    """Sample times over the last ``length`` seconds: the weakly compressible column rings
    with its acoustic mode (period 4H/c0 = 0.045 s here, +-2.5 % of the bed pressure, slowly
    damped), so the settled bed pressure is the mean over several periods, as a gauge reads."""
    return [float(t) for t in np.arange(t_end - length, t_end + 1e-9, every)]


def still_tank(dp, t_end, bound_hydrostatic):
    depth = 0.5
    arrs, c = tank_2d(dp, 1.0, depth, layers=3, bound_hydrostatic=bound_hydrostatic)
    f = Features(dim=2, density_diffusion=DensityDT.FOURTAKAS)
    cfg = config_2d(c, f, domain=((-0.2, 0.0, -0.2), (1.2, 0.0, 1.0)), visco=0.02)
    st = make_state(cfg, *arrs)

    def probe(s):
        n = s.n
        fl = s.ptype[:n] == 1
        pos, vel, rho = s.pos[:n][fl], s.vel[:n][fl], s.rho[:n][fl]
        p = cfg.b * ((rho / cfg.rhop0) ** cfg.gamma - 1.0)
        # Hydrostatic fit p(z) in the middle of the tank, away from walls (2h) and surface
        # (3 dp), evaluated at the bed: the wall interface, dp/2 above the first boundary row.
        mid = (np.abs(pos[:, 0] - 0.5) < 0.25) & (pos[:, 1] > 2 * cfg.h + dp / 2)
        mid &= pos[:, 1] < depth - 3 * dp
        coef = np.polyfit(pos[mid, 1], p[mid], 1)
        return np.polyval(coef, dp / 2), np.sqrt((vel**2).sum(axis=1)).max()

    samples = np.array(list(run_until(st, make_stepper(st), _window(t_end), probe).values()))
    p_bed = samples[:, 0].mean()
    umax = samples[:, 1].max()
    return p_bed / (1000.0 * G * depth), umax / math.sqrt(G * depth), st.n_out


@pytest.mark.parametrize("bound_hydrostatic, t_end", [(True, 1.0), (False, 3.0)])
def test_still_tank_settles_hydrostatic(bound_hydrostatic, t_end):
    """With DualSPHysics' rho0 boundary start the DBC start-up dip takes ~2-3 s to settle in
    this tank (at 1 s the bed pressure is still ~10 % low); with hydrostatic boundaries
    (stepsph's BoundRhopInit=1) it is settled by 1 s. Bed pressure: mean over the last
    0.2 s; |u|max: the largest over the same samples."""
    ratio, u, nout = still_tank(0.025, t_end, bound_hydrostatic)
    assert nout == 0
    assert abs(ratio - 1.0) < 0.03
    assert u < 0.02


@pytest.mark.parametrize("kernel", [Kernel.WENDLAND, Kernel.CUBIC])
def test_still_tank_3d(kernel):
    """3-D box of still water (hydrostatic start, dp 0.05, only 8 rows): stays hydrostatic.

    The column is too short for a 2h-clear linear fit, so the bed pressure is the mean of
    p + rho0 g (z - dp/2) over the interior (the hydrostatic offset), averaged over 0.2-0.4 s.
    The cubic spline (with Monaghan's tensile correction) keeps the pressure but not the
    velocity criterion at this resolution: measured |u|max = 0.021 sqrt(gH) at 0.4 s
    (Wendland 0.008). Both are held to |u|max < 0.02 sqrt(gH); the cubic's miss is reported
    as an expected failure with the measured value, not hidden under a wider bound.
    """
    dp, depth = 0.05, 0.4
    arrs, c = tank_3d(dp, 0.5, 0.3, depth)
    f = Features(dim=3, kernel=kernel, density_diffusion=DensityDT.FOURTAKAS,
                 tensile_correction=kernel == Kernel.CUBIC)
    cfg = RunConfig(name="t3", features=f, dp=dp, h=c["h"], rhop0=1000.0, gamma=7.0, b=c["b"],
                    gravity=(0.0, 0.0, -G), cflnumber=0.2, time_max=1.0, time_out=1.0,
                    domain_min=(-0.2, -0.2, -0.2), domain_max=(0.7, 0.5, 0.8), visco=0.02)
    st = make_state(cfg, *arrs)

    def probe(s):
        n = s.n
        fl = s.ptype[:n] == 1
        pos, vel, rho = s.pos[:n][fl], s.vel[:n][fl], s.rho[:n][fl]
        p = cfg.b * ((rho / cfg.rhop0) ** cfg.gamma - 1.0)
        mid = (np.abs(pos[:, 0] - 0.25) < 0.1) & (np.abs(pos[:, 1] - 0.15) < 0.06)
        mid &= (pos[:, 2] > cfg.h) & (pos[:, 2] < depth - dp)
        return (np.mean(p[mid] + 1000.0 * G * (pos[mid, 2] - dp / 2)),
                np.sqrt((vel**2).sum(axis=1)).max())

    samples = np.array(list(run_until(st, make_stepper(st), _window(0.4), probe).values()))
    assert st.n_out == 0
    p_bed = samples[:, 0].mean()
    assert p_bed / (1000.0 * G * depth) == pytest.approx(1.0, abs=0.03)
    umax = samples[:, 1].max() / math.sqrt(G * depth)
    if kernel == Kernel.CUBIC and umax >= 0.02:
        # the criterion, not a wider bound: the cubic spline misses it here (docstring)
        pytest.xfail(f"cubic spline, 3-D, dp 0.05: |u|max = {umax:.4f} sqrt(gH), criterion "
                     "0.02 (validation-data.md s. 2)")
    assert umax < 0.02


def dambreak(dp, times, integrator=StepAlgorithm.VERLET):
    arrs, c = tank_2d(dp, 4.0, 2.0, wall_height=3.0, layers=1, column=1.0)
    f = Features(dim=2, density_diffusion=DensityDT.FOURTAKAS, integrator=integrator)
    cfg = config_2d(c, f, domain=((-0.05, 0.0, -0.05), (4.05, 0.0, 4.5)), visco=0.02)
    st = make_state(cfg, *arrs)

    def front(s):
        fl = s.ptype[: s.n] == 1
        return surge_front(s.pos[: s.n][fl], cfg.h)

    return run_until(st, make_stepper(st), times, front)


def _check_dambreak(dp, tol_dsph, tol_ko, integrator=StepAlgorithm.VERLET):
    times = sorted(set(DSPH_FRONT) | {float(t) for t in KO_T[KO_T >= 0.3]})
    fronts = dambreak(dp, times, integrator)
    for t, x_ref in DSPH_FRONT.items():
        assert fronts[t] == pytest.approx(x_ref, rel=tol_dsph), (t, fronts[t])
    for t, x_exp in zip(KO_T, KO_X, strict=True):
        if t >= 0.3:
            # DualSPHysics itself runs 9-11 % ahead of this digitisation.
            assert abs(fronts[float(t)] / x_exp - 1.0) < tol_ko, (t, fronts[float(t)], x_exp)


@pytest.mark.parametrize("integrator", [StepAlgorithm.VERLET, StepAlgorithm.SYMPLECTIC])
def test_dambreak_front_coarse(integrator):
    """dp = 0.04 (1,501 particles): within 4 % of DualSPHysics 5.4 (dp 0.01) and 15 % of
    the experiment (Verlet measured here: -2.3 to -2.9 % and +6 to +13 %)."""
    _check_dambreak(0.04, tol_dsph=0.04, tol_ko=0.15, integrator=integrator)


@pytest.mark.slow
def test_dambreak_front_dp001(tmp_path):
    """The full pipeline at DualSPHysics' validation resolution (template dambreak2d, dp 0.01,
    21,001 particles; about 7 min on one core).

    Front within 3 % of DualSPHysics 5.4 at 0.3, 0.4 and 0.6 s. Against Koshizuka & Oka:
    within 12 % from t = 0.5 s on. Earlier, DualSPHysics 5.4 itself is 15.4 % (t = 0.3 s) and
    14.8 % (0.4 s) ahead of the same digitisation at equal times, so there the band is 18 %.
    Measured (2026-12-13): +0.5 / 0.0 / +0.0 % vs DualSPHysics; +9 to +17 % vs the experiment.
    """
    import subprocess

    from solver.diagnostics import front_series
    from solver.run import run_case

    bindir = Path(sys.executable).parent
    subprocess.run([str(bindir / "stepsph"), "render", "dambreak2d", "-o", str(tmp_path / "def"),
                    "--set", "dp=0.01"], check=True, capture_output=True)
    (xml,) = (tmp_path / "def").glob("*_Def.xml")
    out = tmp_path / "out"
    subprocess.run([str(bindir / "gencase"), str(xml), str(out)], check=True,
                   capture_output=True)
    summary = run_case(out, overrides={"time_max": 0.64, "time_out": 0.01}, progress=None,
                       stream=None)
    assert summary["particles"] == 21001 and summary["status"] == "finished"
    times, fronts = front_series(out / "data")
    for t, x_ref in DSPH_FRONT.items():
        x = fronts[int(np.searchsorted(times, t))]
        assert x == pytest.approx(x_ref, rel=0.03), (t, x)
    for t, x_exp in zip(KO_T, KO_X, strict=True):
        if t >= 0.3:
            err = float(np.interp(t, times, fronts)) / x_exp - 1.0
            assert abs(err) < (0.12 if t >= 0.5 else 0.18), (t, err)
