"""The GPU backend: the same ``step(st)`` interface as ``solver.stepper``, on device-resident
state.

:class:`CudaStepper` keeps every particle array of a run on the device for the whole run: the
cell sort, EOS, pair interaction, time-step reductions, updates and exclusion flags are
kernels of ``solver.cuda_kernels``. Per step the host receives only a few numbers (the active
count after the sort, three maxima for dt, the exclusion count); it copies the particles back
(:meth:`CudaStepper.sync_host`) only to write a snapshot or to record excluded particles.
A state seen for the first time is uploaded from ``st.arrays``, so a run restarts from a
snapshot written by either backend (the same ``restart_*`` arrays).

Scope: the single-phase core (both kernels, the tensile correction, both integrators, both
viscosities, every density-diffusion variant, DBC, precision 32 and 64) and inlet/outlet
zones (``solver.cuda_inflow``: the particle count changes on the device, in arrays with
spare capacity, and the host learns it from one small control array per step). Features not
on the GPU yet are refused by :func:`check_features` with a message naming them, never run
on the CPU instead.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numba import cuda

from solver import cuda_inflow as ci
from solver import cuda_kernels as ck
from solver.features import FeatureError, Features, Kernel, StepAlgorithm
from solver.inflow import ensure_capacity, zone_tables
from solver.integrators import dt_variable
from solver.layout import BUFFER, PERSISTENT
from solver.stepper import StepResult
from solver.zone_terms import I_ZMODE, Z_COMPUTED

if TYPE_CHECKING:  # the state module sits above this one in the import order
    from solver.state import State

#: ``run.json``'s device name under Numba's CUDA simulator (``NUMBA_ENABLE_CUDASIM=1``)
SIMULATOR = "cuda-simulator"


class GpuError(FeatureError):
    """The GPU backend cannot run this case (no device, or a feature not on the GPU yet)."""


def check_features(f: Features) -> None:
    """Raise :class:`GpuError` naming every feature of ``f`` that is not on the GPU yet."""
    missing = []
    if f.two_phase is not None:
        missing.append("two-phase air-water (<phases> with air)")
    if f.motion:
        missing.append("prescribed boundary motion (<motion>)")
    if missing:
        raise GpuError("--gpu: not on the GPU yet: " + ", ".join(missing)
                       + "; run this case with --cpu")


def device_name() -> str:
    """The CUDA device's name, :data:`SIMULATOR`, or :class:`GpuError` without a GPU."""
    if cuda.is_available():
        from numba.core import config

        if config.ENABLE_CUDASIM:
            return SIMULATOR
        name = cuda.get_current_device().name
        return name.decode() if isinstance(name, bytes) else str(name)
    raise GpuError("--gpu: no CUDA GPU found (numba.cuda.is_available() is False); install "
                   "the GPU extra (pip install \".[gpu]\") on a machine with an NVIDIA driver, "
                   "or run with --cpu")


class _Device:
    """The device copy of one state's arrays, work arrays and constants."""

    def __init__(self, st: State) -> None:
        ncells = int(st.grid.prod())
        self.ncells = ncells
        self.arrays = {k: cuda.to_device(np.ascontiguousarray(v)) for k, v in st.arrays.items()}
        self.cst = cuda.to_device(st.cst)
        self.grid = cuda.to_device(st.grid.astype(np.int64))
        self.counts = cuda.device_array(ncells + 2, np.int64)
        self.cell_begin = cuda.device_array(ncells + 2, np.int64)
        self.levels = ck.scan_levels(ncells + 2)
        self.red = cuda.device_array(2 * ck.N_REDUCED, np.float64)
        self._per_particle(st.n_alloc)
        self.zones = _DeviceZones(st) if st.zones is not None else None

    def _per_particle(self, n: int) -> None:
        """(Re)allocate the work arrays of ``n`` particle slots."""
        self.n_alloc = n
        #: a second buffer for each array the sort permutes (swapped with the first)
        self.spare = {k: cuda.device_array_like(self.arrays[k]) for k in PERSISTENT
                      if k in self.arrays}
        self.cell_of = cuda.device_array(n, np.int64)
        self.slot = cuda.device_array(n, np.int64)
        self.order = cuda.device_array(n, np.int64)
        #: indices of the particles a zone removed in this step (zones only)
        self.removed = cuda.device_array(n if "zone" in self.arrays else 0, np.int64)

    def grow(self, n_new: int) -> None:
        """Grow every particle array to ``n_new`` slots on the device (rows kept)."""
        for key, old in self.arrays.items():
            new = cuda.device_array((n_new,) + old.shape[1:], old.dtype)
            kern = ck.gather_rows if old.ndim == 2 else ck.gather
            kern[ck.launch(old.shape[0])](0, self.order, old, new)  # n = 0: a plain copy
            self.arrays[key] = new
        self._per_particle(n_new)

    def nbytes(self) -> int:
        """Device memory held, in bytes."""
        arrs = [*self.arrays.values(), *self.spare.values(), self.cell_of, self.slot,
                self.order, self.counts, self.cell_begin, self.red, self.removed]
        arrs += [a for pair in self.levels for a in pair]
        if self.zones is not None:
            arrs += self.zones.arrays()
        return int(sum(a.nbytes for a in arrs))


class _DeviceZones:
    """The zone tables, ``zsurf`` and control array of a run with zones on the device."""

    def __init__(self, st: State) -> None:
        zf, zi = zone_tables(st.cfg.inout_zones, st.cfg.dp)
        self.nz = len(zf)
        self.zf = cuda.to_device(zf)
        self.zi = cuda.to_device(zi)
        self.computed = bool(np.any(zi[:, I_ZMODE] == Z_COMPUTED))
        self.zsurf = cuda.to_device(np.asarray(st.zones.zsurf, np.float64))
        ctl = np.zeros(ci.K_COUNTS + 4 * self.nz, np.int64)
        ctl[ci.K_COUNTS:] = np.asarray(st.zones.counts).ravel()
        self.ctl = cuda.to_device(ctl)
        #: buffer particles now (the room the next exchange may need for spawns)
        self.nbuf = int(np.count_nonzero(st.arrays["ptype"][:st.n] == BUFFER))

    def arrays(self) -> list:
        return [self.zf, self.zi, self.zsurf, self.ctl]


class CudaStepper:
    """One step of a run on the GPU (the interface of ``solver.stepper.Stepper``)."""

    def __init__(self, st: State) -> None:
        f = st.cfg.features
        check_features(f)
        self.device_name = device_name()
        self.features = f
        self.interact = ck.make_interact(int(f.dim), int(f.kernel), int(f.viscosity),
                                         int(f.density_diffusion), bool(f.tensile_correction),
                                         f.precision == 32, f.inflow is not None)
        self.verlet = f.integrator == StepAlgorithm.VERLET
        self.zoned = f.inflow is not None
        if self.zoned:
            cfg = st.cfg
            self.resize0 = max(float(cfg.inout_memory_resize[0]), 1.1)  # as solver.inflow
            self.resize = max(float(cfg.inout_memory_resize[1]), 1.1)
        self.wendland = f.kernel == Kernel.WENDLAND
        self._state: State | None = None
        self._dev: _Device | None = None

    # -------------------------------------------------------------------- host <-> device
    def _device_for(self, st: State) -> _Device:
        """The device copy of ``st`` (uploaded when the stepper first sees this state)."""
        if self._state is not st or self._dev is None or self._dev.n_alloc != st.n_alloc:
            self._dev = _Device(st)
            self._state = st
        return self._dev

    def sync_host(self, st: State) -> None:
        """Copy the device arrays of ``st`` back into ``st.arrays`` (before a snapshot)."""
        if self._state is not st or self._dev is None:
            return  # never stepped on the device: the host arrays are current
        for k, d in self._dev.arrays.items():
            d.copy_to_host(st.arrays[k])
        if self._dev.zones is not None:
            st.zones.zsurf[:] = self._dev.zones.zsurf.copy_to_host()

    def device_bytes(self) -> int:
        """Device memory held by the current state's arrays (0 before the first step)."""
        return self._dev.nbytes() if self._dev is not None else 0

    # ----------------------------------------------------------------------------- zones
    def _hist(self, a: dict) -> tuple:
        """The integrator's history arrays (velocity, density) the zones keep in step."""
        if self.verlet:
            return a["vel_m1"], a["rho_m1"]
        return a["vel_pre"], a["rho_pre"]

    def zones_before_sort(self, st: State, dv: _Device) -> None:
        """Conversions, spawns and removals (``solver.inflow.ZoneRunner.before_sort``).

        The arrays grow (on the device; the host arrays only get the new size) when the
        spawns could overflow them, with ``solver.inflow``'s growth factors. The host then
        reads the control array: spawned and removed counts, buffer count, zone counters.
        """
        zc = st.zones
        z = dv.zones
        factor = self.resize if zc.resizes else self.resize0
        if ensure_capacity(st, st.n + z.nbuf, factor):
            dv.grow(st.n_alloc)
            zc.resizes += 1
            zc.log.append(f"inout: particle arrays grown to {st.n_alloc} (t = {st.time:.6g} s)")
        a = dv.arrays
        hv, hr = self._hist(a)
        n = st.n
        ci.reset_control[1, 1](z.ctl)
        ci.zone_exchange[ck.launch(n)](n, a["pos"], a["vel"], a["rho"], a["mass"], a["ptype"],
                                       a["mk"], a["idp"], a["zone"], a["outflag"], hv, hr,
                                       z.zf, z.zi, z.zsurf, z.ctl, dv.removed)
        ctl = z.ctl.copy_to_host()
        ns = int(ctl[ci.K_SPAWNED])
        nrem = int(ctl[ci.K_REMOVED])
        z.nbuf = int(ctl[ci.K_BUFFER])
        zc.counts[:] = ctl[ci.K_COUNTS:].reshape(z.nz, 4)
        if ns:
            ci.spawn_ranks[ck.launch(ns)](n, ns, a["idp"], zc.next_id, dv.slot)
            ci.set_spawn_ids[ck.launch(ns)](n, ns, a["idp"], dv.slot)
        if nrem:
            ci.wall_correction[ck.launch(n)](n, a["pos"], a["rho"], hr, a["mass"], a["ptype"],
                                             a["zone"], z.zf, z.zi, dv.removed, nrem, dv.cst,
                                             self.wendland)
        st.n = n + ns
        zc.next_id += ns

    def zones_after_sort(self, st: State, dv: _Device) -> None:
        """Computed zsurf, imposed velocity and density (``ZoneRunner.after_sort``)."""
        a = dv.arrays
        z = dv.zones
        nb = ck.launch(st.n)
        if z.computed:
            ci.reset_zsurf[1, 1](z.zi, z.zsurf)
            ci.computed_zsurf[nb](st.n, a["pos"], a["ptype"], z.zf, z.zi, z.zsurf)
        hv, hr = self._hist(a)
        ci.zone_impose[nb](st.n, a["pos"], a["vel"], a["rho"], a["mass"], a["ptype"], a["zone"],
                           dv.cell_begin, dv.grid, dv.cst, z.zf, z.zi, z.zsurf, self.wendland,
                           hv, hr)

    def zones_after_update(self, st: State, dv: _Device, dt: float) -> None:
        """Kinematic motion of the buffer particles (``ZoneRunner.after_update``)."""
        a = dv.arrays
        _, hr = self._hist(a)
        ci.zone_move[ck.launch(st.n)](st.n, dt, a["pos"], a["vel"], a["rho"], a["ptype"],
                                      a["zone"], dv.zones.zf, hr)

    # ---------------------------------------------------------------------------- stages
    def sort(self, st: State, dv: _Device) -> None:
        """Counting sort by cell on the device; excluded particles end up past ``st.n``.

        With zones, particles are first converted, spawned and removed, and the buffer
        values are imposed once the cells are known (as ``solver.stepper.Stepper.sort``).
        """
        if self.zoned:
            self.zones_before_sort(st, dv)
        n_old = st.n
        a = dv.arrays
        nb = ck.launch(n_old)
        ck.fill_int[ck.launch(dv.ncells + 2)](dv.counts, 0)
        ck.count_cells[nb](n_old, a["pos"], a["outflag"], dv.grid, dv.cst, dv.cell_of,
                                   dv.slot, dv.counts)
        ck.exclusive_scan(dv.counts, dv.ncells + 2, dv.cell_begin, dv.levels)
        ck.scatter_order[nb](n_old, dv.cell_of, dv.slot, dv.cell_begin, dv.order)
        for key, spare in dv.spare.items():
            src = a[key]
            kern = ck.gather_rows if src.ndim == 2 else ck.gather
            kern[ck.launch(dv.n_alloc)](n_old, dv.order, src, spare)
            a[key], dv.spare[key] = spare, src
        ck.fill_int[nb](a["outflag"], 0)
        st.n = int(dv.cell_begin[dv.ncells:dv.ncells + 1].copy_to_host()[0])
        if self.zoned:
            self.zones_after_sort(st, dv)

    def forces(self, st: State, dv: _Device, base: int = 0) -> None:
        """Pressure from the EOS, the pair interaction, then the dt maxima into ``base``."""
        a = dv.arrays
        nb = ck.launch(st.n)
        ck.eos_tait[nb](st.n, a["rho"], a["press"], dv.cst)
        self.interact[nb](st.n, a["pos"], a["vel"], a["rho"], a["press"], a["mass"],
                                  a["ptype"], dv.cell_begin, dv.grid, dv.cst, a["ace"],
                                  a["arho"], a["viscdt"])
        ck.step_maxima[nb](st.n, a["vel"], a["ace"], a["viscdt"], a["ptype"], dv.red, base)

    def time_step(self, st: State, maxima: np.ndarray) -> float:
        """DualSPHysics' variable dt (or DtFixed) from the reduced maxima."""
        cfg = st.cfg
        one = np.ones(1)
        dt, clamped = dt_variable(1, np.sqrt(maxima[ck.R_VEL2]) * one.reshape(1, 1),
                                  np.sqrt(maxima[ck.R_ACE2]) * one.reshape(1, 1),
                                  maxima[ck.R_VISCDT] * one, np.ones(1, np.uint8), cfg.h,
                                  cfg.c_max, cfg.cflnumber, cfg.dtmin)
        if cfg.dt_fixed:
            return float(cfg.dt_fixed)
        st.dt_clamped += int(clamped)
        return float(dt)

    def _finish(self, st: State, dv: _Device, dt: float, red: np.ndarray) -> StepResult:
        nout = int(red[ck.R_NOUT])
        bad = int(red[ck.R_BAD]) if np.isfinite(red[ck.R_BAD]) else -1
        if nout or bad >= 0:
            self.sync_host(st)  # the run loop records excluded particles from st.arrays
        return StepResult(dt, nout, bad)

    def step(self, st: State) -> StepResult:
        """Advance ``st`` by one step on the device."""
        dv = self._device_for(st)
        self.sort(st, dv)
        a = dv.arrays
        n = st.n
        nb = ck.launch(n)
        ck.zero_reduced[1, 2 * ck.N_REDUCED](dv.red)
        if self.verlet:
            self.forces(st, dv)
            dt = self.time_step(st, dv.red.copy_to_host())
            st.verlet_counter += 1
            euler = st.verlet_counter >= st.cfg.verlet_steps
            if euler:
                st.verlet_counter = 0
            ck.verlet_update[nb](n, euler, dt, a["pos"], a["vel"], a["rho"],
                                         a["vel_m1"], a["rho_m1"], a["ace"], a["arho"],
                                         a["ptype"], dv.cst, a["outflag"])
            if self.zoned:
                self.zones_after_update(st, dv, dt)
            ck.scan_flags[nb](n, a["outflag"], dv.red)
            return self._finish(st, dv, dt, dv.red.copy_to_host())
        dt = st.dt_pre
        # predictor maxima into slots 0.., corrector maxima into N_REDUCED.. (one copy a step)
        self.forces(st, dv)
        ck.symplectic_pre[nb](n, dt, a["pos"], a["vel"], a["rho"], a["pos_pre"],
                                      a["vel_pre"], a["rho_pre"], a["ace"], a["arho"],
                                      a["ptype"], dv.cst, a["outflag"])
        self.forces(st, dv, ck.N_REDUCED)
        ck.symplectic_corr[nb](n, dt, a["pos"], a["vel"], a["rho"], a["pos_pre"],
                                       a["vel_pre"], a["rho_pre"], a["ace"], a["arho"],
                                       a["ptype"], dv.cst, a["outflag"])
        if self.zoned:
            self.zones_after_update(st, dv, dt)
        ck.scan_flags[nb](n, a["outflag"], dv.red)
        red = dv.red.copy_to_host()
        dt_p = self.time_step(st, red[:ck.N_REDUCED])
        dt_c = self.time_step(st, red[ck.N_REDUCED:])
        st.dt_pre = min(dt_p, dt_c)
        return self._finish(st, dv, dt, red)
