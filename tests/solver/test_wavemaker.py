"""Piston wavemaker (template ``wavemaker2d``): generated wave height against linear theory.

Biesel's transfer function of a piston wavemaker in water of depth d (Biesel & Suquet 1951;
Dean & Dalrymple 1991, "Water Wave Mechanics for Engineers and Scientists", section 6.2,
eq. 6.20): the progressive wave far from the paddle has height

    H / S = 2 (cosh(2 k d) - 1) / (sinh(2 k d) + 2 k d)

for a paddle stroke S, with k from the linear dispersion relation omega^2 = g k tanh(k d).
The height is measured as twice the first-harmonic amplitude of the surface elevation at a
gauge half a wavelength (2.7 depths: the evanescent modes of the paddle, whose decay length
is below d / 2.8, are down to 1e-3 there) from the paddle, over whole periods after the wave has
arrived and before the reflection from the far wall returns (group velocity c_g = c/2
(1 + 2kd / sinh 2kd)). The paddle is driven from a file (``mvrectfile``) with an amplitude
ramp, so it starts from rest about its mean position. The elevation is the fluid
volume per unit length under a smoothing window (the particles' area dp^2 summed with a
normalised Gaussian of width 1.5 dp in x).
"""

import math
import re
from pathlib import Path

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


def paddle_rows(period: float, stroke: float, ramp: float, t_end: float, step: float):
    """(t, x) rows of the paddle: x = S/2 r(t) sin(2 pi t / T), r = (1 - cos(pi t / ramp))/2
    up to ``ramp`` and 1 after. The ramp starts the paddle from rest without moving its mean
    position (a piston that starts from rest with ``mvrectsinu`` at phase 90 degrees, x = S/2
    (cos(wt) - 1), oscillates about -S/2: the retreat sends a long depression wave that comes
    back from the far wall during the measurement)."""
    t = np.arange(0.0, t_end + step, step)
    r = np.where(t < ramp, 0.5 * (1 - np.cos(np.pi * np.minimum(t, ramp) / ramp)), 1.0)
    return t, 0.5 * stroke * r * np.sin(2 * np.pi * t / period)


def build_case(folder: Path, ramp_periods: float = 2.0, **params) -> Path:
    """The ``wavemaker2d`` case with its paddle driven from a file (``mvrectfile``) of
    :func:`paddle_rows`; returns the ``_Def.xml`` path."""
    p = templates.resolve_params("wavemaker2d", **params)
    xml = templates.write("wavemaker2d", folder, **params)
    t, x = paddle_rows(p["period"], p["stroke"], ramp_periods * p["period"], p["time_max"],
                       p["period"] / 100)
    (folder / "paddle.csv").write_text("# time [s]; x [m]\n" + "".join(
        f"{float(a)!r};{float(b)!r}\n" for a, b in zip(t, x, strict=True)))
    text, n = re.subn(r"<mvrectsinu .*?</mvrectsinu>",
                      f'<mvrectfile id="1" duration="{p["time_max"]!r}"><file name="paddle.csv" '
                      'fields="2" fieldtime="0" fieldx="1" /></mvrectfile>',
                      xml.read_text(), flags=re.S)
    assert n == 1
    xml.write_text(text)
    return xml


def measure(out: Path, x_over_wavelength: float, ramp_periods: float = 2.0, **params):
    """(H measured, H Biesel, details) at the gauge ``x_over_wavelength`` wavelengths from the
    paddle, over the whole periods between the wave's arrival (after the ramp, plus one
    period) and the return of the reflection from the far wall."""
    from solver.snapshot import list_snapshots, read_snapshot

    p = templates.resolve_params("wavemaker2d", **params)
    dp, period, stroke, length = p["dp"], p["period"], p["stroke"], p["length"]
    snaps = [read_snapshot(f) for f in list_snapshots(out / "data")]
    d = float(snaps[0].pos[snaps[0].ptype == 1, 2].max())  # top row above the bottom (z = 0)
    k = wavenumber(period, d)
    kd = k * d
    wavelength = 2 * math.pi / k
    cg = 0.5 * (wavelength / period) * (1 + 2 * kd / math.sinh(2 * kd))
    x_gauge = x_over_wavelength * wavelength
    t_arrive = ramp_periods * period + x_gauge / cg + period
    t_back = (2 * length - x_gauge) / cg  # the reflection from the far wall is back
    t1 = min(t_back, snaps[-1].time)
    n_periods = int((t1 - t_arrive) / period)
    t0 = t1 - n_periods * period
    t = np.array([s.time for s in snaps])
    use = (t >= t0) & (t <= t1)
    eta = np.array([gauge(s, x_gauge, 1.5 * dp, dp) for s, u in zip(snaps, use, strict=True)
                    if u])
    height = first_harmonic_height(t[use], eta, period) if n_periods else float("nan")
    theory = biesel_piston(kd) * stroke
    info = dict(d=d, kd=kd, wavelength=wavelength, x=x_gauge, t0=t0, t1=t1, n=n_periods)
    return height, theory, info


#: the measured case: the template at d / dp = 20 (at its default d / dp = 12 the wave loses
#: 15-30 % of its height over the first wavelength, docs/motion.md), a short flume and one ramp
#: period to keep the run near 20 minutes on one core; alpha = 0.003 (0.01 damps 5 % more)
CASE = {"dp": 0.0075, "visco": 0.003, "length": 1.7, "time_max": 4.0}
RAMP_PERIODS = 1.0
GAUGE_WAVELENGTHS = 0.5  # 2.7 depths: the evanescent modes are below 1e-3 of the wave there


@pytest.mark.slow
def test_piston_wave_height_matches_biesel(tmp_path):
    from solver.run import run_case
    from xmlcase.cli import main as gencase_main

    xml = build_case(tmp_path, ramp_periods=RAMP_PERIODS, **CASE)
    out = tmp_path / "out"
    assert gencase_main([str(xml), str(out)]) == 0
    assert (out / "paddle.csv").is_file()
    assert run_case(out, progress=None, stream=None)["status"] == "finished"
    height, theory, info = measure(out, GAUGE_WAVELENGTHS, ramp_periods=RAMP_PERIODS, **CASE)
    p = templates.resolve_params("wavemaker2d", **CASE)
    assert info["d"] == pytest.approx(p["depth"], abs=1e-9) and info["n"] >= 2
    ratio = height / theory
    print(f"kd={info['kd']:.4f} L={info['wavelength']:.4f} m gauge x={info['x']:.3f} m window "
          f"[{info['t0']:.2f}, {info['t1']:.2f}] s ({info['n']} periods): H={height:.5f} m, "
          f"Biesel H={theory:.5f} m (H/S {height / p['stroke']:.4f} vs "
          f"{theory / p['stroke']:.4f}), ratio {ratio:.4f}")
    assert ratio == pytest.approx(1.0, abs=0.10)
