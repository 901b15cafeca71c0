"""The CPU pair loop: forces, density rates and viscdt from the terms of ``solver.terms``.

:func:`make_interact` builds one ``@njit(parallel=True, cache=True)`` kernel per combination of
plain constants (pattern B of ``shared/reference/model-codebases.md`` section 3): Numba folds the
disabled terms away, each combination is compiled once and cached on disk, and no jitted
function is captured or passed. The formulas are the compiled functions of
``solver.cpu_terms`` (the same Python functions the GPU kernels compile); this module only
forms the pair geometry, masks pairs and accumulates.

Physics (DualSPHysics 5.4 ``JSphCpu::InteractionForcesFluid`` and ``InteractionForcesBound``;
``shared/reference/dualsphysics.md`` section 3), with ``r_ij = r_i - r_j``, ``v_ij = v_i - v_j``
and ``grad_i W_ij = F_ij r_ij``:

* momentum ``a_i = -sum_j m_j ((p_i + p_j)/(rho_i rho_j) + R_ij f^4 + Pi_ij) grad_i W_ij``
  (gravity is added by the integrator; the tensile term with the cubic kernel only), or with
  laminar viscosity ``+ sum_j m_j 4 nu (r_ij . grad W)/((r^2 + eta^2)(rho_i + rho_j)) v_ij``;
* continuity ``Drho_i = sum_j m_j (v_ij . grad_i W_ij) rho_i / rho_j`` for fluid and boundary
  particles; boundary-boundary pairs are skipped (dynamic boundary condition, Crespo et al.
  2007);
* density diffusion (Molteni & Colagrossi 2009; Fourtakas et al. 2019). With DBC, DensityDT 1
  and 2 give a fluid particle with any boundary neighbour no diffusion at all; DensityDT 3
  skips only the boundary pairs;
* ``viscdt_i = max_j (v_ij . r_ij)/(r^2 + eta^2)`` for the time step.

Speed (measured on the 21k-particle 2-D dam break, CPU time of one force evaluation on one
thread, loaded machine: 39 ms before this layout, 15-21 ms with it): the neighbour data are
copied once per evaluation into contiguous rows (:class:`solver.stepper.PairWork`), a pair
outside the support leaves the loop at once, and the choices per pair inside it (fluid or
boundary neighbour, approaching or not) are selects. Fourtakas' hydrostatic density
difference is a short series instead of a ``pow`` per pair. A branch-free loop that computes
every candidate and masks the outside ones, which LLVM vectorises, measured 2x slower (36-41
ms): the candidate ranges are short (about 10 in 2-D) and half of them lie outside. In
precision 32 the pair arithmetic is float32, with the pair distance formed in float64 from
the float64 positions first (so it is as exact as DualSPHysics' cell-relative positions).
A pair costs one division and one square root: ``1/rho`` comes per particle (a row of
``pair_val``) and ``1/(r^2 + eta^2)``, ``1/(rho_i + rho_j)`` from one division
(:func:`solver.terms.pair_reciprocals`), where the straight formulas divide five times;
neighbour indices are unsigned, which drops Numba's negative-index wraparound code. Measured
against the previous loop (2026-12-21, a 2-core host whose speed drifted by 2x, so ranges):
the force evaluation alone, alternated in one process, 10 % less time on the 21k-particle 2-D
dam break and 15 % less on the 17,811-particle 3-D one; whole runs of the benchmarks,
alternated, 1.3-1.6x the particle-steps per second in 2-D on 1 thread and 1.4x in 3-D on 2
(README, "Measured figures").
"""

from __future__ import annotations

from functools import cache

import numpy as np
from numba import njit, prange

import solver.jitcache  # noqa: F401  (solver kernels' cache key; before any @njit)
from solver.cpu_terms import (
    artificial_viscosity,
    binomial_coefficients,
    continuity_term,
    cubic_f,
    cubic_w,
    ddt_fourtakas,
    ddt_molteni,
    hydrostatic_density_difference,
    laminar_viscosity,
    pair_reciprocals,
    pressure_term,
    tensile_coefficient,
    tensile_term,
    wendland_f_inside,
    wendland_w,
)
from solver.features import DensityDT, Kernel, ViscoTreatment
from solver.layout import (
    BUFFER,
    C_BK,
    C_C0,
    C_CELL_INV,
    C_DDTGZ,
    C_DDTKH,
    C_ETA2,
    C_GAMMA,
    C_H,
    C_ORIGIN,
    C_RHO0,
    C_SUPPORT2,
    C_TENSILE_ODW,
    C_VISCO,
    C_VISCO_BOUND,
    CELLS_PER_SUPPORT,
    FLUID,
    P_C0,
    P_DDTGZ,
    P_GAMMA,
    P_RHO0,
)
from solver.layout import C_AK as _C_AK

#: LLVM fast-math flags of the pair loops: contraction (FMA), no signed zeros, reciprocal and
#: approximate-function rewrites. Not ``nnan``/``ninf``: a diverging run must still produce
#: the non-finite values the integrators detect. Not ``reassoc``: with it, measured on the
#: 2-D dam break, the kernel loaded from Numba's disk cache and the one compiled in the
#: process differ in the last bits of the density rates (1e-14 relative), so a run
#: restarted in a new process would not continue bit for bit (tested in
#: tests/solver/test_cache_reproducible.py); the pair loops are scalar, so reassociation
#: bought no measurable speed.
FASTMATH = frozenset({"contract", "nsz", "arcp", "afn"})

#: (DIM, KERNEL, VISCO, DDT, TENSILE, F32, INFLOW, TWO_PHASE) of every pair kernel built in
#: this process, in order (tests check that a case builds only the combination it uses)
BUILT: list[tuple] = []


@cache
def make_interact(DIM: int, KERNEL: int, VISCO: int, DDT: int, TENSILE: bool,  # noqa: N803
                  F32: bool, INFLOW: bool, TWO_PHASE: bool):  # noqa: N803
    """Build the pair-interaction kernel for one combination of plain constants.

    ``F32`` selects float32 pair arithmetic (``Precision`` 32). The disk cache is keyed on
    every solver source file (``solver.jitcache``), so an edit to a term invalidates it.

    With ``TWO_PHASE`` (air-water, ``solver.multiphase``, where the terms are documented), each
    particle's phase ``phase[i]`` selects its own speed of sound and hydrostatic constants
    from ``pcst`` for density diffusion, which only sums over neighbours of the same phase;
    the pressure and continuity terms are those of the single-phase kernel (their volume
    form, see :func:`solver.terms.pressure_term`). Without it ``phase`` and ``pcst`` are not
    read (pass ``solver.layout.NO_PHASE`` and ``NO_PHASE_CONSTANTS``).

    With ``INFLOW``, inlet/outlet buffer particles (ptype 3) act as fluid neighbours (their
    velocity and density are imposed by ``solver.inflow``) of fluid and boundary particles,
    as DualSPHysics' inout particles do; a buffer particle's own rates are discarded by
    ``solver.inflow``. With both, water ignores the buffer particles of an air zone (the open
    atmosphere gives way to water; kinematic buffer particles would stop it like a wall).
    """
    BUILT.append((DIM, KERNEL, VISCO, DDT, TENSILE, F32, INFLOW, TWO_PHASE))
    WENDLAND = int(Kernel.WENDLAND)  # noqa: N806
    ARTIFICIAL = int(ViscoTreatment.ARTIFICIAL)  # noqa: N806
    LAMINAR = int(ViscoTreatment.LAMINAR)  # noqa: N806
    MOLTENI = int(DensityDT.MOLTENI)  # noqa: N806
    FOURTAKAS = int(DensityDT.FOURTAKAS)  # noqa: N806
    NC = CELLS_PER_SUPPORT  # noqa: N806
    NO_INFLOW = not INFLOW  # noqa: N806
    FT = np.float32 if F32 else np.float64  # noqa: N806

    @njit(parallel=True, cache=True, fastmath=set(FASTMATH), error_model="numpy")
    def interact(n, pos, vel, rho, press, mass, ptype, phase, cell_begin, grid, cst, pcst, ace,
                 arho, viscdt, pair_pos, pair_val):
        """Forces, density rates and viscdt of particles ``0..n-1`` (gather over neighbours).

        ``grid`` = (ncx, ncy, ncz); ``cell_begin[c]`` is the first sorted particle of cell c.
        ``pair_pos`` (dim, >= n) float64 and ``pair_val`` (dim + 4, >= n) of the loop's float
        type are work arrays: the neighbour data are copied there first, one contiguous row
        per component (velocity, density, pressure, mass, 1/density), so each neighbour
        range is read from a few contiguous rows in the loop's float type.
        """
        # The loops do not check bounds: work arrays too small would be written past their end.
        if pair_val.shape[0] < DIM + 4 or pair_val.shape[1] < n or pair_pos.shape[1] < n:
            raise ValueError("pair work arrays too small (solver.stepper.PairWork)")
        zero = FT(0.0)
        one = FT(1.0)
        half = FT(0.5)
        tiny = FT(1e-18)
        h = cst[C_H]
        support2 = FT(cst[C_SUPPORT2])
        ak = FT(cst[_C_AK])
        bk = FT(cst[C_BK])
        c0 = cst[C_C0]
        eta2 = FT(cst[C_ETA2])
        inv_h = FT(1.0 / h)
        # 2 alpha c0 h (artificial) or 4 nu (laminar), for fluid and boundary neighbours
        if VISCO == ARTIFICIAL:
            vis_f = FT(2.0 * cst[C_VISCO] * c0 * h)
            vis_b = FT(2.0 * cst[C_VISCO_BOUND] * c0 * h)
        else:
            vis_f = FT(4.0 * cst[C_VISCO])
            vis_b = FT(4.0 * cst[C_VISCO_BOUND])
        odw = FT(cst[C_TENSILE_ODW])
        t_pos = FT(0.01)
        t_neg = FT(-0.2)
        cell_inv = cst[C_CELL_INV]
        ox = cst[C_ORIGIN]
        oy = cst[C_ORIGIN + 1]
        oz = cst[C_ORIGIN + 2]
        ncx = grid[0]
        ncy = grid[1]
        ncz = grid[2]
        for k in prange(n):
            for d in range(DIM):
                pair_pos[d, k] = pos[k, d]
                pair_val[d, k] = vel[k, d]
            pair_val[DIM, k] = rho[k]
            pair_val[DIM + 1, k] = press[k]
            pair_val[DIM + 2, k] = mass[k]
            pair_val[DIM + 3, k] = 1.0 / rho[k]
        px = pair_pos[0]
        pz = pair_pos[DIM - 1]
        py = pair_pos[1]
        qvx = pair_val[0]
        qvz = pair_val[DIM - 1]
        qvy = pair_val[1]
        qrho = pair_val[DIM]
        qp = pair_val[DIM + 1]
        qm = pair_val[DIM + 2]
        qir = pair_val[DIM + 3]
        for i in prange(n):
            fluid_i = ptype[i] == FLUID
            ki = 0
            c0_i = c0
            rho0_i = cst[C_RHO0]
            ddtgz_i = cst[C_DDTGZ]
            inv_gamma_i = 1.0 / cst[C_GAMMA]
            if TWO_PHASE:
                # The phase's own constants for density diffusion (solver.multiphase).
                ki = phase[i]
                c0_i = pcst[P_C0 + ki]
                rho0_i = pcst[P_RHO0 + ki]
                ddtgz_i = pcst[P_DDTGZ + ki]
                inv_gamma_i = 1.0 / pcst[P_GAMMA + ki]
            g1, g2, g3, g4 = binomial_coefficients(inv_gamma_i)
            g1 = FT(g1)
            g2 = FT(g2)
            g3 = FT(g3)
            g4 = FT(g4)
            rho0_f = FT(rho0_i)
            gz = FT(ddtgz_i)
            xi = pos[i, 0]
            zi = pos[i, DIM - 1]
            yi = pos[i, 1] if DIM == 3 else 0.0
            vxi = FT(vel[i, 0])
            vzi = FT(vel[i, DIM - 1])
            vyi = FT(vel[i, 1]) if DIM == 3 else zero
            rhoi = FT(rho[i])
            pi = FT(press[i])
            irhoi = one / rhoi
            tens_i = zero
            if TENSILE:
                tens_i = tensile_coefficient(pi, irhoi, t_pos, t_neg, zero)
            cx = min(max(int((xi - ox) * cell_inv), 0), ncx - 1)
            cz = min(max(int((zi - oz) * cell_inv), 0), ncz - 1)
            cy = min(max(int((yi - oy) * cell_inv), 0), ncy - 1) if DIM == 3 else 0
            ax = zero
            ay = zero
            az = zero
            ar = zero
            vdt = zero
            ddt = zero
            n_bound = 0  # boundary neighbours (DensityDT 1, 2: no diffusion next to walls)
            x0 = max(cx - NC, 0)
            x1 = min(cx + NC, ncx - 1)
            for zz in range(max(cz - NC, 0), min(cz + NC + 1, ncz)):
                for yy in range(max(cy - NC, 0), min(cy + NC + 1, ncy)):
                    row = (zz * ncy + yy) * ncx
                    jbeg = cell_begin[row + x0]
                    jend = cell_begin[row + x1 + 1]
                    if not fluid_i:
                        # Boundary particle: continuity and viscdt from fluid neighbours only.
                        for jj in range(jbeg, jend):
                            j = np.uint64(jj)  # unsigned: no negative-index wraparound code
                            b_drx = FT(xi - px[j])
                            b_drz = FT(zi - pz[j])
                            b_dry = FT(yi - py[j]) if DIM == 3 else zero
                            b_r2 = b_drx * b_drx + b_dry * b_dry + b_drz * b_drz
                            b_ptj = ptype[j]
                            b_fluid_j = (b_ptj == FLUID) | (INFLOW & (b_ptj == BUFFER))
                            if not ((b_r2 < support2) & (b_r2 > tiny) & b_fluid_j):
                                continue
                            b_q = np.sqrt(b_r2) * inv_h
                            if KERNEL == WENDLAND:
                                b_fac = wendland_f_inside(one - half * b_q, bk)
                            else:
                                b_fac = FT(cubic_f(b_q, bk))
                            b_dvx = vxi - qvx[j]
                            b_dvz = vzi - qvz[j]
                            b_dvy = vyi - qvy[j] if DIM == 3 else zero
                            b_dot = b_drx * b_dvx + b_dry * b_dvy + b_drz * b_dvz
                            b_dot_ir2 = b_dot / (b_r2 + eta2)
                            vdt = max(vdt, b_dot_ir2)
                            ar += continuity_term(qm[j], b_dot * b_fac, rhoi, qir[j])
                        continue
                    for jj in range(jbeg, jend):
                        j = np.uint64(jj)  # as above
                        drx = FT(xi - px[j])
                        drz = FT(zi - pz[j])
                        dry = FT(yi - py[j]) if DIM == 3 else zero
                        r2 = drx * drx + dry * dry + drz * drz
                        ptj = ptype[j]
                        # Buffer particles are fluid neighbours of fluid and walls alike, so a
                        # buffer particle turning fluid (or fluid turning buffer) changes
                        # nothing a wall sees; only removals need solver.inflow's correction.
                        fluid_j = (ptj == FLUID) | (INFLOW & (ptj == BUFFER))
                        bound_j = (ptj != FLUID) & (NO_INFLOW | (ptj != BUFFER))
                        inside = (r2 < support2) & (r2 > tiny)
                        if not inside:
                            continue
                        if TWO_PHASE and INFLOW:
                            # Water does not see an air zone's buffer: that buffer stands for
                            # the open atmosphere, which gives way to water (kinematic buffer
                            # particles would stop and compress it like a wall); water
                            # reaching the zone leaves through it (solver.inflow).
                            if ki == 0 and ptj == BUFFER and phase[j] != 0:
                                continue
                        q = np.sqrt(r2) * inv_h
                        if KERNEL == WENDLAND:
                            fac = wendland_f_inside(one - half * q, bk)
                        else:
                            fac = FT(cubic_f(q, bk))
                        frx = fac * drx
                        fry = fac * dry
                        frz = fac * drz
                        dvx = vxi - qvx[j]
                        dvz = vzi - qvz[j]
                        dvy = vyi - qvy[j] if DIM == 3 else zero
                        dot = drx * dvx + dry * dvy + drz * dvz
                        mj = qm[j]
                        rhoj = qrho[j]
                        irhoj = qir[j]
                        pj = qp[j]
                        ir2, irsum = pair_reciprocals(r2 + eta2, rhoi + rhoj, one)
                        dot_ir2 = dot * ir2
                        vdt = max(vdt, dot_ir2)
                        ar += continuity_term(mj, dvx * frx + dvy * fry + dvz * frz, rhoi, irhoj)
                        prs = pressure_term(pi, pj, irhoi, irhoj)
                        if TENSILE:
                            if KERNEL == WENDLAND:
                                wab = FT(wendland_w(q, ak))
                            else:
                                wab = FT(cubic_w(q, ak))
                            tens_j = tensile_coefficient(pj, irhoj, t_pos, t_neg, zero)
                            prs += tensile_term(wab, odw, tens_i, tens_j)
                        vis = vis_f if fluid_j else vis_b
                        if VISCO == ARTIFICIAL:
                            prs += artificial_viscosity(dot, dot_ir2, irsum, vis, zero)
                        p_vpm = -prs * mj
                        ax += p_vpm * frx
                        ay += p_vpm * fry
                        az += p_vpm * frz
                        if VISCO == LAMINAR:
                            dot_rf = drx * frx + dry * fry + drz * frz
                            lam = mj * laminar_viscosity(vis, dot_rf, ir2, irsum)
                            ax += lam * dvx
                            ay += lam * dvy
                            az += lam * dvz
                        if DDT != 0:
                            # Two-phase: never diffuse density across the interface (it would
                            # move water density into the air).
                            same = fluid_j
                            if TWO_PHASE:
                                same = same & (phase[j] == ki)
                            dot_rf_ir2 = (drx * frx + dry * fry + drz * frz) * ir2
                            if DDT == MOLTENI:
                                d = ddt_molteni(mj, rhoi, irhoj, dot_rf_ir2, one)
                            else:
                                drh = hydrostatic_density_difference(gz * drz, rho0_f, g1, g2,
                                                                     g3, g4)
                                d = ddt_fourtakas(mj, rhoi, rhoj, irhoj, drh, dot_rf_ir2)
                            ddt += d if same else zero
                            if DDT == MOLTENI or DDT == FOURTAKAS:
                                n_bound += bound_j
            if DDT != 0 and fluid_i and n_bound == 0:
                ar += FT(cst[C_DDTKH] * c0_i) * ddt
            arho[i] = ar
            viscdt[i] = vdt
            ace[i, 0] = ax
            ace[i, DIM - 1] = az
            if DIM == 3:
                ace[i, 1] = ay

    return interact
