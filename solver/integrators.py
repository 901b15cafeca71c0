"""Time integration: equation of state, variable time step, Verlet and Symplectic updates.

All kernels are feature-independent module-level functions (the formulas they share with the
GPU backend come from ``solver.terms``) (they loop over ``pos.shape[1]``
components); ``solver.assemble`` picks the stepper class. Formulas follow DualSPHysics 5.4
(``shared/reference/dualsphysics.md`` section 3):

* Tait EOS: ``p = B ((rho/rho0)^gamma - 1)`` (Monaghan 1994; Batchelor 1967).
* Time step (``JSphCpu::DtVariable``): ``dt1 = sqrt(h / |a|max)`` over fluid without gravity,
  ``dt2 = h / (max(c0, 10 |v|max) + h viscdt_max)``, ``dt = CFL min(dt1, dt2)``, at least DtMin.
* Verlet (Verlet 1967; ``ComputeVerlet``): ``v^{n+1} = v^{n-1} + 2 dt (a^n + g)``,
  ``rho^{n+1} = rho^{n-1} + 2 dt Drho^n``, ``r^{n+1} = r^n + dt v^n + dt^2/2 (a^n + g)``; every
  VerletSteps-th step an Euler step ``v^{n+1} = v^n + dt (a^n + g)`` that decouples the two
  leapfrog sequences.
* Symplectic position Verlet (Leimkuhler 1996; ``ComputeSymplecticPre/Corr``): predictor
  ``rho^{n+1/2} = rho^n + dt/2 Drho^n``, ``v^{n+1/2} = v^n + dt/2 (a^n + g)``,
  ``r^{n+1/2} = r^n + dt/2 v^n``; corrector ``v^{n+1} = v^n + dt (a^{n+1/2} + g)``,
  ``r^{n+1} = r^n + dt/2 (v^n + v^{n+1})``, ``rho^{n+1} = rho^n (2 - eps)/(2 + eps)`` with
  ``eps = -(Drho^{n+1/2} / rho^{n+1/2}) dt``.
* Dynamic boundary particles only evolve density, clamped at ``rho >= rho0`` after each update
  (``ComputeVelrhoBound``: "to prevent absorption").

Excluded fluid particles get an ``outflag`` (codes in ``solver.layout``): out of the domain,
density outside RhopOut; a non-finite value or a boundary particle whose density left RhopOut
is divergence (the run stops).
"""

from __future__ import annotations

import math

from numba import njit, prange

import solver.jitcache  # noqa: F401  (solver kernels' cache key; before any @njit)
from solver.cpu_terms import (
    dbc_density,
    flag_boundary,
    flag_fluid,
    fluid_stays,
    tait_pressure,
)
from solver.layout import (
    C_B,
    C_GAMMA,
    C_GRAV,
    C_RHO0,
    DIVERGED_BOUNDARY,
)


@njit(parallel=True, cache=True)
def eos_tait(n, rho, press, cst):
    """Tait pressure ``p = B ((rho/rho0)^gamma - 1)`` of particles ``0..n-1``."""
    b = cst[C_B]
    inv_rho0 = 1.0 / cst[C_RHO0]
    gamma = cst[C_GAMMA]
    for i in prange(n):
        press[i] = tait_pressure(rho[i], b, inv_rho0, gamma)


@njit(inline="always", cache=True)
def _dt_maxima(n, DIM, vel, ace, viscdt, ptype):  # noqa: N803
    """``(|a|max^2, |v|max^2, viscdt max)`` over particles ``0..n-1`` (``DIM`` a literal)."""
    acemax2 = 0.0
    velmax2 = 0.0
    viscmax = 0.0
    for i in range(n):
        if viscdt[i] > viscmax:  # a NaN never replaces the maximum
            viscmax = viscdt[i]
        if ptype[i] != 1:
            continue
        a2 = 0.0
        v2 = 0.0
        for d in range(DIM):
            a2 += ace[i, d] * ace[i, d]
            v2 += vel[i, d] * vel[i, d]
        acemax2 = max(acemax2, a2)
        velmax2 = max(velmax2, v2)
    return acemax2, velmax2, viscmax


@njit(cache=True)
def dt_variable(n, vel, ace, viscdt, ptype, h, c0, cfl, dtmin):
    """DualSPHysics' variable time step; returns ``(dt, clamped_to_dtmin)``."""
    if vel.shape[1] == 2:
        acemax2, velmax2, viscmax = _dt_maxima(n, 2, vel, ace, viscdt, ptype)
    else:
        acemax2, velmax2, viscmax = _dt_maxima(n, 3, vel, ace, viscdt, ptype)
    dt1 = math.sqrt(h / math.sqrt(acemax2)) if acemax2 > 0.0 else math.inf
    dt2 = h / (max(c0, 10.0 * math.sqrt(velmax2)) + h * viscmax)
    dt = cfl * min(dt1, dt2)
    if dt < dtmin:
        return dtmin, True
    return dt, False


# The updates run one inlined per-particle function with the dimension as a literal 2 or 3:
# a loop over a run-time ``pos.shape[1]`` is not unrolled, and the Verlet update of the
# 21k-particle 2-D dam break took 211 us on one thread that way against 113 us with this
# (with :func:`fluid_stays` in place of the full rules' first test), 2026-12-21.


@njit(inline="always", cache=True)
def _verlet_particle(i, DIM, euler, dt, dt2, dt205, rho0, pos, vel, rho, vel_m1, rho_m1,  # noqa: N803
                     ace, arho, ptype, cst, outflag):
    """Verlet update of particle i (``DIM`` a literal: the loops over it unroll)."""
    r = rho[i]
    rnew = (r if euler else rho_m1[i]) + dt2 * arho[i]
    rho_m1[i] = r
    if ptype[i] == 1:
        for d in range(DIM):
            k = d if (d == 0 or DIM == 3) else 2
            a = ace[i, d] + cst[C_GRAV + k]
            v = vel[i, d]
            pos[i, d] += v * dt + a * dt205
            base = v if euler else vel_m1[i, d]
            vel_m1[i, d] = v
            vel[i, d] = base + dt2 * a
        rho[i] = rnew
        if not fluid_stays(i, DIM, pos, rnew, cst):
            flag_fluid(i, pos, rnew, cst, outflag)
    else:
        flag_boundary(i, rnew, cst, outflag)
        rho[i] = dbc_density(rnew, rho0)


@njit(parallel=True, cache=True)
def verlet_update(n, euler, dt, pos, vel, rho, vel_m1, rho_m1, ace, arho, ptype, cst, outflag):
    """One Verlet step (``euler=True``: the decoupling Euler step) of particles ``0..n-1``."""
    dt2 = dt if euler else 2.0 * dt
    dt205 = 0.5 * dt * dt
    rho0 = cst[C_RHO0]
    if pos.shape[1] == 2:
        for i in prange(n):
            _verlet_particle(i, 2, euler, dt, dt2, dt205, rho0, pos, vel, rho, vel_m1, rho_m1,
                             ace, arho, ptype, cst, outflag)
    else:
        for i in prange(n):
            _verlet_particle(i, 3, euler, dt, dt2, dt205, rho0, pos, vel, rho, vel_m1, rho_m1,
                             ace, arho, ptype, cst, outflag)


@njit(inline="always", cache=True)
def _predictor_particle(i, DIM, hdt, rho0, pos, vel, rho, pos_pre, vel_pre, rho_pre, ace,  # noqa: N803
                        arho, ptype, cst, outflag):
    """Symplectic predictor of particle i (``DIM`` a literal)."""
    r = rho[i]
    rho_pre[i] = r
    rnew = r + hdt * arho[i]
    if ptype[i] == 1:
        for d in range(DIM):
            k = d if (d == 0 or DIM == 3) else 2
            v = vel[i, d]
            pos_pre[i, d] = pos[i, d]
            vel_pre[i, d] = v
            pos[i, d] += hdt * v
            vel[i, d] = v + hdt * (ace[i, d] + cst[C_GRAV + k])
        rho[i] = rnew
    else:
        for d in range(DIM):
            pos_pre[i, d] = pos[i, d]
            vel_pre[i, d] = vel[i, d]
        flag_boundary(i, rnew, cst, outflag)
        rho[i] = dbc_density(rnew, rho0)


@njit(parallel=True, cache=True)
def symplectic_pre(n, dt, pos, vel, rho, pos_pre, vel_pre, rho_pre, ace, arho, ptype, cst,
                   outflag):
    """Symplectic predictor: half step from the state at n, which is saved in ``*_pre``."""
    hdt = 0.5 * dt
    rho0 = cst[C_RHO0]
    if pos.shape[1] == 2:
        for i in prange(n):
            _predictor_particle(i, 2, hdt, rho0, pos, vel, rho, pos_pre, vel_pre, rho_pre, ace,
                                arho, ptype, cst, outflag)
    else:
        for i in prange(n):
            _predictor_particle(i, 3, hdt, rho0, pos, vel, rho, pos_pre, vel_pre, rho_pre, ace,
                                arho, ptype, cst, outflag)


@njit(inline="always", cache=True)
def _corrector_particle(i, DIM, dt, hdt, rho0, pos, vel, rho, pos_pre, vel_pre, rho_pre, ace,  # noqa: N803
                        arho, ptype, cst, outflag):
    """Symplectic corrector of particle i (``DIM`` a literal)."""
    eps = -(arho[i] / rho[i]) * dt
    rnew = rho_pre[i] * (2.0 - eps) / (2.0 + eps)
    if ptype[i] == 1:
        for d in range(DIM):
            k = d if (d == 0 or DIM == 3) else 2
            v0 = vel_pre[i, d]
            v1 = v0 + dt * (ace[i, d] + cst[C_GRAV + k])
            vel[i, d] = v1
            pos[i, d] = pos_pre[i, d] + hdt * (v0 + v1)
        rho[i] = rnew
        if not fluid_stays(i, DIM, pos, rnew, cst):
            flag_fluid(i, pos, rnew, cst, outflag)
    else:
        flag_boundary(i, rnew, cst, outflag)
        rho[i] = dbc_density(rnew, rho0)


@njit(parallel=True, cache=True)
def symplectic_corr(n, dt, pos, vel, rho, pos_pre, vel_pre, rho_pre, ace, arho, ptype, cst,
                    outflag):
    """Symplectic corrector: full step from the saved state with the mid-step rates."""
    hdt = 0.5 * dt
    rho0 = cst[C_RHO0]
    if pos.shape[1] == 2:
        for i in prange(n):
            _corrector_particle(i, 2, dt, hdt, rho0, pos, vel, rho, pos_pre, vel_pre, rho_pre,
                                ace, arho, ptype, cst, outflag)
    else:
        for i in prange(n):
            _corrector_particle(i, 3, dt, hdt, rho0, pos, vel, rho, pos_pre, vel_pre, rho_pre,
                                ace, arho, ptype, cst, outflag)


@njit(cache=True)
def scan_flags(n, outflag):
    """Return ``(number of excluded, index of the first diverged particle or -1)``."""
    nout = 0
    bad = -1
    for i in range(n):
        f = outflag[i]
        if f == 0:
            continue
        if f >= DIVERGED_BOUNDARY:
            if bad < 0:
                bad = i
        else:
            nout += 1
    return nout, bad
