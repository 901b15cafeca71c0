"""Feature set -> compiled stage kernels: the only module that branches on :class:`Features`.

Kernels whose formulas depend on the feature set are built by ``lru_cache`` factories that
return ``@njit(cache=True)`` closures capturing *plain integer constants* only (pattern B of
``shared/reference/model-codebases.md`` section 3): Numba folds the disabled branches away, each
combination is compiled once and cached on disk, and no jitted function is ever captured or
passed (that would defeat the disk cache). Feature-independent kernels live in
``solver.neighbours`` and ``solver.integrators`` as plain module-level functions.

Physics of the pair interaction (DualSPHysics 5.4 ``JSphCpu::InteractionForcesFluid`` and
``InteractionForcesBound``; formulas in ``shared/reference/dualsphysics.md`` section 3), with
``r_ij = r_i - r_j``, ``v_ij = v_i - v_j`` and ``grad_i W_ij = F_ij r_ij``:

* momentum: ``a_i = -sum_j m_j ((p_i + p_j)/(rho_i rho_j) + R_ij f^4 + Pi_ij) grad_i W_ij``
  (gravity is added by the integrator; ``R_ij f^4`` is Monaghan's tensile term, cubic only);
* continuity: ``Drho_i = sum_j m_j (v_ij . grad_i W_ij) rho_i / rho_j`` (fluid and boundary
  particles alike; boundary-boundary pairs are skipped, as in the dynamic boundary condition of
  Crespo et al. 2007);
* artificial viscosity (Monaghan 1992): ``Pi_ij = -alpha c0 mu_ij / rhobar_ij`` when
  ``v_ij . r_ij < 0``, ``mu_ij = h v_ij . r_ij / (r^2 + eta^2)``, ``eta^2 = (0.1 h)^2``, alpha
  times ViscoBoundFactor for boundary neighbours;
* laminar viscosity (Lo & Shao 2002): ``a_i += sum_j m_j 4 nu (r_ij . grad_i W)
  / ((r^2 + eta^2)(rho_i + rho_j)) v_ij``;
* density diffusion, Molteni & Colagrossi (2009): ``D_i = delta 2h c0 sum_j m_j (rho_i/rho_j - 1)
  (r_ij . grad_i W)/(r^2 + eta^2)``; Fourtakas et al. (2019): ``D_i = -delta 2h c0 sum_j
  (m_j/rho_j) ((rho_j - rho_i) - rho0 ((1 + rho0 |g| z_ij / B)^(1/gamma) - 1)) (r_ij . grad_i W)
  / (r^2 + eta^2)``. With DBC, DensityDT 1 and 2 give a fluid particle with any boundary
  neighbour no diffusion at all; DensityDT 3 skips only the boundary pairs;
* ``viscdt_i = max_j (v_ij . r_ij)/(r^2 + eta^2)`` for the time step.
"""

from __future__ import annotations

import hashlib
from functools import cache
from pathlib import Path
from typing import NamedTuple

import numpy as np
from numba import njit, prange

from solver.features import DensityDT, Features, Kernel, StepAlgorithm, ViscoTreatment
from solver.kernels import cubic_f, cubic_w, wendland_f, wendland_w

# Index of each physical constant in the float64 ``cst`` array handed to the kernels.
C_H, C_SUPPORT2, C_AK, C_BK, C_C0, C_B, C_RHO0, C_GAMMA, C_ETA2 = range(9)
C_VISCO, C_VISCO_BOUND, C_DDTKH, C_DDTGZ, C_TENSILE_ODW = range(9, 14)
C_RHOPOUT_MIN, C_RHOPOUT_MAX, C_CELL_INV = range(14, 17)
C_GRAV = 17  # 3 slots: gravity in internal components (2-D: x, z, unused)
C_ORIGIN = 20  # 3 slots: grid origin
C_DOMAIN_MIN = 23  # 3 slots
C_DOMAIN_MAX = 26  # 3 slots
N_CONSTANTS = 29

# Index of each per-phase constant in the float64 ``pcst`` array of a two-phase run (2 slots
# each: water, air; filled by ``solver.multiphase.phase_constants``).
P_RHO0, P_B, P_GAMMA, P_C0, P_DDTGZ, P_RHOMIN, P_RHOMAX = 0, 2, 4, 6, 8, 10, 12
P_CHI, P_BETA = 14, 15
N_PHASE_CONSTANTS = 16
#: ``phase`` and ``pcst`` arguments of a single-phase run (read by no compiled branch)
NO_PHASE = np.zeros(0, dtype=np.uint8)
NO_PHASE_CONSTANTS = np.zeros(N_PHASE_CONSTANTS, dtype=np.float64)

#: Cells per kernel support 2h: 1 gives cells of 2h (3 x 3 neighbour cells in 2-D), 2 gives
#: cells of h (5 x 5), which checks fewer candidate pairs (DualSPHysics' -cellmode:half).
CELLS_PER_SUPPORT = 2


def _source_key() -> int:
    """Digest of the kernel sources, captured by every closure so that the disk cache is
    invalidated when any of them changes (Numba does not notice edits in other files)."""
    here = Path(__file__).parent
    digest = hashlib.sha256()
    for name in ("assemble.py", "kernels.py", "neighbours.py", "integrators.py"):
        digest.update((here / name).read_bytes())
    return int(digest.hexdigest()[:12], 16)


SOURCE_KEY = _source_key()


def float_dtype(features: Features) -> type:
    """The floating-point type of velocity, density and force arrays (set here only)."""
    return np.float64 if features.precision == 64 else np.float32


def required_arrays(features: Features) -> dict[str, tuple[str, str]]:
    """Per-particle arrays the enabled terms need: name -> (shape kind, dtype kind).

    Shape kind ``"vec"`` is ``(n, dim)``, ``"scalar"`` is ``(n,)``; dtype kind ``"pos"``
    (float64), ``"float"`` (:func:`float_dtype`) or a NumPy dtype name.
    """
    arrays = {
        "pos": ("vec", "pos"),
        "vel": ("vec", "float"),
        "rho": ("scalar", "float"),
        "mass": ("scalar", "float"),
        "press": ("scalar", "float"),
        "ace": ("vec", "float"),
        "arho": ("scalar", "float"),
        "viscdt": ("scalar", "float"),
        "ptype": ("scalar", "uint8"),
        "mk": ("scalar", "uint16"),
        "idp": ("scalar", "uint32"),
        "outflag": ("scalar", "uint8"),
    }
    if features.integrator == StepAlgorithm.VERLET:
        # Verlet needs the previous step's velocity and density.
        arrays["vel_m1"] = ("vec", "float")
        arrays["rho_m1"] = ("scalar", "float")
    else:
        # Symplectic keeps the start-of-step state through predictor and corrector.
        arrays["pos_pre"] = ("vec", "pos")
        arrays["vel_pre"] = ("vec", "float")
        arrays["rho_pre"] = ("scalar", "float")
    if features.inflow is not None:
        # Zone index of each buffer particle (255 elsewhere; solver.inflow).
        arrays["zone"] = ("scalar", "uint8")
    if features.two_phase is not None:
        # Phase of each particle (0 water and boundaries, 1 air; solver.multiphase).
        arrays["phase"] = ("scalar", "uint8")
    return arrays


#: (DIM, KERNEL, VISCO, DDT, TENSILE, INFLOW, TWO_PHASE) of every pair kernel built in this
#: process, in order (tests check that a case builds only the combination it uses)
BUILT: list[tuple] = []


class StageKernels(NamedTuple):
    """Compiled kernels for one feature set."""

    features: Features
    interact: object


@cache
def kernels_for(features: Features) -> StageKernels:
    """Compiled (lazily, then cached) stage kernels for ``features``."""
    tensile = bool(features.tensile_correction)
    return StageKernels(
        features=features,
        interact=_make_interact(
            int(features.dim),
            int(features.kernel),
            int(features.viscosity),
            int(features.density_diffusion),
            tensile,
            features.inflow is not None,
            features.two_phase is not None,
        ),
    )


@cache
def _make_interact(DIM: int, KERNEL: int, VISCO: int, DDT: int, TENSILE: bool,  # noqa: N803
                   INFLOW: bool = False, TWO_PHASE: bool = False):  # noqa: N803
    """Build the pair-interaction kernel for one combination of plain integer constants.

    With ``TWO_PHASE`` (air-water, ``solver.multiphase``, where the terms are documented), each
    particle's phase ``phase[i]`` selects its own speed of sound and hydrostatic constants
    from ``pcst`` for density diffusion, which only sums over neighbours of the same phase;
    the pressure and continuity terms are those of the single-phase kernel, whose
    ``m_j / (rho_i rho_j)`` is the volume form ``V_j / rho_i`` that stays bounded across the
    1000:1 density ratio (Colagrossi & Landrini 2003). Without it ``phase`` and ``pcst`` are
    not read (pass :data:`NO_PHASE`, :data:`NO_PHASE_CONSTANTS`).

    With ``INFLOW``, inlet/outlet buffer particles (ptype 3) act as fluid neighbours (their
    velocity and density are imposed by ``solver.inflow``) of fluid and boundary particles,
    as DualSPHysics' inout particles do; a buffer particle's own rates are discarded by
    ``solver.inflow``. With both, water ignores the buffer particles of an air zone (the open
    atmosphere gives way to water; kinematic buffer particles would stop it like a wall).
    """
    BUILT.append((DIM, KERNEL, VISCO, DDT, TENSILE, INFLOW, TWO_PHASE))
    WENDLAND = int(Kernel.WENDLAND)  # noqa: N806
    ARTIFICIAL = int(ViscoTreatment.ARTIFICIAL)  # noqa: N806
    LAMINAR = int(ViscoTreatment.LAMINAR)  # noqa: N806
    MOLTENI = int(DensityDT.MOLTENI)  # noqa: N806
    FOURTAKAS = int(DensityDT.FOURTAKAS)  # noqa: N806
    FOURTAKAS_FULL = int(DensityDT.FOURTAKAS_FULL)  # noqa: N806
    SRC = SOURCE_KEY  # noqa: N806
    NC = CELLS_PER_SUPPORT  # noqa: N806

    @njit(parallel=True, cache=True, fastmath=False, error_model="numpy")
    def interact(n, pos, vel, rho, press, mass, ptype, phase, cell_begin, grid, cst, pcst, ace,
                 arho, viscdt):
        """Forces, density rates and viscdt of particles ``0..n-1`` (gather over neighbours).

        ``grid`` = (ncx, ncy, ncz); ``cell_begin[c]`` is the first sorted particle of cell c.
        """
        _src = SRC  # part of the closure, hence of the disk-cache key
        h = cst[C_H]
        support2 = cst[C_SUPPORT2]
        ak = cst[C_AK]
        bk = cst[C_BK]
        c0 = cst[C_C0]
        rho0 = cst[C_RHO0]
        eta2 = cst[C_ETA2]
        visco = cst[C_VISCO]
        visco_bound = cst[C_VISCO_BOUND]
        ddtkh_c0 = cst[C_DDTKH] * c0
        ddtgz = cst[C_DDTGZ]
        inv_gamma = 1.0 / cst[C_GAMMA]
        odw = cst[C_TENSILE_ODW]
        cell_inv = cst[C_CELL_INV]
        ox = cst[C_ORIGIN]
        oy = cst[C_ORIGIN + 1]
        oz = cst[C_ORIGIN + 2]
        ncx = grid[0]
        ncy = grid[1]
        ncz = grid[2]
        inv_h = 1.0 / h
        for i in prange(n):
            fluid_i = ptype[i] == 1
            ki = 0
            ddt_c0_i = ddtkh_c0
            rho0_i = rho0
            ddtgz_i = ddtgz
            inv_gamma_i = inv_gamma
            if TWO_PHASE:
                # The phase's own constants for density diffusion (solver.multiphase).
                ki = phase[i]
                ddt_c0_i = cst[C_DDTKH] * pcst[P_C0 + ki]
                rho0_i = pcst[P_RHO0 + ki]
                ddtgz_i = pcst[P_DDTGZ + ki]
                inv_gamma_i = 1.0 / pcst[P_GAMMA + ki]
            xi = pos[i, 0]
            zi = pos[i, DIM - 1]
            yi = pos[i, 1] if DIM == 3 else 0.0
            vxi = vel[i, 0]
            vzi = vel[i, DIM - 1]
            vyi = vel[i, 1] if DIM == 3 else 0.0
            rhoi = rho[i]
            pi = press[i]
            tens_i = 0.0
            if TENSILE:
                tens_i = pi / (rhoi * rhoi) * (0.01 if pi > 0.0 else -0.2)
            cx = min(max(int((xi - ox) * cell_inv), 0), ncx - 1)
            cz = min(max(int((zi - oz) * cell_inv), 0), ncz - 1)
            cy = min(max(int((yi - oy) * cell_inv), 0), ncy - 1) if DIM == 3 else 0
            ax = 0.0
            ay = 0.0
            az = 0.0
            ar = 0.0
            vdt = 0.0
            ddt = 0.0
            ddt_off = False
            x0 = max(cx - NC, 0)
            x1 = min(cx + NC, ncx - 1)
            for zz in range(max(cz - NC, 0), min(cz + NC + 1, ncz)):
                for yy in range(max(cy - NC, 0), min(cy + NC + 1, ncy)):
                    row = (zz * ncy + yy) * ncx
                    jbeg = cell_begin[row + x0]
                    jend = cell_begin[row + x1 + 1]
                    for j in range(jbeg, jend):
                        drx = xi - pos[j, 0]
                        drz = zi - pos[j, DIM - 1]
                        dry = yi - pos[j, 1] if DIM == 3 else 0.0
                        r2 = drx * drx + dry * dry + drz * drz
                        if r2 >= support2 or r2 < 1e-18:
                            continue
                        # Buffer particles are fluid neighbours of fluid and walls alike, so a
                        # buffer particle turning fluid (or fluid turning buffer) changes
                        # nothing a wall sees; only removals need solver.inflow's correction.
                        fluid_j = ptype[j] == 1 or (INFLOW and ptype[j] == 3)
                        if not fluid_i and not fluid_j:
                            continue  # DBC: no boundary-boundary pairs
                        if TWO_PHASE and INFLOW and fluid_i and ki == 0 and ptype[j] == 3 \
                                and phase[j] != 0:
                            # Water does not see an air zone's buffer: that buffer stands
                            # for the open atmosphere, which gives way to water. Kinematic
                            # buffer particles would stop (and compress) water like a wall;
                            # water reaching the zone leaves through it (solver.inflow).
                            continue
                        q = np.sqrt(r2) * inv_h
                        if KERNEL == WENDLAND:
                            fac = wendland_f(q, bk)
                        else:
                            fac = cubic_f(q, bk)
                        frx = fac * drx
                        fry = fac * dry
                        frz = fac * drz
                        dvx = vxi - vel[j, 0]
                        dvz = vzi - vel[j, DIM - 1]
                        dvy = vyi - vel[j, 1] if DIM == 3 else 0.0
                        dot = drx * dvx + dry * dvy + drz * dvz
                        dot_rr2 = dot / (r2 + eta2)
                        vdt = max(vdt, dot_rr2)
                        mj = mass[j]
                        rhoj = rho[j]
                        ar += mj * (dvx * frx + dvy * fry + dvz * frz) * (rhoi / rhoj)
                        if not fluid_i:
                            continue
                        pj = press[j]
                        prs = (pi + pj) / (rhoi * rhoj)
                        if TENSILE:
                            if KERNEL == WENDLAND:
                                wab = wendland_w(q, ak)
                            else:
                                wab = cubic_w(q, ak)
                            fab = wab * odw
                            fab *= fab
                            fab *= fab
                            tens_j = pj / (rhoj * rhoj) * (0.01 if pj > 0.0 else -0.2)
                            prs += fab * (tens_i + tens_j)
                        p_vpm = -prs * mj
                        ax += p_vpm * frx
                        ay += p_vpm * fry
                        az += p_vpm * frz
                        if VISCO == ARTIFICIAL:
                            if dot < 0.0:
                                alpha = visco if fluid_j else visco_bound
                                robar = 0.5 * (rhoi + rhoj)
                                pi_visc = (-alpha * c0 * h * dot_rr2 / robar) * mj
                                ax -= pi_visc * frx
                                ay -= pi_visc * fry
                                az -= pi_visc * frz
                        elif VISCO == LAMINAR:
                            nu = visco if fluid_j else visco_bound
                            dot3 = drx * frx + dry * fry + drz * frz
                            temp = mj * 4.0 * nu * dot3 / ((r2 + eta2) * (rhoi + rhoj))
                            ax += temp * dvx
                            ay += temp * dvy
                            az += temp * dvz
                        # Two-phase: never diffuse density across the interface (it would
                        # move water density into the air).
                        same = not TWO_PHASE or phase[j] == ki
                        if DDT == MOLTENI:
                            if not fluid_j:
                                ddt_off = True
                            elif same:
                                dot3 = drx * frx + dry * fry + drz * frz
                                ddt += mj * (rhoi / rhoj - 1.0) * dot3 / (r2 + eta2)
                        elif DDT == FOURTAKAS or DDT == FOURTAKAS_FULL:
                            if not fluid_j:
                                if DDT == FOURTAKAS:
                                    ddt_off = True
                            elif same:
                                dot3 = drx * frx + dry * fry + drz * frz
                                drho_h = rho0_i * (1.0 + ddtgz_i * drz) ** inv_gamma_i - rho0_i
                                ddt -= (mj / rhoj) * ((rhoj - rhoi) - drho_h) * dot3 / (r2 + eta2)
            if DDT != 0 and fluid_i and not ddt_off:
                ar += ddt_c0_i * ddt
            arho[i] = ar
            viscdt[i] = vdt
            ace[i, 0] = ax
            ace[i, DIM - 1] = az
            if DIM == 3:
                ace[i, 1] = ay

    return interact


def make_stepper(st):
    """The stepper object for ``st.cfg.features`` (Verlet or Symplectic)."""
    from solver.stepper import SymplecticStepper, VerletStepper

    f = st.cfg.features
    interact = kernels_for(f).interact
    forces = None
    if f.two_phase is not None:
        from solver.multiphase import TwoPhaseForces

        # The two-phase EOS and density bounds around the same (TWO_PHASE) pair kernel.
        forces = TwoPhaseForces(st, interact)
    cls = VerletStepper if f.integrator == StepAlgorithm.VERLET else SymplecticStepper
    stepper = cls(st, interact, forces=forces)
    if f.inflow is not None:
        from solver.inflow import ZoneRunner

        stepper.zones = ZoneRunner(st)
    if f.motion:
        from solver.motion import MotionRunner

        stepper.motion = MotionRunner(st)
    return stepper
