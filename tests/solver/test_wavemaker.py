"""Piston wavemaker (template ``wavemaker2d``): generated wave height against linear theory.

Biesel's transfer function of a piston wavemaker in water of depth d (Biesel & Suquet 1951;
Dean & Dalrymple 1991, "Water Wave Mechanics for Engineers and Scientists", section 6.2,
eq. 6.20): the progressive wave far from the paddle has height

    H / S = 2 (cosh(2 k d) - 1) / (sinh(2 k d) + 2 k d)

for a paddle stroke S, with k from the linear dispersion relation omega^2 = g k tanh(k d).
The height is measured as twice the first-harmonic amplitude of the surface elevation at a
gauge 1.5 wavelengths (8 depths) from the paddle, over whole periods after the wave front has
passed and before the reflection from the far wall returns (group velocity c_g = c/2
(1 + 2kd / sinh 2kd)). The elevation is the fluid volume per unit length under a smoothing
window (the particles' area dp^2 summed with a normalised Gaussian of width 1.5 dp in x).
"""

import math

import numpy as np
import pytest
from scipy.optimize import brentq

import templates

G = 9.81


def wavenumber(period: float, depth: float) -> float:
    """k of the linear dispersion relation omega^2 = g k tanh(k d)."""
    w2 = (2 * math.pi / period) ** 2
    return brentq(lambda k: G * k * math.tanh(k * depth) - w2, 1e-6, 1e3)


def biesel_piston(kd: float) -> float:
    """H/S of a piston wavemaker (Dean & Dalrymple 1991, eq. 6.20)."""
    return 2 * (math.cosh(2 * kd) - 1) / (math.sinh(2 * kd) + 2 * kd)


def test_biesel_limits():
    # shallow water: H/S -> k d (Galvin 1964's volume argument); deep water: -> 2
    assert biesel_piston(1e-3) == pytest.approx(1e-3, rel=1e-3)
    assert biesel_piston(20.0) == pytest.approx(2.0, rel=1e-6)


def gauge(snap, x: float, sigma: float, dp: float) -> float:
    """Water column height at x: sum of dp^2 over fluid particles weighted by a unit Gaussian."""
    fl = snap.ptype == 1
    dx = snap.pos[fl, 0] - x
    w = np.exp(-0.5 * (dx / sigma) ** 2) / (sigma * math.sqrt(2 * math.pi))
    return float((w * dp * dp).sum())


def first_harmonic_height(t, eta, period):
    """2 sqrt(a^2 + b^2) of the least-squares fit eta = c + a cos(wt) + b sin(wt)."""
    w = 2 * math.pi / period
    m = np.column_stack([np.ones_like(t), np.cos(w * t), np.sin(w * t)])
    c, a, b = np.linalg.lstsq(m, eta, rcond=None)[0]
    return 2 * math.hypot(a, b)


@pytest.mark.slow
def test_piston_wave_height_matches_biesel(tmp_path):
    from solver.run import run_case
    from solver.snapshot import list_snapshots, read_snapshot
    from xmlcase.cli import main as gencase_main

    p = templates.resolve_params("wavemaker2d")
    dp, depth, period, stroke, length = p["dp"], p["depth"], p["period"], p["stroke"], p["length"]
    xml = templates.write("wavemaker2d", tmp_path)
    out = tmp_path / "out"
    assert gencase_main([str(xml), str(out)]) == 0
    summary = run_case(out, progress=None, stream=None)
    assert summary["status"] == "finished"
    snaps = [read_snapshot(f) for f in list_snapshots(out / "data")]
    d = float(snaps[0].pos[snaps[0].ptype == 1, 2].max())  # top row above the bottom (z = 0)
    assert d == pytest.approx(depth, abs=1e-9)
    k = wavenumber(period, d)
    kd = k * d
    wavelength = 2 * math.pi / k
    cg = 0.5 * (wavelength / period) * (1 + 2 * kd / math.sinh(2 * kd))
    x_gauge = 1.5 * wavelength
    t_front = x_gauge / cg
    t_back = (2 * length - x_gauge) / cg  # the reflection from the far wall is back
    n_periods = int((t_back - t_front - 3 * period) / period)
    assert n_periods >= 2
    t1 = min(t_back - 0.1 * period, snaps[-1].time)
    t0 = t1 - n_periods * period
    t = np.array([s.time for s in snaps])
    use = (t >= t0) & (t <= t1)
    eta = np.array([gauge(s, x_gauge, 1.5 * dp, dp) for s, u in zip(snaps, use, strict=True)
                    if u])
    height = first_harmonic_height(t[use], eta, period)
    theory = biesel_piston(kd) * stroke
    ratio = height / theory
    print(f"kd={kd:.4f} L={wavelength:.4f} m gauge x={x_gauge:.3f} m window [{t0:.2f}, "
          f"{t1:.2f}] s: H={height:.5f} m, Biesel H={theory:.5f} m (H/S {height / stroke:.4f} "
          f"vs {theory / stroke:.4f}), ratio {ratio:.4f}")
    assert ratio == pytest.approx(1.0, abs=0.10)
