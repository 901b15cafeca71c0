"""Exclusion rules of a particle after its update, written once for every backend.

Plain Python functions (like ``solver.terms``): ``solver.cpu_terms`` compiles them for the CPU
integrators and ``solver.cuda_terms`` for the GPU ones. DualSPHysics excludes a fluid particle
that leaves the domain or whose density leaves RhopOut (``JSphCpu::ComputeVerlet``'s
``UpdatePos`` and ``RhopOutMin/Max``); a non-finite value, or a boundary density above
RhopOutMax, means the run diverged. Codes in ``solver.layout``.
"""

from __future__ import annotations

import math

from solver.layout import (
    C_DOMAIN_MAX,
    C_DOMAIN_MIN,
    C_RHOPOUT_MAX,
    C_RHOPOUT_MIN,
    DIVERGED_BOUNDARY,
    DIVERGED_NONFINITE,
    OUT_DENSITY,
    OUT_POSITION,
)


def fluid_stays(i, dim, pos, rho_new, cst):
    """True when fluid particle i, just updated, is inside the domain and RhopOut.

    Nearly every particle stays, so this one test decides most of them: a NaN fails every
    comparison, so a particle that passes is in range and finite. The comparisons are joined
    with ``&``, not ``and``: no branch per comparison (with ``dim`` a compile-time constant
    the CPU Verlet update of the 21k-particle dam break took 113 us with ``&``, 123 us with
    ``and``, 2026-12-21).
    """
    inside = (cst[C_RHOPOUT_MIN] <= rho_new) & (rho_new <= cst[C_RHOPOUT_MAX])
    for d in range(dim):
        k = d if (d == 0 or dim == 3) else 2
        inside = inside & (cst[C_DOMAIN_MIN + k] <= pos[i, d]) & (pos[i, d]
                                                                  <= cst[C_DOMAIN_MAX + k])
    return inside


def flag_fluid(i, pos, rho_new, cst, outflag):
    """Set the exclusion flag of fluid particle i after its update (0: it stays).

    The full rules, in order: non-finite, out of the domain, density out of RhopOut. The CPU
    integrators call it only for the particles :func:`fluid_stays` does not pass (measured
    2026-12-21 on the 21k-particle dam break: the Verlet update took 388 us with these rules
    for every particle, 181 us with a test first).
    """
    dim = pos.shape[1]
    finite = math.isfinite(rho_new)
    for d in range(dim):
        finite = finite and math.isfinite(pos[i, d])
    if not finite:
        outflag[i] = DIVERGED_NONFINITE
        return
    for d in range(dim):
        k = d if (d == 0 or dim == 3) else 2
        if pos[i, d] < cst[C_DOMAIN_MIN + k] or pos[i, d] > cst[C_DOMAIN_MAX + k]:
            outflag[i] = OUT_POSITION
            return
    if rho_new < cst[C_RHOPOUT_MIN] or rho_new > cst[C_RHOPOUT_MAX]:
        outflag[i] = OUT_DENSITY


def flag_boundary(i, rho_new, cst, outflag):
    """Flag a boundary particle's non-finite or runaway (above RhopOutMax) density."""
    if not math.isfinite(rho_new):
        outflag[i] = DIVERGED_NONFINITE
    elif rho_new > cst[C_RHOPOUT_MAX]:
        outflag[i] = DIVERGED_BOUNDARY
