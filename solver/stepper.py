"""One time step of the solver, composed in Python from compiled kernels.

The composition is done here, at Python level, on purpose: a jitted function that calls a
captured or passed jitted function would miss Numba's disk cache in every new process
(``model-codebases.md`` section 3). Per step there are a handful of kernel launches; the pair
interaction dominates.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numba
import numpy as np

from solver.integrators import (
    dt_variable,
    eos_tait,
    scan_flags,
    symplectic_corr,
    symplectic_pre,
    verlet_update,
)
from solver.layout import (
    C_CELL_INV,
    C_ORIGIN,
    CELLS_PER_SUPPORT,
    NO_PHASE,
    NO_PHASE_CONSTANTS,
    PERSISTENT,
    SLAB_HEADER,
    pair_row_width,
)
from solver.neighbours import (
    gather,
    gather_rows,
    pair_work_by_row,
    slab_bounds,
    sort_by_cell,
)

if TYPE_CHECKING:  # the state module sits above this one in the import order
    from solver.state import State


class NoZones:
    """The zone stage of a case without inlet/outlet zones: every hook does nothing.

    ``solver.assemble`` gives a stepper this null object (or ``solver.inflow.ZoneRunner``), so
    the step composition has no ``if zones is not None`` branches.
    """

    def before_sort(self, st: State) -> None:
        """No particles to convert, spawn or remove."""

    def after_sort(self, st: State) -> None:
        """No buffer values to impose."""

    def after_update(self, st: State, dt: float) -> None:
        """No buffer particles to move."""


NO_ZONES = NoZones()


class NoMotion:
    """The motion stage of a case that moves no boundary: :meth:`move` does nothing."""

    def move(self, st: State, dt: float) -> None:
        """No moving boundary particles."""


NO_MOTION = NoMotion()


class PairWork:
    """Work arrays of the pair loop (``solver.interact``).

    ``val`` is (capacity, ``solver.layout.pair_row_width``) of the run's float type: each
    particle's neighbour data in one row (in float64 the position, then the velocity
    components, density, pressure, mass, 1/density: the pair loop multiplies by the
    reciprocal instead of dividing per pair), so a neighbour costs one or two cache lines.
    ``acc`` (2, capacity) of the float type holds each particle's density-diffusion sum and
    boundary-neighbour count, ``slabs`` the loop's slabs of rows of cells
    (``solver.neighbours.slab_bounds``). They grow with the particle arrays.
    """

    #: room for the slabs of up to 128 threads (two a thread)
    MAX_SLABS = 256

    def __init__(self, dim: int, dtype) -> None:
        self.dim = dim
        self.dtype = dtype
        self.width = pair_row_width(dim, np.dtype(dtype) == np.float32)
        self.val = np.zeros((0, self.width), dtype=dtype)
        self.acc = np.zeros((2, 0), dtype=dtype)
        self.slabs = np.zeros(self.MAX_SLABS + SLAB_HEADER + 1, dtype=np.int64)
        #: each row of cells' estimated pair work, for the slab cuts
        self.row_work = np.zeros(0)
        #: 3-D: 1 for the particles the pair loop skips (walls with no fluid in reach)
        self.quiet = np.zeros(0, dtype=np.uint8)
        #: the threads the slabs are cut for; None: those Numba runs now. A run pins it to the
        #: threads asked for, so the sums do not change when ``solver.threads.ThreadGovernor``
        #: runs the step on fewer (each colour's slabs write disjoint particles).
        self.threads: int | None = None

    def cut_slabs(self, st: State) -> None:
        """Cut the slabs for this step's cell sort and :attr:`threads` (once a sort: a
        Symplectic step's two force evaluations share them), by each row of cells'
        estimated pair work (:func:`solver.neighbours.pair_work_by_row`; ``acc`` is its
        scratch until the pair loop zeroes it)."""
        nt = self.threads or numba.get_num_threads()
        nrows = int(st.grid[1] * st.grid[2])
        if (nt > 1 or self.dim == 3) and st.n > 0:
            if self.row_work.shape[0] != nrows:
                self.row_work = np.zeros(nrows)
            _, acc, _, quiet = self.rows(st)
            # the pair loop's own work array, whole (2 x capacity >= n + 1 entries), as
            # integers of its width
            counts = acc.reshape(-1).view(np.int64 if acc.itemsize == 8 else np.int32)
            pair_work_by_row(st.n, st.work["cell_begin"], st.arrays["ptype"], st.grid,
                             CELLS_PER_SUPPORT, nt, counts, self.row_work, quiet)
        slab_bounds(st.grid, CELLS_PER_SUPPORT, nt, self.row_work, self.slabs)

    def rows(self, st: State) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(val, acc, slabs, quiet)`` with room for ``st.n_alloc`` particles (``quiet``
        in 3-D only)."""
        if self.val.shape[0] < st.n:
            self.val = np.zeros((st.n_alloc, self.width), dtype=self.dtype)
            self.acc = np.zeros((2, st.n_alloc), dtype=self.dtype)
            if self.dim == 3:
                self.quiet = np.zeros(st.n_alloc, dtype=np.uint8)
        return self.val, self.acc, self.slabs, self.quiet


class StepResult:
    """What a step reports back: its dt, newly excluded particles and divergence."""

    __slots__ = ("dt", "n_new_out", "bad")

    def __init__(self, dt: float, n_new_out: int, bad: int) -> None:
        self.dt = dt
        self.n_new_out = n_new_out
        self.bad = bad


class Stepper:
    """Shared parts: cell sort, EOS + interaction, time step."""

    #: ``run.json``'s device (``solver.cuda_stepper.CudaStepper`` names its GPU)
    device_name = "cpu"

    def sync_host(self, st: State) -> None:
        """Nothing to copy: the CPU steps ``st.arrays`` themselves (a GPU stepper copies its
        device arrays back here before a snapshot)."""

    def __init__(self, st: State, interact, pair_work: PairWork, forces=None,
                 zones=NO_ZONES, motion=None) -> None:
        self.interact = interact
        self.pair_work = pair_work
        # A feature's own EOS + interaction (two-phase: solver.multiphase), chosen by assemble.
        self.forces_override = forces
        self.persistent = [k for k in PERSISTENT if k in st.arrays]
        self.origin = st.cst[C_ORIGIN:C_ORIGIN + 3].copy()
        self.cell_inv = float(st.cst[C_CELL_INV])
        #: inlet/outlet zones (``solver.inflow.ZoneRunner``) or :data:`NO_ZONES`
        self.zones = zones
        #: prescribed motion (``solver.motion.MotionRunner``) or :data:`NO_MOTION`
        self.motion = NO_MOTION if motion is None else motion

    def sort(self, st: State) -> None:
        """Sort particles by cell, dropping excluded ones past ``st.n``.

        With zones, particles are first converted, spawned and removed, and the buffer values
        are imposed once the cells are known (``solver.inflow``).
        """
        self.zones.before_sort(st)
        w = st.work
        a = st.arrays
        n_old = st.n
        st.n = int(sort_by_cell(n_old, a["pos"], a["outflag"], st.grid, self.origin,
                                self.cell_inv, w["cell_of"], w["cell_begin"], w["order"]))
        order = w["order"]
        for key in self.persistent:
            # Gather into the scratch buffer of the same type, then swap the two: one pass
            # (and one parallel region) per array instead of a gather and a copy back.
            arr = a[key]
            tmp_key = f"tmp_{arr.dtype.str}_{arr.ndim}"
            tmp = w[tmp_key]
            if arr.ndim == 2:
                gather_rows(arr, order, tmp, n_old)
            else:
                gather(arr, order, tmp, n_old)
            a[key] = tmp
            w[tmp_key] = arr
        a["outflag"][:n_old] = 0
        self.zones.after_sort(st)
        self.pair_work.cut_slabs(st)

    def forces(self, st: State) -> None:
        """Pressure from the EOS, then the pair interaction."""
        if self.forces_override is not None:
            self.forces_override(st)
            return
        a = st.arrays
        eos_tait(st.n, a["rho"], a["press"], st.cst)
        self.interact(st.n, a["pos"], a["vel"], a["rho"], a["press"], a["mass"], a["ptype"],
                      NO_PHASE, st.work["cell_begin"], st.grid, st.cst, NO_PHASE_CONSTANTS,
                      a["ace"], a["arho"], a["viscdt"], *self.pair_work.rows(st))

    def time_step(self, st: State) -> float:
        """DualSPHysics' variable dt (or DtFixed)."""
        cfg = st.cfg
        a = st.arrays
        dt, clamped = dt_variable(st.n, a["vel"], a["ace"], a["viscdt"], a["ptype"], cfg.h,
                                  cfg.c_max, cfg.cflnumber, cfg.dtmin)
        if cfg.dt_fixed:
            return float(cfg.dt_fixed)
        st.dt_clamped += int(clamped)
        return float(dt)

    def finish(self, st: State, dt: float) -> StepResult:
        nout, bad = scan_flags(st.n, st.arrays["outflag"])
        return StepResult(dt, int(nout), int(bad))


class VerletStepper(Stepper):
    """Verlet with an Euler step every VerletSteps steps."""

    def step(self, st: State) -> StepResult:
        """Advance ``st`` by one step."""
        self.sort(st)
        self.forces(st)
        dt = self.time_step(st)
        st.verlet_counter += 1
        euler = st.verlet_counter >= st.cfg.verlet_steps
        if euler:
            st.verlet_counter = 0
        a = st.arrays
        verlet_update(st.n, euler, dt, a["pos"], a["vel"], a["rho"], a["vel_m1"], a["rho_m1"],
                      a["ace"], a["arho"], a["ptype"], st.cst, a["outflag"])
        # DualSPHysics moves boundaries before its inout step
        self.motion.move(st, dt)
        self.zones.after_update(st, dt)
        return self.finish(st, dt)


class SymplecticStepper(Stepper):
    """Symplectic predictor-corrector; dt is min(dt_pred, dt_corr) of the previous step."""

    def step(self, st: State) -> StepResult:
        """Advance ``st`` by one step."""
        self.sort(st)
        a = st.arrays
        dt = st.dt_pre
        self.forces(st)
        dt_p = self.time_step(st)
        symplectic_pre(st.n, dt, a["pos"], a["vel"], a["rho"], a["pos_pre"], a["vel_pre"],
                       a["rho_pre"], a["ace"], a["arho"], a["ptype"], st.cst, a["outflag"])
        self.forces(st)
        dt_c = self.time_step(st)
        symplectic_corr(st.n, dt, a["pos"], a["vel"], a["rho"], a["pos_pre"], a["vel_pre"],
                        a["rho_pre"], a["ace"], a["arho"], a["ptype"], st.cst, a["outflag"])
        # DualSPHysics moves boundaries before its inout step
        self.motion.move(st, dt)
        self.zones.after_update(st, dt)
        st.dt_pre = min(dt_p, dt_c)
        return self.finish(st, dt)
