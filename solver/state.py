"""Particle state as a structure of arrays, allocated from the enabled terms only.

Which arrays exist is decided by ``solver.assemble.required_arrays`` (e.g. Verlet history only
with Verlet). Work arrays for the cell sort and the permutation are allocated here once, so no
step kernel allocates. 2-D cases are stored with two components (x, z).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field

import numpy as np

from solver import layout as lay
from solver.assemble import float_dtype, required_arrays
from solver.config import RunConfig
from solver.kernels import SUPPORT, cubic_w, kernel_constants
from solver.neighbours import grid_shape


def internal_axes(dim: int) -> list[int]:
    """Columns of a (n, 3) array kept internally: x, z in 2-D; x, y, z in 3-D."""
    return [0, 2] if dim == 2 else [0, 1, 2]


def build_constants(cfg: RunConfig) -> tuple[np.ndarray, np.ndarray]:
    """The float64 constant array of the kernels and the grid shape ``(ncx, ncy, ncz)``."""
    f = cfg.features
    h = cfg.h
    cst = np.zeros(lay.N_CONSTANTS, dtype=np.float64)
    ak, bk = kernel_constants(f.kernel, f.dim, h)
    cell = SUPPORT * h / lay.CELLS_PER_SUPPORT
    support = SUPPORT * h
    cst[lay.C_H] = h
    cst[lay.C_SUPPORT2] = support * support
    cst[lay.C_AK] = ak
    cst[lay.C_BK] = bk
    cst[lay.C_C0] = cfg.c0
    cst[lay.C_B] = cfg.b
    cst[lay.C_RHO0] = cfg.rhop0
    cst[lay.C_GAMMA] = cfg.gamma
    cst[lay.C_ETA2] = (0.1 * h) ** 2
    cst[lay.C_VISCO] = cfg.visco
    cst[lay.C_VISCO_BOUND] = cfg.visco * cfg.visco_bound_factor
    cst[lay.C_DDTKH] = SUPPORT * h * cfg.density_dt_value
    cst[lay.C_DDTGZ] = cfg.rhop0 * abs(cfg.gravity[2]) / cfg.b
    if f.tensile_correction:
        # 1/W(dp') with q = 2/3 (DualSPHysics' CubicCte.od_wdeltap).
        cst[lay.C_TENSILE_ODW] = 1.0 / cubic_w(2.0 / 3.0, ak)
    cst[lay.C_RHOPOUT_MIN] = cfg.rhop_out_min
    if cfg.two_phase is not None:
        # The integrators check the envelope of all phases (air scaled by its rho0);
        # solver.multiphase.flag_phase_density applies each phase's own range.
        cst[lay.C_RHOPOUT_MIN] = cfg.rhop_out_min * min(1.0, cfg.two_phase.air_rhop0
                                                        / cfg.rhop0)
    cst[lay.C_RHOPOUT_MAX] = cfg.rhop_out_max
    cst[lay.C_CELL_INV] = 1.0 / cell
    cst[lay.C_GRAV:lay.C_GRAV + 3] = cfg.gravity
    cst[lay.C_ORIGIN:lay.C_ORIGIN + 3] = cfg.domain_min
    cst[lay.C_DOMAIN_MIN:lay.C_DOMAIN_MIN + 3] = cfg.domain_min
    cst[lay.C_DOMAIN_MAX:lay.C_DOMAIN_MAX + 3] = cfg.domain_max
    axes = internal_axes(f.dim)
    dmin = np.array(cfg.domain_min)[axes]
    dmax = np.array(cfg.domain_max)[axes]
    grid = grid_shape(dmin, dmax, cell, f.dim)
    return cst, grid


@dataclass
class State:
    """All arrays and counters of a run (particles ``0..n-1`` are in the simulation)."""

    cfg: RunConfig
    n: int
    arrays: dict[str, np.ndarray]
    work: dict[str, np.ndarray]
    cst: np.ndarray
    grid: np.ndarray
    time: float = 0.0
    step: int = 0
    verlet_counter: int = 0
    dt_pre: float = 0.0
    n_out: int = 0
    dt_clamped: int = 0
    extra: dict[str, float] = field(default_factory=dict)
    #: inlet/outlet zone counters (``solver.inflow.ZoneCounters``); None without zones
    zones: object = None

    def __getattr__(self, name: str) -> np.ndarray:
        arrays = self.__dict__.get("arrays")
        if arrays is not None and name in arrays:
            return arrays[name]
        raise AttributeError(name)

    @property
    def n_alloc(self) -> int:
        """Number of particle slots."""
        return len(self.arrays["pos"])


def make_state(cfg: RunConfig, pos: np.ndarray, vel: np.ndarray, rho: np.ndarray,
               mass: np.ndarray, ptype: np.ndarray, mk: np.ndarray, idp: np.ndarray,
               phase: np.ndarray | None = None) -> State:
    """Allocate the state for ``cfg.features`` and fill it from (n, 3) particle data.

    ``phase`` (0 water, 1 air) is required by, and only stored for, a two-phase run.
    """
    f = cfg.features
    n = len(pos)
    fdt = float_dtype(f)
    axes = internal_axes(f.dim)
    arrays: dict[str, np.ndarray] = {}
    for name, (shape_kind, dtype_kind) in required_arrays(f).items():
        dtype = {"pos": np.float64, "float": fdt}.get(dtype_kind, dtype_kind)
        shape = (n, f.dim) if shape_kind == "vec" else (n,)
        arrays[name] = np.zeros(shape, dtype=dtype)
    arrays["pos"][:] = np.asarray(pos, dtype=np.float64)[:, axes]
    arrays["vel"][:] = np.asarray(vel)[:, axes]
    arrays["rho"][:] = rho
    arrays["mass"][:] = mass
    arrays["ptype"][:] = ptype
    arrays["mk"][:] = mk
    arrays["idp"][:] = idp
    if "phase" in arrays:
        if phase is None:
            raise ValueError("a two-phase run needs the particles' phase array")
        arrays["phase"][:] = phase
    if "vel_m1" in arrays:
        arrays["vel_m1"][:] = arrays["vel"]
        arrays["rho_m1"][:] = arrays["rho"]
    cst, grid = build_constants(cfg)
    ncells = int(grid.prod())
    # 32-bit cell ids and particle indices while they fit: for the 1 M-particle 2-D dam break
    # the cell table alone (its tank in 4.6 M cells of h) held 36 bytes per particle in 64 bits.
    idx = np.int32 if max(ncells + 2, 2 * n) < 2**31 else np.int64
    work = {
        "cell_of": np.zeros(n, dtype=idx),
        "cell_begin": np.zeros(ncells + 2, dtype=idx),
        "order": np.zeros(n, dtype=idx),
    }
    # One scratch buffer per (shape, dtype) for the in-place permutation.
    for arr in arrays.values():
        key = f"tmp_{arr.dtype.str}_{arr.ndim}"
        if key not in work:
            work[key] = np.zeros_like(arr)
    st = State(cfg=cfg, n=n, arrays=arrays, work=work, cst=cst, grid=grid)
    st.dt_pre = cfg.dtini
    return st



def scratch_copy(st: State, k: int = 256) -> State:
    """A small independent copy of ``st`` (first ``k`` particles), with the same array types.

    Stepping it compiles (or loads from the disk cache) every kernel the run needs, without
    the memory of a full copy.
    """
    k = max(1, min(k, st.n))
    arrays = {name: a[:k].copy() for name, a in st.arrays.items()}
    work = {}
    for name, a in st.work.items():
        work[name] = a.copy() if name == "cell_begin" else a[:k].copy()
    return State(cfg=st.cfg, n=k, arrays=arrays, work=work, cst=st.cst.copy(),
                 grid=st.grid.copy(), dt_pre=st.dt_pre, zones=copy.deepcopy(st.zones))
