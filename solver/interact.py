"""The CPU pair loop: forces, density rates and viscdt from the terms of ``solver.terms``.

:func:`make_interact` builds one ``@njit(parallel=True, cache=True)`` kernel per combination of
plain constants (pattern B of ``shared/reference/model-codebases.md`` section 3): Numba folds the
disabled terms away, each combination is compiled once and cached on disk, and no jitted
function is captured or passed. The formulas are the compiled functions of
``solver.cpu_terms`` (the same Python functions the GPU kernels compile); this module only
forms the pair geometry, masks pairs and accumulates into both particles of a pair.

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

Each pair once. A particle meets only the neighbours after it in the cell order (the rest of
its own row of cells, then the later rows of its 5 x 5 (x 5) stencil of cells of h) and the pair
adds its terms to both particles: half the candidates and half the square roots, divisions
and kernel evaluations of a gather loop.
Threads take slabs of rows of cells in two colours (:func:`solver.neighbours.slab_bounds`, cut
by each row's estimated pair work), so no two threads add to one particle at once; the sums run
in a fixed order for a given thread count and state (a restart continues bit for bit), and
differ from the gather loop's in the last bits (1e-15 relative on the dam break). A particle's
cell is the one the sort gave it, not the one of its position now (DualSPHysics' ``dcell``): in
the Symplectic corrector each pair is still met exactly once. Measured 2026-12-21 on the
21k-particle 2-D dam break, one force evaluation alternated in one process against the gather
loop of the previous version: 0.79-0.86x its CPU time on one thread; with each particle's
neighbour data in one row of ``pair_val`` (one cache line in 2-D float64) instead of one array
per quantity, 0.81x.

Inside the loop: a pair outside the support leaves at once, and the choices per pair inside
it (fluid or boundary neighbour, approaching or not) are selects. Fourtakas' hydrostatic
density difference is a short series instead of a ``pow`` per pair. A branch-free loop that
computes every candidate and masks the outside ones, which LLVM vectorises, measured 2x
slower (the candidate ranges are short and half of them lie outside). In precision 32 the
pair arithmetic is float32, with the pair distance formed in float64 from the float64
positions first (so it is as exact as DualSPHysics' cell-relative positions). A pair costs
one division and one square root: ``1/rho`` comes per particle (a column of ``pair_val``) and
``1/(r^2 + eta^2)``, ``1/(rho_i + rho_j)`` from one division
(:func:`solver.terms.pair_reciprocals`), where the straight formulas divide five times;
neighbour indices are unsigned, which drops Numba's negative-index wraparound code (README,
"Measured figures").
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
    interface_pressure,
    laminar_viscosity,
    pair_reciprocals,
    pressure_term,
    tensile_coefficient,
    tensile_term,
    wendland_f_inside,
    wendland_w,
)
from solver.features import DensityDT, Kernel, TwoPhaseModel, ViscoTreatment
from solver.layout import (
    BUFFER,
    C_BK,
    C_C0,
    C_DDTGZ,
    C_DDTKH,
    C_ETA2,
    C_GAMMA,
    C_H,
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
    SLAB_HEADER,
    pair_row_start,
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
                  F32: bool, INFLOW: bool, TWO_PHASE: int):  # noqa: N803
    """Build the pair-interaction kernel for one combination of plain constants.

    ``F32`` selects float32 pair arithmetic (``Precision`` 32). The disk cache is keyed on
    every solver source file (``solver.jitcache``), so an edit to a term invalidates it.

    With ``TWO_PHASE`` (air-water, ``solver.multiphase``, where the terms are documented), each
    particle's phase ``phase[i]`` selects its own speed of sound and hydrostatic constants
    from ``pcst`` for density diffusion, which only sums over neighbours of the same phase;
    the pressure and continuity terms are those of the single-phase kernel (their volume
    form, see :func:`solver.terms.pressure_term`). ``TWO_PHASE`` is the
    ``solver.features.TwoPhaseModel`` (0: single phase): with ``ACOUSTIC`` an air-water pair
    takes the acoustic interface pressure (:func:`solver.terms.interface_pressure`, the
    impedances ``rho c0`` of each phase) in place of the sum ``p_i + p_j``, and the water's
    continuity leaves out its air neighbours (the air's keeps the water, walls keep both).
    Without two phases ``phase`` and ``pcst`` are not read (pass ``solver.layout.NO_PHASE``
    and ``NO_PHASE_CONSTANTS``).

    With ``INFLOW``, inlet/outlet buffer particles (ptype 3) act as fluid neighbours (their
    velocity and density are imposed by ``solver.inflow``) of fluid and boundary particles,
    as DualSPHysics' inout particles do; a buffer particle's own rates are discarded by
    ``solver.inflow``. With both, water ignores the buffer particles of an air zone (the open
    atmosphere gives way to water; kinematic buffer particles would stop it like a wall).
    """
    BUILT.append((DIM, KERNEL, VISCO, DDT, TENSILE, F32, INFLOW, TWO_PHASE))
    ACOUSTIC = TWO_PHASE == int(TwoPhaseModel.ACOUSTIC)  # noqa: N806
    WENDLAND = int(Kernel.WENDLAND)  # noqa: N806
    ARTIFICIAL = int(ViscoTreatment.ARTIFICIAL)  # noqa: N806
    LAMINAR = int(ViscoTreatment.LAMINAR)  # noqa: N806
    MOLTENI = int(DensityDT.MOLTENI)  # noqa: N806
    FOURTAKAS = int(DensityDT.FOURTAKAS)  # noqa: N806
    NC = CELLS_PER_SUPPORT  # noqa: N806
    FT = np.float32 if F32 else np.float64  # noqa: N806
    V0 = pair_row_start(DIM, F32)  # noqa: N806

    @njit(parallel=True, cache=True, fastmath=set(FASTMATH), error_model="numpy")
    def interact(n, pos, vel, rho, press, mass, ptype, phase, cell_begin, grid, cst, pcst, ace,
                 arho, viscdt, pair_val, pair_acc, slabs, quiet):
        """Forces, density rates and viscdt of particles ``0..n-1``, each pair evaluated once.

        ``grid`` = (ncx, ncy, ncz); ``cell_begin[c]`` is the first sorted particle of cell c.
        A particle meets only the neighbours after it in the cell order (the rest of its own
        row of cells, then the stencil's later rows) and each pair adds its terms to both:
        ``grad_j W_ji = -grad_i W_ij``, the pressure, viscosity and tensile factors are
        symmetric, continuity and density diffusion take the partner's mass and density.
        Threads work on slabs of rows of cells in two colours (:func:`slab_bounds`), so no two add
        to one particle at once, and the sums run in a fixed order for a given thread count.

        ``pair_val`` (>= n, ``solver.layout.pair_row_width``) and ``pair_acc`` (2, >= n) of
        the loop's float type are work arrays: each particle's neighbour data in one row (in
        float64 the position, then velocity, density, pressure, mass, 1/density), its
        density-diffusion sum and boundary-neighbour count; ``slabs`` are those of
        ``solver.neighbours.slab_bounds``. In precision 32 positions are read from ``pos``:
        the pair distance is formed in float64 first. In 3-D, ``quiet`` (>= n) flags the
        particles with no pair to evaluate (walls with no fluid or buffer particle in their
        forward stencil, ``solver.neighbours.pair_work_by_row``), which are skipped.
        """
        # The loops do not check bounds: work arrays too small would be written past their end.
        if (pair_val.shape[1] < V0 + DIM + 4 or pair_val.shape[0] < n
                or pair_acc.shape[0] < 2 or pair_acc.shape[1] < n
                or slabs[0] < 1 or slabs.shape[0] < slabs[0] + SLAB_HEADER + 1
                or (DIM == 3 and quiet.shape[0] < n)):
            raise ValueError("pair work arrays too small or slabs not cut "
                             "(solver.stepper.PairWork)")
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
        ncx = grid[0]
        ncy = grid[1]
        ncz = grid[2]
        plane = ncx * ncy
        for k in prange(n):
            for d in range(DIM):
                if not F32:
                    pair_val[k, d] = pos[k, d]
                pair_val[k, V0 + d] = vel[k, d]
                ace[k, d] = 0.0
            pair_val[k, V0 + DIM] = rho[k]
            pair_val[k, V0 + DIM + 1] = press[k]
            pair_val[k, V0 + DIM + 2] = mass[k]
            pair_val[k, V0 + DIM + 3] = 1.0 / rho[k]
            pair_acc[0, k] = 0.0
            pair_acc[1, k] = 0.0
            arho[k] = 0.0
            viscdt[k] = 0.0
        qddt = pair_acc[0]
        qnb = pair_acc[1]
        n_slabs = slabs[0]
        n_seg = slabs[1]
        seg_rows = slabs[2]
        bound = slabs[SLAB_HEADER:]
        for colour in range(2):
            for t in prange((n_slabs - colour + 1) // 2):
                s = 2 * t + colour
                for seg in range(n_seg):
                    c = (seg * seg_rows + bound[s]) * ncx
                    end = cell_begin[(seg * seg_rows + bound[s + 1]) * ncx]
                    for i in range(cell_begin[c], end):
                        # i's cell is the one the sort put it in (DualSPHysics' dcell), not the
                        # one of its position now: each pair is met exactly once after a move too
                        while cell_begin[c + 1] <= i:
                            c += 1
                        if DIM == 3:
                            if quiet[i]:
                                continue  # a wall particle with no fluid in reach
                        cz = c // plane
                        cy = (c - cz * plane) // ncx
                        cx = c - cz * plane - cy * ncx
                        pti = ptype[i]
                        fluid_i = pti == FLUID
                        like_i = fluid_i | (INFLOW & (pti == BUFFER))  # a fluid neighbour to j
                        ki = 0
                        rho0_i = cst[C_RHO0]
                        ddtgz_i = cst[C_DDTGZ]
                        inv_gamma_i = 1.0 / cst[C_GAMMA]
                        if TWO_PHASE:
                            # The phase's own constants for density diffusion (solver.multiphase),
                            # which sums over pairs of one phase only: they are the pair's.
                            ki = phase[i]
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
                        mi = FT(mass[i])
                        irhoi = pair_val[i, V0 + DIM + 3]
                        tens_i = zero
                        if TENSILE:
                            tens_i = tensile_coefficient(pi, irhoi, t_pos, t_neg, zero)
                        vis_of_i = vis_f if like_i else vis_b  # the coefficient j sees in i
                        ax = zero
                        ay = zero
                        az = zero
                        ar = zero
                        vdt = zero
                        ddt = zero
                        n_bound = zero  # boundary neighbours (DensityDT 1, 2: none next to walls)
                        x0 = max(cx - NC, 0)
                        x1 = min(cx + NC, ncx - 1)
                        for zz in range(cz, min(cz + NC + 1, ncz)):
                            for yy in range(max(cy - NC, 0) if zz > cz else cy,
                                            min(cy + NC + 1, ncy)):
                                row = (zz * ncy + yy) * ncx
                                # own row: the particles after i; a later row: the stencil's cells
                                own = zz == cz and yy == cy
                                jbeg = i + 1 if own else cell_begin[row + x0]
                                for jj in range(jbeg, cell_begin[row + x1 + 1]):
                                    j = np.uint64(jj)  # unsigned: no negative-index wraparound
                                    drx = FT(xi - (pos[j, 0] if F32 else pair_val[j, 0]))
                                    drz = FT(zi - (pos[j, DIM - 1] if F32
                                                   else pair_val[j, DIM - 1]))
                                    dry = zero
                                    if DIM == 3:
                                        dry = FT(yi - (pos[j, 1] if F32 else pair_val[j, 1]))
                                    r2 = drx * drx + dry * dry + drz * drz
                                    if not ((r2 < support2) & (r2 > tiny)):
                                        continue
                                    ptj = ptype[j]
                                    fluid_j = ptj == FLUID
                                    like_j = fluid_j | (INFLOW & (ptj == BUFFER))
                                    # A fluid particle takes every term from any neighbour, a wall
                                    # (or buffer) particle continuity and viscdt from fluid (and
                                    # buffer) neighbours; wall-wall pairs do nothing (DBC).
                                    do_i = fluid_i | like_j
                                    do_j = fluid_j | like_i
                                    if TWO_PHASE and INFLOW:
                                        # Water does not see an air zone's buffer: it stands for
                                        # the open atmosphere, which gives way to water (kinematic
                                        # buffer particles would stop it like a wall); water
                                        # reaching the zone leaves through it (solver.inflow).
                                        kj = phase[j]
                                        if fluid_i and ki == 0 and ptj == BUFFER and kj != 0:
                                            do_i = False
                                        if fluid_j and kj == 0 and pti == BUFFER and ki != 0:
                                            do_j = False
                                    if not (do_i | do_j):
                                        continue
                                    q = np.sqrt(r2) * inv_h
                                    if KERNEL == WENDLAND:
                                        fac = wendland_f_inside(one - half * q, bk)
                                    else:
                                        fac = FT(cubic_f(q, bk))
                                    frx = fac * drx
                                    fry = fac * dry
                                    frz = fac * drz
                                    dvx = vxi - pair_val[j, V0]
                                    dvz = vzi - pair_val[j, V0 + DIM - 1]
                                    dvy = vyi - pair_val[j, V0 + 1] if DIM == 3 else zero
                                    dot = drx * dvx + dry * dvy + drz * dvz
                                    mj = pair_val[j, V0 + DIM + 2]
                                    rhoj = pair_val[j, V0 + DIM]
                                    irhoj = pair_val[j, V0 + DIM + 3]
                                    pj = pair_val[j, V0 + DIM + 1]
                                    ir2, irsum = pair_reciprocals(r2 + eta2, rhoi + rhoj, one)
                                    dot_ir2 = dot * ir2
                                    dv_grad = dvx * frx + dvy * fry + dvz * frz
                                    # The acoustic interface: water's density does not follow
                                    # the air's velocity (at 1000:1 the interface moves with the
                                    # water, as at a free surface); the air's follows the water's.
                                    cont_i = do_i
                                    cont_j = do_j
                                    across = False  # an air-water pair of fluid particles
                                    if ACOUSTIC:
                                        across = fluid_i and fluid_j and phase[j] != ki
                                        if across:
                                            if ki == 0:
                                                cont_i = False
                                            else:
                                                cont_j = False
                                    if do_i:
                                        vdt = max(vdt, dot_ir2)
                                    if cont_i:
                                        ar += continuity_term(mj, dv_grad, rhoi, irhoj)
                                    if do_j:
                                        viscdt[j] = max(viscdt[j], dot_ir2)
                                    if cont_j:
                                        arho[j] += continuity_term(mi, dv_grad, rhoj, irhoi)
                                    full_i = fluid_i & do_i
                                    full_j = fluid_j & do_j
                                    if not (full_i | full_j):
                                        continue
                                    prs = pressure_term(pi, pj, irhoi, irhoj)
                                    if across:
                                        # p_i + p_j -> 2 p*, p* the acoustic interface pressure
                                        # of the two phases' impedances rho c0
                                        pstar = interface_pressure(
                                            pi, pj, rhoi * FT(pcst[P_C0 + ki]),
                                            rhoj * FT(pcst[P_C0 + phase[j]]), -dot / np.sqrt(r2))
                                        prs = pressure_term(pstar, pstar, irhoi, irhoj)
                                    if TENSILE:
                                        if KERNEL == WENDLAND:
                                            wab = FT(wendland_w(q, ak))
                                        else:
                                            wab = FT(cubic_w(q, ak))
                                        tens_j = tensile_coefficient(pj, irhoj, t_pos, t_neg, zero)
                                        prs += tensile_term(wab, odw, tens_i, tens_j)
                                    vis_of_j = vis_f if like_j else vis_b
                                    dot_rf = drx * frx + dry * fry + drz * frz
                                    # Two-phase: never diffuse density across the interface (it
                                    # would move water density into the air).
                                    same = True
                                    if TWO_PHASE:
                                        same = phase[j] == ki
                                    if full_i:
                                        prs_i = prs
                                        if VISCO == ARTIFICIAL:
                                            prs_i += artificial_viscosity(dot, dot_ir2, irsum,
                                                                          vis_of_j, zero)
                                        p_vpm = -prs_i * mj
                                        ax += p_vpm * frx
                                        ay += p_vpm * fry
                                        az += p_vpm * frz
                                        if VISCO == LAMINAR:
                                            lam = mj * laminar_viscosity(vis_of_j, dot_rf, ir2,
                                                                         irsum)
                                            ax += lam * dvx
                                            ay += lam * dvy
                                            az += lam * dvz
                                        if DDT == MOLTENI:
                                            d = ddt_molteni(mj, rhoi, irhoj, dot_rf * ir2, one)
                                        elif DDT != 0:
                                            drh = hydrostatic_density_difference(
                                                gz * drz, rho0_f, g1, g2, g3, g4)
                                            d = ddt_fourtakas(mj, rhoi, rhoj, irhoj, drh,
                                                              dot_rf * ir2)
                                        if DDT != 0:
                                            ddt += d if (like_j & same) else zero
                                            if DDT == MOLTENI or DDT == FOURTAKAS:
                                                n_bound += zero if like_j else one
                                    if full_j:
                                        prs_j = prs
                                        if VISCO == ARTIFICIAL:
                                            prs_j += artificial_viscosity(dot, dot_ir2, irsum,
                                                                          vis_of_i, zero)
                                        p_vpm_j = prs_j * mi  # grad_j W_ji = -grad_i W_ij
                                        ace[j, 0] += p_vpm_j * frx
                                        ace[j, DIM - 1] += p_vpm_j * frz
                                        if DIM == 3:
                                            ace[j, 1] += p_vpm_j * fry
                                        if VISCO == LAMINAR:
                                            lam_j = mi * laminar_viscosity(vis_of_i, dot_rf, ir2,
                                                                           irsum)
                                            ace[j, 0] -= lam_j * dvx
                                            ace[j, DIM - 1] -= lam_j * dvz
                                            if DIM == 3:
                                                ace[j, 1] -= lam_j * dvy
                                        if DDT == MOLTENI:
                                            d_j = ddt_molteni(mi, rhoj, irhoi, dot_rf * ir2, one)
                                        elif DDT != 0:
                                            drh_j = hydrostatic_density_difference(
                                                -(gz * drz), rho0_f, g1, g2, g3, g4)
                                            d_j = ddt_fourtakas(mi, rhoj, rhoi, irhoi, drh_j,
                                                                dot_rf * ir2)
                                        if DDT != 0:
                                            qddt[j] += d_j if (like_i & same) else zero
                                            if DDT == MOLTENI or DDT == FOURTAKAS:
                                                qnb[j] += zero if like_i else one
                        arho[i] += ar
                        viscdt[i] = max(viscdt[i], vdt)
                        ace[i, 0] += ax
                        ace[i, DIM - 1] += az
                        if DIM == 3:
                            ace[i, 1] += ay
                        qddt[i] += ddt
                        qnb[i] += n_bound
        if DDT != 0:
            # DensityDT 1 and 2 with DBC: no diffusion for a fluid particle next to a wall.
            for i in prange(n):
                if ptype[i] == FLUID and qnb[i] == zero:
                    c0_i = pcst[P_C0 + phase[i]] if TWO_PHASE else c0
                    arho[i] += FT(cst[C_DDTKH] * c0_i) * qddt[i]

    return interact
