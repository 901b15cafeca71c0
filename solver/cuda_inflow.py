"""GPU kernels of the inlet/outlet buffer zones (``numba.cuda``): the steps of
``solver.inflow`` on device-resident particles.

The rules (conversion buffer -> fluid at the zone plane with a new buffer particle one buffer
width behind it, removal behind an outlet or above ``zsurf``, fluid entering a buffer, the
imposed velocity and density, the computed ``zsurf``, the kinematic motion of the buffer, the
wall correction of removals) are those of ``solver.inflow``, whose docstring gives them with
their references; the decisions use the same plain-Python functions
(``solver.zone_terms``, compiled by ``solver.cuda_terms``). What differs is only the
parallel bookkeeping:

* :func:`zone_exchange`: one thread per particle; counters and the number of spawned and
  removed particles are atomics in one int64 control array (:data:`K_SPAWNED`,
  :data:`K_REMOVED`, :data:`K_BUFFER`, then the zone counters), which the host reads once
  per step (the new particle count, for the capacity and the run's report). A spawned
  particle's slot is an atomic ticket after the active particles, so their order is not the
  CPU's; their ids are given afterwards by :func:`spawn_ranks` in the order of the parents'
  ids, as ``solver.inflow.zone_exchange`` does, so both backends number them alike.
* :func:`wall_correction`: one thread per wall particle (within 2h of a zone), looping over
  the removed particles; the CPU loops the other way round. The factors ``1 - dr`` of a wall
  commute and the clamp at ``rho0`` absorbs (every factor is below one), so the order does not
  matter beyond rounding.
* :func:`computed_zsurf`: the highest fluid particle in front of the plane, by atomic max.

Single phase only (two-phase zones stay on the CPU).
"""

from __future__ import annotations

import math

from numba import cuda

import solver.jitcache  # noqa: F401  (solver kernels' cache key; before any kernel)
from solver.cuda_terms import (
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
    FLUID,
    OUT_ZONE,
)
from solver.zone_terms import (
    A_ENTER,
    A_ENTER_SPAWN,
    A_LEAVE,
    A_LEAVE_REMOVE,
    A_NONE,
    A_REMOVE,
    CREATED,
    ENTERED,
    F_WIDTH,
    I_RMODE,
    I_VMODE,
    I_ZMODE,
    LEFT,
    NO_ZONE,
    R_EXTRAPOLATED,
    REMOVED,
    V_EXTRAPOLATED,
    Z_COMPUTED,
)

#: Slots of the control array: particles spawned, particles removed (the length of the
#: removed list), buffer particles after the exchange; then 4 counters per zone in the
#: order of ``COUNTER_NAMES``.
K_SPAWNED, K_REMOVED, K_BUFFER, K_COUNTS = 0, 1, 2, 3


@cuda.jit(cache=True)
def reset_control(ctl):
    """Zero the per-step slots of the control array (the zone counters accumulate)."""
    if cuda.grid(1) == 0:
        ctl[K_SPAWNED] = 0
        ctl[K_REMOVED] = 0
        ctl[K_BUFFER] = 0


@cuda.jit(cache=True)
def zone_exchange(n, pos, vel, rho, mass, ptype, mk, idp, zone, outflag, hist_v, hist_r, zf,
                  zi, zsurf, ctl, removed):
    """Convert, spawn and remove particles (``solver.inflow.zone_exchange``, single phase).

    A spawned particle goes to ``n + ticket`` and holds its parent's id until
    :func:`spawn_ranks` numbers it; ``removed`` receives the indices of removed particles.
    """
    for i in range(cuda.grid(1), n, cuda.gridsize(1)):
        if outflag[i] != 0:
            continue
        act, k = exchange_action(pos, i, ptype[i], zone[i], zf, zi, zsurf, 0, False)
        c0 = K_COUNTS + 4 * k
        if act == A_NONE:
            if ptype[i] == BUFFER:
                cuda.atomic.add(ctl, K_BUFFER, 1)
            continue
        if act == A_REMOVE or act == A_LEAVE_REMOVE:
            outflag[i] = OUT_ZONE
            cuda.atomic.add(ctl, c0 + REMOVED, 1)
            removed[cuda.atomic.add(ctl, K_REMOVED, 1)] = i
        if act == A_LEAVE or act == A_LEAVE_REMOVE:
            cuda.atomic.add(ctl, c0 + LEFT, 1)
        if act == A_LEAVE:
            ptype[i] = BUFFER
            zone[i] = k
            cuda.atomic.add(ctl, K_BUFFER, 1)
        if act == A_ENTER or act == A_ENTER_SPAWN:
            ptype[i] = FLUID
            zone[i] = NO_ZONE
            cuda.atomic.add(ctl, c0 + ENTERED, 1)
        if act == A_ENTER_SPAWN:
            m = n + cuda.atomic.add(ctl, K_SPAWNED, 1)
            spawn_buffer(i, m, k, pos, vel, rho, mass, ptype, mk, idp, zone, outflag, hist_v,
                         hist_r, zf)
            cuda.atomic.add(ctl, c0 + CREATED, 1)
            cuda.atomic.add(ctl, K_BUFFER, 1)


@cuda.jit(cache=True)
def spawn_ranks(n, ns, idp, next_id, new_id):
    """``new_id[s]`` = ``next_id`` + the rank of spawned particle ``n + s`` by its parent's
    id (``idp`` holds the parents' ids; unique)."""
    for s in range(cuda.grid(1), ns, cuda.gridsize(1)):
        p = idp[n + s]
        rank = 0
        for t in range(ns):
            if idp[n + t] < p:
                rank += 1
        new_id[s] = next_id + rank


@cuda.jit(cache=True)
def set_spawn_ids(n, ns, idp, new_id):
    """``idp[n + s] = new_id[s]`` (after :func:`spawn_ranks` has read every parent id)."""
    for s in range(cuda.grid(1), ns, cuda.gridsize(1)):
        idp[n + s] = new_id[s]


@cuda.jit(device=True, inline=True)
def _w_at(x, y, z, pos, j, dim, support2, h, ak, wendland):
    """Kernel value ``W(|r - r_j|)`` at ``r = (x, y, z)``, 0 outside the support."""
    drx = x - pos[j, 0]
    drz = z - pos[j, dim - 1]
    dry = y - pos[j, 1] if dim == 3 else 0.0
    r2 = drx * drx + dry * dry + drz * drz
    if r2 >= support2:
        return 0.0
    q = math.sqrt(r2) / h
    return wendland_w(q, ak) if wendland else cubic_w(q, ak)


@cuda.jit(cache=True)
def wall_correction(n, pos, rho, hist_r, mass, ptype, zone, zf, zi, removed, nrem, cst,
                    wendland):
    """Take the density of this step's removed particles out of the walls near the zones
    (``solver.inflow.wall_correction``; walls of ``solver.inflow.zone_walls``)."""
    dim = pos.shape[1]
    h = cst[C_H]
    ak = cst[C_AK]
    support2 = cst[C_SUPPORT2]
    rho0 = cst[C_RHO0]
    reach = 2.0 * h
    for w in range(cuda.grid(1), n, cuda.gridsize(1)):
        if ptype[w] != 0 or zone[w] != NO_ZONE:
            continue
        near = False
        for k in range(zf.shape[0]):
            if near_zone(pos, w, zf, zi, k, reach):
                near = True
                break
        if not near:
            continue
        for q in range(nrem):
            i = removed[q]
            yi = pos[i, 1] if dim == 3 else 0.0
            wk = _w_at(pos[i, 0], yi, pos[i, dim - 1], pos, w, dim, support2, h, ak, wendland)
            if wk == 0.0:
                continue
            dr = mass[i] * wk / rho[i]
            rho[w] = max(rho[w] * (1.0 - dr), rho0)
            hist_r[w] = max(hist_r[w] * (1.0 - dr), rho0)


@cuda.jit(cache=True)
def reset_zsurf(zi, zsurf):
    """``zsurf = -inf`` for the zones whose ``zsurf`` is computed (mode 2)."""
    for k in range(cuda.grid(1), zi.shape[0], cuda.gridsize(1)):
        if zi[k, I_ZMODE] == Z_COMPUTED:
            zsurf[k] = -math.inf


@cuda.jit(cache=True)
def computed_zsurf(n, pos, ptype, zf, zi, zsurf):
    """Highest fluid particle at most one buffer width in front of each mode-2 zone's plane,
    in extent (``solver.inflow.computed_zsurf``), after :func:`reset_zsurf`."""
    dim = pos.shape[1]
    for i in range(cuda.grid(1), n, cuda.gridsize(1)):
        if ptype[i] != FLUID:
            continue
        for k in range(zf.shape[0]):
            if zi[k, I_ZMODE] != Z_COMPUTED:
                continue
            d = zone_distance(pos, i, zf, k)
            if d >= 0.0 and d <= zf[k, F_WIDTH] and in_zone_extent(pos, i, zf, zi, k):
                cuda.atomic.max(zsurf, k, pos[i, dim - 1])


@cuda.jit(cache=True)
def zone_impose(n, pos, vel, rho, mass, ptype, zone, cell_begin, grid, cst, zf, zi, zsurf,
                wendland, hist_v, hist_r):
    """Impose velocity and density on the buffer particles and the density of the walls in
    a zone's slab (``solver.inflow.zone_impose``, single phase); needs the cell list."""
    dim = pos.shape[1]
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
    for i in range(cuda.grid(1), n, cuda.gridsize(1)):
        if ptype[i] == 0 and zone[i] != NO_ZONE:
            k = zone[i]
            rw = hydrostatic_zone_density(rho0, gabs, b, inv_gamma, zsurf[k], pos[i, dim - 1])
            rho[i] = rw
            hist_r[i] = rw
            continue
        if ptype[i] != BUFFER:
            continue
        k = zone[i]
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
                        if ptype[j] != FLUID:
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
        impose_buffer(i, k, vel, rho, zf, zi, sw, sr, sv0, sv1, sv2, rho_hydro, rho0, rho0,
                      False, hist_v, hist_r)


@cuda.jit(cache=True)
def zone_move(n, dt, pos, vel, rho, ptype, zone, zf, rho_keep):
    """Kinematic motion of the buffer particles ``r += dt (v . n) n`` and their (and the slab
    walls') imposed density restored (``solver.inflow.zone_move``)."""
    for i in range(cuda.grid(1), n, cuda.gridsize(1)):
        move_buffer(i, dt, pos, vel, rho, ptype, zone, zf, rho_keep)
