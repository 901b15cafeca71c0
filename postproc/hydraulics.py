"""Stepped-spillway hydraulics from particle snapshots (method.md sections 2-3).

Definitions (method.md section 2-3; validation-data.md section 3):

* pseudo-bottom: the straight line through the step edges (outer corners); alpha its slope, t the
  unit vector down the chute along it, n the unit normal pointing into the flow;
* y: distance from the pseudo-bottom along n at a step edge; C(y) the air concentration there
  (:func:`postproc.measure.air_concentration`), V(y) the velocity component along t;
* Y90: the y at which C reaches 0.9 (first crossing upwards), V90 = V(Y90); of a snapshot's
  profile, or, as measured, of the time-mean profile over a window (:func:`mean_profile_y90`);
* critical depth dc = (q^2/g)^(1/3) and velocity Vc = (g q)^(1/3) = q/dc;
* discharge per unit width through a section: q = integral of (1 - C) u_n ds (u_n the velocity
  normal to the section), clear-water depth d = integral of (1 - C) ds, mean velocity q/d;
* section energies: E1 = H0 + H1 (H0 the crest height above section 2-2, H1 the head over the
  crest, surface level plus velocity head); E2 = h2 cos(alpha) + v2^2/(2g); dE = E1 - E2,
  eta = dE/E1 * 100 % (method.md section 3);
* averages over a steady window with their standard deviation and the standard error of the
  mean by batch means (:func:`batch_mean_error`); the window is given or detected
  (:func:`steady_window`).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np

from postproc.errors import MeasureError
from postproc.interpolate import Interpolator
from postproc.measure import air_concentration, particle_volume, run_constants, type_mask
from postproc.selection import TYPE_GROUPS
from solver.snapshot import Snapshot

G = 9.81


def critical_depth(q: float, g: float = G) -> float:
    """dc = (q^2/g)^(1/3) [m] for unit discharge q [m^2/s] (validation-data.md 3.1)."""
    return (q * q / g) ** (1.0 / 3.0)


def critical_velocity(q: float, g: float = G) -> float:
    """Vc = (g q)^(1/3) = q/dc [m/s] (validation-data.md 3.1)."""
    return (g * q) ** (1.0 / 3.0)


@dataclass(frozen=True)
class PseudoBottom:
    """The line through the step edges: slope angle, downstream tangent and upward normal (x, z)."""

    alpha: float  #: slope angle [rad], positive for a chute descending in +x
    tangent: np.ndarray  #: (tx, tz) unit vector down the chute
    normal: np.ndarray  #: (nx, nz) unit normal pointing into the flow (upwards)


def pseudo_bottom(edges: np.ndarray) -> PseudoBottom:
    """Least-squares line through the step edges ``(x, z)`` (at least two, x increasing)."""
    e = np.asarray(edges, dtype=np.float64)
    if e.ndim != 2 or e.shape[1] != 2 or len(e) < 2:
        raise MeasureError("spillway: 'edges' needs at least two [x, z] step edges")
    slope = np.polyfit(e[:, 0], e[:, 1], 1)[0]
    alpha = math.atan(-slope)
    t = np.array([math.cos(alpha), -math.sin(alpha)])
    n = np.array([math.sin(alpha), math.cos(alpha)])
    return PseudoBottom(alpha, t, n)


def line_points(origin_xz, direction_xz, s: np.ndarray, y_plane: float = 0.0) -> np.ndarray:
    """3-D points origin + s * direction in the x-z plane at y = ``y_plane``."""
    o = np.asarray(origin_xz, dtype=np.float64)
    d = np.asarray(direction_xz, dtype=np.float64)
    xz = o[None, :] + np.asarray(s)[:, None] * d[None, :]
    return np.c_[xz[:, 0], np.full(len(xz), y_plane), xz[:, 1]]


def profile(
    snap: Snapshot,
    points: np.ndarray,
    direction_xz: np.ndarray,
    vel_kclimit: float = 0.05,
) -> tuple[np.ndarray, np.ndarray]:
    """Air concentration C and velocity component along ``direction_xz`` at the points.

    ``direction_xz`` is one (x, z) unit vector or one per point, shape (npt, 2).

    The velocity is the Shepard interpolation over fluid particles; it is kept down to a
    kernel sum of ``vel_kclimit`` (default 0.05) so that it is defined at Y90, where by
    definition only about a tenth of the support holds water; below that it is NaN.
    """
    h, dim, kernel = run_constants(snap)
    fluid = type_mask(snap, set(TYPE_GROUPS["fluid"]))
    if snap.phase is not None:
        fluid &= snap.phase == 0
    interp = Interpolator(snap.pos[fluid], particle_volume(snap)[fluid], h, dim, kernel)
    _, vals = interp.interpolate(points, {"vel": snap.vel[fluid]}, kclimit=vel_kclimit)
    d = np.broadcast_to(np.asarray(direction_xz, dtype=np.float64), (len(points), 2))
    v = vals["vel"][:, 0] * d[:, 0] + vals["vel"][:, 2] * d[:, 1]
    return air_concentration(snap, points), v


def y90_v90(y: np.ndarray, c: np.ndarray, v: np.ndarray | None = None,
            level: float = 0.9) -> tuple[float, float]:
    """Depth where C first reaches ``level`` going up from the bed, and the velocity there.

    Linear interpolation between the two samples around the crossing; V90 by linear
    interpolation of the finite velocity samples at Y90. Returns (nan, nan) if C never reaches
    the level (profile too short) and Y90 = y[0] if C starts above it.
    """
    y = np.asarray(y, dtype=np.float64)
    c = np.asarray(c, dtype=np.float64)
    above = np.flatnonzero(c >= level)
    if len(above) == 0:
        return math.nan, math.nan
    k = above[0]
    if k == 0:
        y90 = float(y[0])
    else:
        y90 = float(y[k - 1] + (level - c[k - 1]) / (c[k] - c[k - 1]) * (y[k] - y[k - 1]))
    if v is None:
        return y90, math.nan
    v = np.asarray(v, dtype=np.float64)
    ok = np.isfinite(v)
    if not np.any(ok):
        return y90, math.nan
    return y90, float(np.interp(y90, y[ok], v[ok]))


def water_volume_between(snap: Snapshot, x0: float, x1: float) -> float:
    """Water volume V = sum of m_j / rho_j over the fluid particles with x0 < x_j < x1.

    Per unit width in 2-D [m^2]; buffer particles of inlet/outlet zones and air particles are
    not counted. Between two measuring sections it closes the mass balance
    q1 - q2 = dV/dt, so its time derivative is the rate at which the flow between them still
    stores water: zero in steady flow.
    """
    water = type_mask(snap, set(TYPE_GROUPS["fluid"] - TYPE_GROUPS["buffer"]))
    if snap.phase is not None:
        water &= snap.phase == 0
    x = snap.pos[:, 0]
    sel = water & (x > x0) & (x < x1)
    return float(particle_volume(snap)[sel].sum())


@dataclass
class SectionParticles:
    """The water particles near a section line in one snapshot (:func:`section_particles`).

    ``d`` is each particle's signed distance from the line, positive downstream; ``s`` its
    coordinate along the line from the section's start; ``vol`` m/rho.
    """

    time: float
    idp: np.ndarray
    d: np.ndarray
    s: np.ndarray
    vol: np.ndarray


def section_particles(snap: Snapshot, origin: tuple[float, float], along: np.ndarray,
                      downstream: np.ndarray, band: float) -> SectionParticles:
    """The water particles within ``band`` of a section line, for :func:`crossing_flux`.

    ``origin`` (x, z) is the section's start, ``along`` the unit vector along it and
    ``downstream`` the unit normal pointing downstream (x, z components). Water: the fluid
    particles that are neither inlet/outlet buffer nor air.
    """
    water = type_mask(snap, set(TYPE_GROUPS["fluid"] - TYPE_GROUPS["buffer"]))
    if snap.phase is not None:
        water &= snap.phase == 0
    rel = snap.pos[:, [0, 2]].astype(np.float64) - np.asarray(origin, dtype=np.float64)
    d = rel @ np.asarray(downstream, dtype=np.float64)
    keep = water & (np.abs(d) < band)
    return SectionParticles(float(snap.time), snap.idp[keep].astype(np.int64), d[keep],
                            (rel @ np.asarray(along, dtype=np.float64))[keep],
                            particle_volume(snap)[keep])


def crossing_flux(a: SectionParticles, b: SectionParticles, length: float) -> float:
    """Mean discharge through a section between two snapshots, counted by particle.

    The water volume (m/rho at the later snapshot) of the particles, matched by id, that went
    from upstream (d < 0) to downstream (d >= 0) of the section line through the section,
    0 <= s <= ``length`` at the point where the straight path between the two positions meets
    the line, less the volume that went back, over the time between the snapshots
    [m^2/s per unit width in 2-D]. This is DualSPHysics' FlowTool count, and unlike the
    interpolated q = int (1 - C) u_n ds of one snapshot it integrates the flux over the whole
    interval, jets and splashes included. It assumes that no particle both crosses and
    leaves the domain (or moves by more than the band) within one interval.
    """
    dt = b.time - a.time
    if not dt > 0:
        return math.nan
    _, ia, ib = np.intersect1d(a.idp, b.idp, assume_unique=True, return_indices=True)
    da, db = a.d[ia], b.d[ib]
    fwd = (da < 0.0) & (db >= 0.0)
    back = (da >= 0.0) & (db < 0.0)
    moved = fwd | back
    w = np.zeros_like(da)
    w[moved] = -da[moved] / (db[moved] - da[moved])  # where the path meets the line
    s_cross = a.s[ia] + w * (b.s[ib] - a.s[ia])
    on = (s_cross >= 0.0) & (s_cross <= length)
    vol = b.vol[ib]
    return float((vol[fwd & on].sum() - vol[back & on].sum()) / dt)


def section_discharge(s: np.ndarray, c: np.ndarray, un: np.ndarray) -> tuple[float, float]:
    """Unit discharge q = int (1 - C) u_n ds and clear-water depth d = int (1 - C) ds.

    Trapezoidal rule over the samples; NaN velocities (dry points) count as zero flow.
    """
    s = np.asarray(s, dtype=np.float64)
    water = 1.0 - np.clip(np.asarray(c, dtype=np.float64), 0.0, 1.0)
    u = np.nan_to_num(np.asarray(un, dtype=np.float64), nan=0.0)
    return float(np.trapezoid(water * u, s)), float(np.trapezoid(water, s))


def energy_upstream(z_crest: float, z_datum: float, z_surface: float, v1: float,
                    g: float = G) -> float:
    """E1 = H0 + H1 with H0 = z_crest - z_datum and H1 = (z_surface - z_crest) + v1^2/(2g).

    method.md section 3: H0 is the height of the weir crest above section 2-2, H1 the head
    over the weir at section 1-1 (here the total head: surface height over the crest plus the
    velocity head of the mean velocity v1 there).
    """
    return (z_crest - z_datum) + (z_surface - z_crest) + v1 * v1 / (2.0 * g)


def energy_downstream(h2: float, v2: float, alpha: float, g: float = G) -> float:
    """E2 = h2 cos(alpha) + v2^2/(2g) (method.md section 3); alpha in radians."""
    return h2 * math.cos(alpha) + v2 * v2 / (2.0 * g)


def dissipation_rate(e1: float, e2: float) -> float:
    """eta = (E1 - E2)/E1 * 100 [%] (method.md section 3)."""
    return (e1 - e2) / e1 * 100.0


def time_average(t: np.ndarray, x: np.ndarray, window: tuple[float, float]
                 ) -> tuple[float, float, int]:
    """Mean, sample standard deviation (ddof = 1) and count of the finite x with t in window."""
    xs = window_samples(t, x, window)
    n = len(xs)
    if n == 0:
        return math.nan, math.nan, 0
    std = float(np.std(xs, ddof=1)) if n > 1 else 0.0
    return float(np.mean(xs)), std, n


def window_samples(t: np.ndarray, x: np.ndarray, window: tuple[float, float]) -> np.ndarray:
    """The finite x with t in the window (ends included to 1e-9 of the time scale), in time
    order."""
    t = np.asarray(t, dtype=np.float64)
    x = np.asarray(x, dtype=np.float64)
    eps = 1e-9 * max(1.0, float(np.abs(t).max()) if len(t) else 1.0)
    sel = (t >= window[0] - eps) & (t <= window[1] + eps) & np.isfinite(x)
    return x[sel][np.argsort(t[sel], kind="stable")]


#: batches of the window mean's standard error (:func:`batch_mean_error`)
BATCHES = 8


def batch_mean_error(t: np.ndarray, x: np.ndarray, window: tuple[float, float],
                     batches: int = BATCHES) -> tuple[float, int]:
    """Standard error of the time mean of x over a window, by non-overlapping batch means.

    Successive snapshots of a turbulent flow are correlated, so the sample standard deviation
    over sqrt(n) understates the uncertainty of their mean. The finite samples in the window,
    in time order, are cut into ``b`` contiguous batches of equal size m = n // b (the first
    n - b m samples left out); with batch means X_1 .. X_b,

        SE = s_X / sqrt(b),   s_X^2 = sum_j (X_j - mean(X))^2 / (b - 1),

    which is the standard error of the mean when batches are longer than the correlation time
    (Flyvbjerg & Petersen 1989, *J. Chem. Phys.* 91, 461-466, "blocking"; Law & Kelton 2000,
    *Simulation Modeling and Analysis*, 3rd ed., section 9.5.3). ``b`` is ``batches`` or fewer
    so that each batch holds at least 2 samples; fewer than 2 batches give NaN.

    Returns
    -------
    (SE, b) : the standard error (same unit as x) and the number of batches used.
    """
    xs = window_samples(t, x, window)
    b = min(int(batches), len(xs) // 2)
    if b < 2:
        return math.nan, max(b, 0)
    m = len(xs) // b
    means = xs[len(xs) - b * m:].reshape(b, m).mean(axis=1)
    return float(np.std(means, ddof=1) / math.sqrt(b)), b


def mean_profile_y90(t: np.ndarray, y: np.ndarray, c: np.ndarray, v: np.ndarray,
                     window: tuple[float, float], batches: int = BATCHES,
                     level: float = 0.9) -> tuple[float, float, float, float, int]:
    """Y90 and V90 of the time-mean profile over a window, with batch-means standard errors.

    The measured Y90 is that of a time-averaged air concentration: a phase-detection probe
    held at each y records the void fraction C(y) as the fraction of time it sits in air, and
    Y90 is where that time-mean C reaches 0.90 (the UQ chute's measurements, Chanson & Toombes
    2002; method.md section 2): ``Y90 = y90_v90(y, mean_t C(y, t))``, V90 the time-mean
    velocity there. The mean of the
    snapshots' own Y90 is not the same quantity: a snapshot with air under a jet that leaves
    the step edge has C >= 0.9 at the bed and so a Y90 at the bed, however thick the jet.

    ``t`` (n,) are the snapshot times, ``y`` (m,) the profile abscissae, ``c`` and ``v``
    (n, m) the snapshots' profiles (NaN velocities, dry samples, are left out of the mean).
    The standard errors come from the Y90 and V90 of the mean profiles of ``b`` contiguous
    batches of the window's snapshots (as :func:`batch_mean_error`): SE = s/sqrt(b).

    Returns
    -------
    (Y90, V90, SE of Y90, SE of V90, b); NaN where C never reaches ``level``.
    """
    t = np.asarray(t, dtype=np.float64)
    c = np.asarray(c, dtype=np.float64)
    v = np.asarray(v, dtype=np.float64)
    eps = 1e-9 * max(1.0, float(np.abs(t).max()) if len(t) else 1.0)
    idx = np.flatnonzero((t >= window[0] - eps) & (t <= window[1] + eps))
    idx = idx[np.argsort(t[idx], kind="stable")]
    if len(idx) == 0:
        return math.nan, math.nan, math.nan, math.nan, 0

    def of(sel: np.ndarray) -> tuple[float, float]:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN (dry) velocity samples
            return y90_v90(y, c[sel].mean(axis=0), np.nanmean(v[sel], axis=0), level)

    y90, v90 = of(idx)
    b = min(int(batches), len(idx) // 2)
    if b < 2:
        return y90, v90, math.nan, math.nan, max(b, 0)
    m = len(idx) // b
    per = np.array([of(part) for part in idx[len(idx) - b * m:].reshape(b, m)])
    se = np.std(per, axis=0, ddof=1) / math.sqrt(b)
    return y90, v90, float(se[0]), float(se[1]), b


def steady_window(
    t: np.ndarray,
    x: np.ndarray,
    rtol: float = 0.02,
    min_points: int = 6,
    min_fraction: float = 0.25,
) -> tuple[float, float]:
    """Earliest start from which the rest of the series ``x(t)`` is steady.

    A tail x[i:] is steady when the means of its first and second halves differ by no more than
    ``rtol`` times its mean magnitude, or than twice the standard error of that difference
    (so turbulent noise does not count as drift), and it holds at least ``min_points`` samples
    and ``min_fraction`` of the series duration. Returns (t_start, t_end).

    Raises
    ------
    MeasureError
        If no tail qualifies (the run has not reached a steady state; give the window).
    """
    t = np.asarray(t, dtype=np.float64)
    x = np.asarray(x, dtype=np.float64)
    ok = np.isfinite(x)
    t, x = t[ok], x[ok]
    n = len(t)
    if n < min_points:
        raise MeasureError(
            f"steady window: {n} usable samples, need at least {min_points}; give the window"
        )
    duration = t[-1] - t[0]
    for i in range(0, n - min_points + 1):
        if t[-1] - t[i] < min_fraction * duration - 1e-12:
            break
        tail = x[i:]
        half = len(tail) // 2
        a, b = tail[:half], tail[half:]
        diff = abs(b.mean() - a.mean())
        scale = abs(tail.mean())
        se = math.sqrt(a.var(ddof=1) / len(a) + b.var(ddof=1) / len(b)) if half > 1 else 0.0
        if diff <= max(rtol * scale, 2.0 * se):
            return float(t[i]), float(t[-1])
    raise MeasureError(
        f"steady window: the series does not settle to within {rtol:.0%} "
        f"(t = {t[0]:g}..{t[-1]:g} s); run longer or give the window (-steady:t0:t1)"
    )
