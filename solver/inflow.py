"""Inlet/outlet buffer zones (Tafuni et al. 2018, as in DualSPHysics 5.4 ``JSphInOut``).

A zone is a plane (``origin``, unit inward ``direction`` into the domain) with a buffer of
``layers`` rows of particles behind it (``ptype`` 3, ``zone`` = its index), width
``w = layers dp`` (``shared/reference/dualsphysics.md`` section 3, "Inlet/outlet buffers").
With ``d = (r - origin) . direction`` the signed distance to the plane, every step:

1. :func:`zone_exchange` (before the cell sort): a buffer particle with ``d >= 0`` has moved
   into the domain and becomes ordinary fluid; a new buffer particle is spawned at
   ``r - w direction`` (refilling 0 always, refilling 1 only below ``zsurf``). A buffer
   particle with ``d < -w`` (it left through the back of an outlet) or above ``zsurf`` when
   ``<remove value="true">`` is removed. Ordinary fluid entering a buffer (``-w <= d < 0`` and
   within the zone's extent) is converted into buffer particles (``inputtreatment`` 1),
   removed (2) or left alone (0). :func:`wall_correction` then takes away the
   kernel-weighted density ``m_j W_wj rho_w / rho_j`` of each removed particle from the walls
   around the zone, which the dynamic boundary condition would otherwise keep for good (a
   runaway wall at the back of an outlet).
2. :func:`zone_impose` (after the sort, before the forces): the buffer particles' velocity and
   density are imposed: fixed speed ``v direction``, or the value extrapolated from the fluid
   (zeroth order: the Shepard average ``sum_j f_j W_gj V_j / sum_j W_gj V_j`` over ordinary
   fluid ``j`` around the ghost node ``r_g = r - 2 d direction``, the buffer particle mirrored
   across the plane; DualSPHysics' ``determlimit`` fallback, JSphCpu_InOut.cpp), of which
   the velocity keeps its component along the direction, the one buffer particles move with;
   density
   ``rho0``, hydrostatic ``rho0 max(1, (1 + rho0 |g| (zsurf - z) / B)^(1/gamma))`` (inverse Tait
   EOS, JSphInOut) or extrapolated. A computed ``zsurf`` (``imposezsurf`` mode 2) is the highest
   fluid particle within one buffer width in front of the plane.
3. :func:`zone_move` (after the integrator): buffer particles move kinematically with their
   velocity projected on the zone direction, ``r += dt (v . n) n``; the density rate the
   integrator applied to them (they are integrated like boundaries) is discarded.

Boundary particles inside a zone's slab (``-w - 2h <= d < 0``, within 2h of its extent) are
part of the zone: their ``zone`` entry holds its index (:func:`mark_zone_walls`) and their
density is imposed by :func:`zone_impose` instead of integrated: the hydrostatic density at
their height below the zone's ``zsurf`` for a water zone (``rho0`` above it, or when ``zsurf``
is unknown; never below ``rho0``), ``rho0`` for an air zone. Integrated, a wall under or
behind a buffer sees the kinematic buffer particles file past without the feedback moving
fluid gives (a compressed wall pushes fluid away); DBC's clamp at ``rho0`` then ratchets its
density up by the passing rows' kernel-sum ripple until it leaves RhopOut (measured: an air
inlet's lid in 1.4 s, the wall behind an outlet in 0.05 s).

Buffer particles act as fluid neighbours in the pair interaction (``solver.assemble``,
``INFLOW``); they are not integrated like fluid. Particle arrays keep spare capacity and grow
rarely (:func:`ensure_capacity`, ``<memoryresize size0 size>``); new particles take ids from a
counter saved in every snapshot so that a restart never repeats an id. Per zone the run keeps
``entered`` (buffer -> fluid), ``left`` (fluid -> buffer or removed by ``inputtreatment``),
``created`` (buffer particles spawned) and ``removed`` (every particle the zone deleted:
buffer particles and fluid it took in), and the current buffer count, so that
``buffer = initial + created + left - entered - removed`` and all particles = initial +
created - removed - excluded.

Two-phase runs (``solver.multiphase``): a zone's buffer has one phase (``ZoneSpec.phase``, air
when its mkfluid is an air phase); spawned particles keep it, fluid of the other phase is
removed when it enters the buffer, extrapolated values average fluid of the zone's phase, and
a computed ``zsurf`` is the water's. Water does not interact with an air zone's buffer
particles (``solver.assemble``): that buffer stands for the open atmosphere, which gives way
to water, whereas kinematic buffer particles would stop and compress a jet like a wall.

A zone with a fixed velocity of 0 is a still reservoir: its buffer never moves, so it creates
nothing, and with inputtreatment 2 it removes what flows into it (the two-phase dam break's
open top, which keeps the air at the reservoir's pressure).
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit, prange

import solver.jitcache  # noqa: F401  (solver kernels' cache key; before any @njit)
from solver.cpu_terms import (
    cubic_w,
    exchange_action,
    ghost_node,
    hydrostatic_zone_density,
    impose_buffer,
    in_zone_extent,
    move_buffer,
    near_zone,
    spawn_buffer,
    wendland_w,
    zone_distance,
)
from solver.layout import (
    BUFFER,
    C_AK,
    C_B,
    C_CELL_INV,
    C_GAMMA,
    C_GRAV,
    C_H,
    C_ORIGIN,
    C_RHO0,
    C_SUPPORT2,
    CELLS_PER_SUPPORT,
    NO_PHASE,
    NO_PHASE_CONSTANTS,
    OUT_ZONE,
    P_RHO0,
)

# The zone tables' columns and codes (shared with the GPU kernels); some only re-exported, under
# the names callers and tests use (solver.inflow.T_REMOVE, ...).
from solver.zone_terms import (  # noqa: F401
    A_ENTER,
    A_ENTER_SPAWN,
    A_LEAVE,
    A_LEAVE_REMOVE,
    A_NONE,
    A_REMOVE,
    COUNTER_NAMES,
    CREATED,
    ENTERED,
    F_DIR,
    F_DP,
    F_E1,
    F_E1LEN2,
    F_E2,
    F_E2LEN2,
    F_ORIGIN,
    F_VEL,
    F_WIDTH,
    I_PHASE,
    I_RMODE,
    I_VMODE,
    I_ZMODE,
    LEFT,
    NF,
    NI,
    NO_ZONE,
    R_EXTRAPOLATED,
    R_FIXED,
    R_HYDROSTATIC,
    REMOVED,
    T_CONVERT,
    T_NONE,
    T_REMOVE,
    V_EXTRAPOLATED,
    V_FIXED,
    Z_COMPUTED,
    Z_FIXED,
    Z_NONE,
)


@dataclass(frozen=True)
class ZoneSpec:
    """One zone in solver terms (built by ``solver.config`` from ``xmlcase.inout``).

    Vectors have the internal components (x, z in 2-D). ``zsurf`` is NaN when unknown.
    """

    index: int
    mk: int
    layers: int
    width: float
    origin: tuple[float, ...]
    edges: tuple[tuple[float, ...], ...]
    direction: tuple[float, ...]
    velocity_mode: int
    velocity: float
    rhop_mode: int
    zsurf_mode: int
    zsurf: float
    remove_above_zsurf: bool
    refilling: int
    input_treatment: int
    #: phase of the zone's buffer particles (two-phase runs: 0 water, 1 air)
    phase: int = 0


@dataclass
class ZoneCounters:
    """Mutable per-run zone state (kept on ``State.zones``, saved in snapshots)."""

    next_id: int
    counts: np.ndarray  # (nzones, 4) int64: COUNTER_NAMES
    zsurf: np.ndarray  # (nzones,) float64, current zsurf (NaN: unknown)
    resizes: int = 0
    log: list[str] = field(default_factory=list)


def zone_tables(zones: tuple[ZoneSpec, ...], dp: float) -> tuple[np.ndarray, np.ndarray]:
    """Pack the zones into the float and integer tables the kernels read."""
    zf = np.zeros((len(zones), NF))
    zi = np.zeros((len(zones), NI), dtype=np.int64)
    for k, z in enumerate(zones):
        dim = len(z.direction)
        zf[k, F_ORIGIN:F_ORIGIN + dim] = z.origin
        zf[k, F_DIR:F_DIR + dim] = z.direction
        zf[k, F_E1:F_E1 + dim] = z.edges[0]
        zf[k, F_E1LEN2] = float(np.dot(z.edges[0], z.edges[0]))
        if len(z.edges) > 1:
            zf[k, F_E2:F_E2 + dim] = z.edges[1]
            zf[k, F_E2LEN2] = float(np.dot(z.edges[1], z.edges[1]))
        zf[k, F_WIDTH] = z.width
        zf[k, F_VEL] = z.velocity
        zf[k, F_DP] = dp
        zi[k] = (z.velocity_mode, z.rhop_mode, z.zsurf_mode, int(z.remove_above_zsurf),
                 z.refilling, z.input_treatment, len(z.edges), z.phase)
    return zf, zi


@njit(inline="always", cache=True)
def _w_at(x, y, z, pos, j, dim, support2, h, ak, wendland):
    """Kernel value ``W(|r - r_j|)`` at the point ``r = (x, y, z)`` (``y`` unused in 2-D), 0
    outside the support."""
    drx = x - pos[j, 0]
    drz = z - pos[j, dim - 1]
    dry = y - pos[j, 1] if dim == 3 else 0.0
    r2 = drx * drx + dry * dry + drz * drz
    if r2 >= support2:
        return 0.0
    q = math.sqrt(r2) / h
    return wendland_w(q, ak) if wendland else cubic_w(q, ak)


@njit(parallel=True, cache=True)
def zone_exchange(n, pos, vel, rho, mass, ptype, mk, idp, zone, phase, outflag, hist_v,
                  hist_r, zf, zi, zsurf, counts, next_id, action):
    """Convert, spawn and remove particles of the zones (step 1 of the module docstring).

    New buffer particles are written at ``n, n+1, ...``; the caller guarantees room for one per
    buffer particle. ``hist_v``/``hist_r`` are the integrator's history arrays (Verlet
    ``vel_m1``/``rho_m1``), copied for a spawned particle. ``phase`` is empty in a single-phase
    run; in a two-phase run a spawned particle keeps its parent's phase and fluid of the other
    phase than a zone's is removed, never converted, when it enters that zone's buffer.
    Spawned particles take the ids ``next_id, next_id + 1, ...`` in the order of their
    parents' ids. ``action`` (uint16, >= n entries) is work space for each particle's action
    (``st.work["zone_action"]``). Returns ``(new n, next id)``.
    """
    two_phase = phase.shape[0] > 0
    # Each particle's action first, in parallel (it reads only the particle and the zone
    # tables), then the few that act in particle order: the spawns' slots and the counters are
    # sequential. Measured 2026-12-21 on the UQ chute at dp 0.005 (13,815 particles, 2 zones,
    # 2 threads): the exchange took 365 us a step in one serial loop, 30 % of the sort stage.
    for i in prange(n):
        if outflag[i] != 0:
            action[i] = 0
            continue
        act, k = exchange_action(pos, i, ptype[i], zone[i], zf, zi, zsurf,
                                 phase[i] if two_phase else 0, two_phase)
        action[i] = 0 if act == A_NONE else act * 256 + k  # zone indices are below 255
    m = n
    for i in range(n):
        if action[i] == 0:
            continue
        act = action[i] // 256
        k = action[i] - act * 256
        if act == A_REMOVE or act == A_LEAVE_REMOVE:
            outflag[i] = OUT_ZONE
            counts[k, REMOVED] += 1
        if act == A_LEAVE or act == A_LEAVE_REMOVE:
            counts[k, LEFT] += 1
        if act == A_LEAVE:
            ptype[i] = BUFFER
            zone[i] = k
        if act == A_ENTER or act == A_ENTER_SPAWN:
            ptype[i] = 1
            zone[i] = NO_ZONE
            counts[k, ENTERED] += 1
        if act == A_ENTER_SPAWN:
            spawn_buffer(i, m, k, pos, vel, rho, mass, ptype, mk, idp, zone, outflag, hist_v,
                         hist_r, zf)
            if two_phase:
                phase[m] = phase[i]
            counts[k, CREATED] += 1
            m += 1
    # New ids in the order of the parents' ids, not of the array (which differs between the
    # CPU's stable and the GPU's unstable cell sort), so both backends number alike.
    rank = np.argsort(idp[n:m])
    for r in range(m - n):
        idp[n + rank[r]] = next_id + r
    return m, next_id + (m - n)


@njit(cache=True)
def computed_zsurf(n, pos, ptype, phase, zf, zi, h, zsurf):
    """``zsurf`` of zones in mode 2: the highest fluid (water, in a two-phase run) particle at
    most one buffer width in front of the plane (in extent), as gencase's initial value
    (xmlcase.buffers); ``-inf`` when no fluid is there (the buffer empties)."""
    dim = pos.shape[1]
    nz = zf.shape[0]
    two_phase = phase.shape[0] > 0
    for k in range(nz):
        if zi[k, I_ZMODE] != Z_COMPUTED:
            continue
        zmax = -math.inf
        for i in range(n):
            if ptype[i] != 1 or (two_phase and phase[i] != 0):
                continue
            d = zone_distance(pos, i, zf, k)
            if d >= 0.0 and d <= zf[k, F_WIDTH] and in_zone_extent(pos, i, zf, zi, k):
                zmax = max(zmax, pos[i, dim - 1])
        zsurf[k] = zmax


@njit(parallel=True, cache=True)
def zone_impose(n, pos, vel, rho, mass, ptype, zone, phase, cell_begin, grid, cst, pcst, zf,
                zi, zsurf, wendland, hist_v, hist_r):
    """Impose velocity and density on the buffer particles (step 2 of the module docstring).

    Needs the cell list of the current positions (``cell_begin`` of ``solver.neighbours``).
    ``wendland`` selects the kernel of the Shepard average (the case kernel). In a two-phase
    run (``phase`` not empty, ``pcst`` of ``solver.multiphase``) the extrapolation averages
    fluid of the zone's own phase only, and an air zone imposes the air's ``rho0`` in modes 0
    and 1 (the air's own weight changes its pressure by ``rho0_air g`` = 12 Pa per metre,
    1e-4 of an atmosphere: negligible next to the water's).
    """
    dim = pos.shape[1]
    two_phase = phase.shape[0] > 0
    h = cst[C_H]
    ak = cst[C_AK]
    support2 = cst[C_SUPPORT2]
    rho0 = cst[C_RHO0]
    b = cst[C_B]
    inv_gamma = 1.0 / cst[C_GAMMA]
    gabs = abs(cst[C_GRAV + 2])
    cell_inv = cst[C_CELL_INV]
    ox = cst[C_ORIGIN]
    oy = cst[C_ORIGIN + 1]
    oz = cst[C_ORIGIN + 2]
    ncx = grid[0]
    ncy = grid[1]
    ncz = grid[2]
    nc = CELLS_PER_SUPPORT
    for i in prange(n):
        if ptype[i] == 0 and zone[i] != NO_ZONE:
            # A wall in the zone's slab: density imposed, never below rho0 (module docstring).
            k = zone[i]
            rw = rho0
            if zi[k, I_PHASE] == 0:
                rw = hydrostatic_zone_density(rho0, gabs, b, inv_gamma, zsurf[k],
                                              pos[i, dim - 1])
            rho[i] = rw
            hist_r[i] = rw
            continue
        if ptype[i] != BUFFER:
            continue
        k = zone[i]
        kz = zi[k, I_PHASE]
        sw = 0.0
        sr = 0.0
        sv0 = 0.0
        sv1 = 0.0
        sv2 = 0.0
        if zi[k, I_VMODE] == V_EXTRAPOLATED or zi[k, I_RMODE] == R_EXTRAPOLATED:
            gx, gy, gz = ghost_node(pos, i, zf, k)
            cx = min(max(int((gx - ox) * cell_inv), 0), ncx - 1)
            cz = min(max(int((gz - oz) * cell_inv), 0), ncz - 1)
            cy = min(max(int((gy - oy) * cell_inv), 0), ncy - 1) if dim == 3 else 0
            x0 = max(cx - nc, 0)
            x1 = min(cx + nc, ncx - 1)
            for zz in range(max(cz - nc, 0), min(cz + nc + 1, ncz)):
                for yy in range(max(cy - nc, 0), min(cy + nc + 1, ncy)):
                    row = (zz * ncy + yy) * ncx
                    for j in range(cell_begin[row + x0], cell_begin[row + x1 + 1]):
                        if ptype[j] != 1 or (two_phase and phase[j] != kz):
                            continue
                        wv = _w_at(gx, gy, gz, pos, j, dim, support2, h, ak, wendland)
                        if wv == 0.0:
                            continue
                        wv *= mass[j] / rho[j]
                        sw += wv
                        sr += wv * rho[j]
                        sv0 += wv * vel[j, 0]
                        sv1 += wv * vel[j, 1]
                        if dim == 3:
                            sv2 += wv * vel[j, 2]
        rho_hydro = hydrostatic_zone_density(rho0, gabs, b, inv_gamma, zsurf[k],
                                             pos[i, dim - 1])
        impose_buffer(i, k, vel, rho, zf, zi, sw, sr, sv0, sv1, sv2, rho_hydro, rho0,
                      pcst[P_RHO0 + kz], two_phase and kz != 0, hist_v, hist_r)


@njit(cache=True)
def wall_correction(n, pos, rho, hist_r, mass, outflag, walls, cst, wendland):
    """Take the density of particles removed by a zone out of the walls around it.

    With the dynamic boundary condition a static wall particle ``w`` integrates
    ``d rho_w / dt = sum_j m_j (v_wj . grad_w W_wj) rho_w / rho_j`` over its fluid and buffer
    neighbours (Crespo et al. 2007), i.e. ``rho_w = rho_w sum_j m_j W_wj / rho_j + const``.
    A particle moving past a wall adds and then takes away the same amount; one removed inside
    the support (at the back of an outlet, above ``zsurf``, or fluid removed by
    ``inputtreatment`` 2) would leave its ``m_j W_wj rho_w / rho_j`` behind for good, so a wall
    there compresses without bound. This subtracts it at the moment of removal (walls never
    fall below rho0, DualSPHysics' DBC clamp). Buffer particles turning fluid, fluid turning
    buffer and spawned buffer particles need nothing: walls count buffer particles as fluid
    (``solver.assemble``, ``INFLOW``), and spawns happen a buffer width behind the plane, out
    of reach of the fluid. ``walls`` lists the boundary particles within 2h of a zone's buffer.
    """
    dim = pos.shape[1]
    h = cst[C_H]
    ak = cst[C_AK]
    support2 = cst[C_SUPPORT2]
    rho0 = cst[C_RHO0]
    for i in range(n):
        # Only zone_exchange sets OUT_ZONE, and the sort clears every flag: these are the
        # particles removed by this step's exchange.
        if outflag[i] != OUT_ZONE:
            continue
        xi = pos[i, 0]
        zi_ = pos[i, dim - 1]
        yi = pos[i, 1] if dim == 3 else 0.0
        for w in walls:
            wk = _w_at(xi, yi, zi_, pos, w, dim, support2, h, ak, wendland)
            if wk == 0.0:
                continue
            dr = mass[i] * wk / rho[i]
            rho[w] = max(rho[w] * (1.0 - dr), rho0)
            hist_r[w] = max(hist_r[w] * (1.0 - dr), rho0)


@njit(cache=True)
def zone_walls(n, pos, ptype, zone, zf, zi, reach):
    """Mask of the boundary particles within ``reach`` of a zone's buffer region, outside
    every zone's slab (those have their density imposed): the walls of
    :func:`wall_correction` (``solver.zone_terms.near_zone``)."""
    mask = np.zeros(n, dtype=np.bool_)
    for i in range(n):
        if ptype[i] != 0 or zone[i] != NO_ZONE:
            continue
        for k in range(zf.shape[0]):
            if near_zone(pos, i, zf, zi, k, reach):
                mask[i] = True
                break
    return mask


@njit(parallel=True, cache=True)
def zone_move(n, dt, pos, vel, rho, ptype, zone, zf, rho_keep):
    """Move buffer particles with their velocity projected on the zone direction,
    ``r += dt (v . n) n``, and restore their imposed density ``rho_keep`` (step 3), as well as
    that of the walls in a zone's slab."""
    for i in prange(n):
        move_buffer(i, dt, pos, vel, rho, ptype, zone, zf, rho_keep)


def ensure_capacity(st, need: int, factor: float) -> bool:
    """Grow every particle and work array of ``st`` to hold ``need`` particles.

    The new capacity is at least ``factor`` times the old one, so growth is rare
    (DualSPHysics' ``memoryresize``). Returns whether arrays were reallocated.
    """
    if need <= st.n_alloc:
        return False
    new = max(int(need), int(math.ceil(st.n_alloc * factor)))
    n = st.n
    for name, arr in st.arrays.items():
        grown = np.zeros((new,) + arr.shape[1:], dtype=arr.dtype)
        grown[:n] = arr[:n]
        st.arrays[name] = grown
    for name, arr in st.work.items():
        if name == "cell_begin":
            continue
        st.work[name] = np.zeros((new,) + arr.shape[1:], dtype=arr.dtype)
    return True


class ZoneRunner:
    """The per-step zone operations of one run (held by the stepper)."""

    def __init__(self, st) -> None:
        cfg = st.cfg
        self.zones = cfg.inout_zones
        self.zf, self.zi = zone_tables(self.zones, cfg.dp)
        self.resize0 = max(float(cfg.inout_memory_resize[0]), 1.1)
        self.resize = max(float(cfg.inout_memory_resize[1]), 1.1)
        self.wendland = cfg.features.kernel.name == "WENDLAND"
        self.verlet = "vel_m1" in st.arrays
        self.pcst = NO_PHASE_CONSTANTS
        if cfg.two_phase is not None:
            from solver.multiphase import phase_constants

            self.pcst = phase_constants(cfg)

    @staticmethod
    def _phase(st) -> np.ndarray:
        """The phase array (looked up each time: arrays may have grown), empty if none."""
        return st.arrays.get("phase", NO_PHASE)

    def _hist(self, st):
        a = st.arrays
        if self.verlet:
            return a["vel_m1"], a["rho_m1"]
        return a["vel_pre"], a["rho_pre"]

    def _zone_walls(self, st, n: int) -> np.ndarray:
        """Indices of boundary particles within 2h of a zone's buffer region."""
        a = st.arrays
        return np.flatnonzero(zone_walls(n, a["pos"], a["ptype"], a["zone"], self.zf, self.zi,
                                         2.0 * st.cfg.h))

    def before_sort(self, st) -> None:
        """Step 1: conversions, spawns and removals (before the cell sort)."""
        zc = st.zones
        nbuf = int(np.count_nonzero(st.arrays["ptype"][:st.n] == BUFFER))
        factor = self.resize if zc.resizes else self.resize0
        if ensure_capacity(st, st.n + nbuf, factor):
            zc.resizes += 1
            zc.log.append(f"inout: particle arrays grown to {st.n_alloc} (t = {st.time:.6g} s)")
        a = st.arrays
        hv, hr = self._hist(st)
        n_old = st.n
        removed = int(zc.counts[:, REMOVED].sum())
        m, nid = zone_exchange(st.n, a["pos"], a["vel"], a["rho"], a["mass"], a["ptype"],
                               a["mk"], a["idp"], a["zone"], self._phase(st), a["outflag"], hv,
                               hr, self.zf, self.zi, zc.zsurf, zc.counts, zc.next_id,
                               st.work["zone_action"])
        if int(zc.counts[:, REMOVED].sum()) != removed:  # most steps remove nothing
            wall_correction(n_old, a["pos"], a["rho"], hr, a["mass"], a["outflag"],
                            self._zone_walls(st, n_old), st.cst, self.wendland)
        st.n = int(m)
        zc.next_id = int(nid)

    def after_sort(self, st) -> None:
        """Step 2: computed zsurf, imposed velocity and density (needs the cell list)."""
        a = st.arrays
        zc = st.zones
        ph = self._phase(st)
        computed_zsurf(st.n, a["pos"], a["ptype"], ph, self.zf, self.zi, st.cfg.h, zc.zsurf)
        hv, hr = self._hist(st)
        zone_impose(st.n, a["pos"], a["vel"], a["rho"], a["mass"], a["ptype"], a["zone"], ph,
                    st.work["cell_begin"], st.grid, st.cst, self.pcst, self.zf, self.zi,
                    zc.zsurf, self.wendland, hv, hr)

    def after_update(self, st, dt: float) -> None:
        """Step 3: kinematic motion of the buffer particles."""
        a = st.arrays
        _, hr = self._hist(st)
        zone_move(st.n, dt, a["pos"], a["vel"], a["rho"], a["ptype"], a["zone"], self.zf, hr)


def mark_zone_walls(pos: np.ndarray, ptype: np.ndarray, zone: np.ndarray,
                    zones: tuple[ZoneSpec, ...], h: float) -> int:
    """Set ``zone`` of the boundary particles in each zone's slab (``-w - 2h <= d < 0``, within
    2h of the extent) to the zone index (module docstring); returns how many were marked."""
    support = 2.0 * h
    walls = ptype == 0
    zone[walls] = NO_ZONE
    for z in zones:
        d = (pos - np.asarray(z.origin)) @ np.asarray(z.direction)
        ok = walls & (d < 0.0) & (d >= -z.width - support) & (zone == NO_ZONE)
        for e in z.edges:
            ev = np.asarray(e)
            length = float(np.linalg.norm(ev))
            t = (pos - np.asarray(z.origin)) @ (ev / length)
            ok &= (t >= -support) & (t <= length + support)
        zone[ok] = z.index
    return int(np.count_nonzero(walls & (zone != NO_ZONE)))


def attach(st, zone: np.ndarray | None, restart: dict | None = None) -> None:
    """Give a freshly made state its ``zone`` array, counters and spare capacity.

    ``zone`` is the particle set's (or snapshot's) zone array; ``restart`` the snapshot's
    restart arrays (counters and next id), ``None`` at t = 0.
    """
    cfg = st.cfg
    zones = cfg.inout_zones
    n = st.n
    ptype = st.arrays["ptype"][:n]
    zarr = np.full(n, NO_ZONE, dtype=np.uint8) if zone is None else np.asarray(zone, np.uint8)
    if len(zarr) != n:
        raise ValueError(f"zone array has {len(zarr)} entries for {n} particles")
    bad = (ptype == BUFFER) & (zarr >= len(zones))
    if bad.any():
        raise ValueError(f"{int(bad.sum())} buffer particles have no valid zone index")
    st.arrays["zone"][:n] = zarr
    mark_zone_walls(st.arrays["pos"][:n], ptype, st.arrays["zone"][:n], zones, cfg.h)
    next_id = int(st.arrays["idp"][:n].max()) + 1 if n else 0
    counts = np.zeros((len(zones), 4), dtype=np.int64)
    zsurf = np.array([z.zsurf for z in zones], dtype=np.float64)
    if restart is not None and "inout_counts" in restart:
        counts[:] = restart["inout_counts"]
        zsurf[:] = restart["inout_zsurf"]
        next_id = max(next_id, int(np.ravel(restart["inout_next_id"])[0]))
    st.zones = ZoneCounters(next_id=next_id, counts=counts, zsurf=zsurf)
    # the exchange's per-particle actions (grown with the other work arrays)
    st.work["zone_action"] = np.zeros(st.n_alloc, dtype=np.uint16)
    nbuf = int(np.count_nonzero(ptype == BUFFER))
    ensure_capacity(st, n + int(math.ceil(max(cfg.inout_memory_resize[0], 1.0) * nbuf)) + 16,
                    1.0)


def restart_arrays(st) -> dict[str, np.ndarray]:
    """Zone arrays a snapshot needs for an exact restart."""
    zc = st.zones
    return {"zone": st.arrays["zone"][:st.n].copy(), "inout_counts": zc.counts.copy(),
            "inout_zsurf": zc.zsurf.copy(),
            "inout_next_id": np.array(zc.next_id, dtype=np.int64)}


def balance(st) -> list[dict[str, int | float]]:
    """Per-zone mass balance: counters plus the current buffer count."""
    zc = st.zones
    n = st.n
    zarr = st.arrays["zone"][:n]
    is_buf = st.arrays["ptype"][:n] == BUFFER
    out = []
    for k in range(len(zc.counts)):
        row: dict[str, int | float] = {"zone": k}
        row.update({name: int(zc.counts[k, c]) for c, name in enumerate(COUNTER_NAMES)})
        row["buffer"] = int(np.count_nonzero(is_buf & (zarr == k)))
        row["zsurf"] = float(zc.zsurf[k])
        out.append(row)
    return out


def csv_header(nzones: int) -> list[str]:
    """Run.csv columns added by the zones."""
    cols = ["fluid"]
    for k in range(nzones):
        cols += [f"zone{k}_in", f"zone{k}_out", f"zone{k}_buffer"]
    return cols


def csv_values(st) -> list[int]:
    """Run.csv values matching :func:`csv_header`."""
    fluid = int(np.count_nonzero(st.arrays["ptype"][:st.n] == 1))
    vals = [fluid]
    for row in balance(st):
        vals += [row["entered"], row["left"], row["buffer"]]
    return vals


class ZoneReport:
    """What the run loop (``solver.run``) writes about the zones: Run.csv columns, Part lines,
    snapshot arrays and metadata, the run summary and the zones' log messages.

    ``solver.run.NoZoneReport`` is its null counterpart for a case without zones, so the run
    loop asks one object and never checks whether zones exist.
    """

    def csv_header(self, st) -> list[str]:
        """Run.csv columns added by the zones."""
        return csv_header(len(st.zones.counts))

    def csv_values(self, st) -> list[int]:
        """Run.csv values of :meth:`csv_header`."""
        return csv_values(st)

    def part_suffix(self, st) -> str:
        """Part line suffix: fluid count and per-zone in/out/buffer counts."""
        vals = csv_values(st)
        zones = "  ".join(f"z{k}:+{vals[1 + 3 * k]}/-{vals[2 + 3 * k]}/{vals[3 + 3 * k]}"
                          for k in range((len(vals) - 1) // 3))
        return f"  fluid={vals[0]}  {zones}"

    def restart_arrays(self, st) -> dict[str, np.ndarray]:
        """Zone arrays a snapshot needs for an exact restart."""
        return restart_arrays(st)

    def snapshot_meta(self, st) -> dict:
        """Snapshot metadata: the zones' balance."""
        return {"inout": balance(st)}

    def fluid_change(self, st) -> int:
        """Fluid particles the zones brought in minus those they took out."""
        counts = st.zones.counts
        return int(counts[:, ENTERED].sum() - counts[:, LEFT].sum())

    def drain_log(self, st) -> list[str]:
        """The zones' log messages since the last call (then forgotten)."""
        msgs = list(st.zones.log)
        st.zones.log.clear()
        return msgs

    def run_summary(self, st, sync_host) -> dict:
        """``run.json``'s ``inout`` entry; ``sync_host()`` first brings a GPU run's counts back."""
        sync_host()
        return {"inout": {"zones": balance(st), "next_id": st.zones.next_id,
                          "fluid": int(np.count_nonzero(st.ptype[:st.n] == 1)),
                          "array_resizes": st.zones.resizes}}


def copy_counters(zc: ZoneCounters | None) -> ZoneCounters | None:
    """An independent copy (for the stepper's compile run on a scratch state)."""
    return copy.deepcopy(zc)


def slab_discharge(snap, x0: float, half_width: float) -> tuple[float, float]:
    """Unit discharge and depth of a 2-D snapshot at the vertical section ``x = x0``.

    ``q = sum_j u_j m_j / rho_j / (2 half_width)`` over ordinary fluid with
    ``|x_j - x0| < half_width`` (the volume flux through a thin slab, per metre of width); the
    depth is the highest of those particles plus ``dp/2`` above the lowest minus ``dp/2``.
    In a two-phase snapshot only the water counts.
    """
    sel = (snap.ptype == 1) & (np.abs(snap.pos[:, 0] - x0) < half_width)
    if getattr(snap, "phase", None) is not None:
        sel &= snap.phase == 0
    if not sel.any():
        return 0.0, 0.0
    q = float(np.sum(snap.vel[sel, 0] * snap.mass[sel] / snap.rho[sel])) / (2.0 * half_width)
    z = snap.pos[sel, 2]
    dp = float(snap.meta.get("dp", 0.0))
    return q, float(z.max() - z.min() + dp)
