"""Geometry and imposed density of inlet/outlet zones, written once for every backend.

Plain Python functions (like ``solver.terms``): ``solver.cpu_terms`` compiles them for the CPU
zone kernels (``solver.inflow``) and ``solver.cuda_terms`` for the GPU ones
(``solver.cuda_inflow``), so both backends decide conversions, removals and imposed densities
with the same arithmetic. The zone tables and their columns are those of
``solver.inflow.zone_tables`` (defined here, the bottom layer, so both backends read the same
slots); the rules themselves are described in ``solver.inflow``'s module docstring
(Tafuni et al. 2018; DualSPHysics 5.4 ``JSphInOut``).
"""

from __future__ import annotations

import math

# Columns of the float zone table (internal axes: x, z in 2-D; x, y, z in 3-D).
F_ORIGIN, F_DIR, F_E1, F_E2 = 0, 3, 6, 9
F_WIDTH, F_VEL, F_E1LEN2, F_E2LEN2, F_DP = 12, 13, 14, 15, 16
NF = 17
# Columns of the integer zone table.
I_VMODE, I_RMODE, I_ZMODE, I_REMOVE, I_REFILL, I_TREAT, I_NEDGES, I_PHASE = range(8)
NI = 8
#: ``zone`` value of a particle outside every zone (xmlcase.particleset)
NO_ZONE = 255

# Counter columns (per zone).
ENTERED, LEFT, CREATED, REMOVED = range(4)
COUNTER_NAMES = ("entered", "left", "created", "removed")

V_FIXED, V_EXTRAPOLATED = 0, 2
R_FIXED, R_HYDROSTATIC, R_EXTRAPOLATED = 0, 1, 2
Z_NONE, Z_FIXED, Z_COMPUTED = -1, 0, 2
T_NONE, T_CONVERT, T_REMOVE = 0, 1, 2
# What the exchange does with a particle (exchange_action).
A_NONE, A_REMOVE, A_ENTER, A_ENTER_SPAWN, A_LEAVE, A_LEAVE_REMOVE = range(6)


def zone_distance(pos, i, zf, k):
    """Signed distance ``d = (r_i - origin) . direction`` of particle i to zone k's plane
    (``d >= 0``: in front of the plane, in the domain)."""
    dim = pos.shape[1]
    d = 0.0
    for c in range(dim):
        d += (pos[i, c] - zf[k, F_ORIGIN + c]) * zf[k, F_DIR + c]
    return d


def in_zone_extent(pos, i, zf, zi, k):
    """Whether the projection of particle i on zone k's plane lies within the zone:
    ``0 <= (r_i - origin) . e <= |e|^2`` for each edge ``e``."""
    dim = pos.shape[1]
    s1 = 0.0
    s2 = 0.0
    for c in range(dim):
        rel = pos[i, c] - zf[k, F_ORIGIN + c]
        s1 += rel * zf[k, F_E1 + c]
        s2 += rel * zf[k, F_E2 + c]
    if s1 < 0.0 or s1 > zf[k, F_E1LEN2]:
        return False
    if zi[k, I_NEDGES] > 1 and (s2 < 0.0 or s2 > zf[k, F_E2LEN2]):
        return False
    return True


def near_zone(pos, i, zf, zi, k, reach):
    """Whether particle i lies within ``reach`` of zone k's buffer region
    ``-w <= d < 0`` (within ``reach`` of the extent along each edge too): the walls whose
    density a removal inside the zone changes (``solver.inflow.wall_correction``)."""
    dim = pos.shape[1]
    d = 0.0  # the distance of zone_distance, in the same loop as the edge projections
    t1 = 0.0
    t2 = 0.0
    for c in range(dim):
        rel = pos[i, c] - zf[k, F_ORIGIN + c]
        d += rel * zf[k, F_DIR + c]
        t1 += rel * zf[k, F_E1 + c]
        t2 += rel * zf[k, F_E2 + c]
    if d >= reach or d < -zf[k, F_WIDTH] - reach:
        return False
    len1 = math.sqrt(zf[k, F_E1LEN2])
    t1 /= len1
    if t1 < -reach or t1 > len1 + reach:
        return False
    if zi[k, I_NEDGES] > 1:
        len2 = math.sqrt(zf[k, F_E2LEN2])
        t2 /= len2
        if t2 < -reach or t2 > len2 + reach:
            return False
    return True


def hydrostatic_zone_density(rho0, gabs, b, inv_gamma, zsurf, z):
    """Density of the hydrostatic pressure below a free surface at ``zsurf``, never below
    ``rho0``: ``rho0 max(1, (1 + rho0 |g| (zsurf - z) / B)^(1/gamma))`` (the inverse of the
    Tait equation of state, DualSPHysics ``JSphInOut``'s ``imposerhop`` mode 1); ``rho0``
    when ``zsurf`` is unknown (NaN)."""
    if not (zsurf == zsurf):
        return rho0
    x = 1.0 + rho0 * gabs * (zsurf - z) / b
    return rho0 * max(1.0, max(x, 0.0) ** inv_gamma)


def exchange_action(pos, i, ptype_i, zone_i, zf, zi, zsurf, phase_i, two_phase):
    """What the exchange does with active particle i: ``(action, zone)``.

    A buffer particle (ptype 3) of zone ``k = zone_i``: :data:`A_REMOVE` above ``zsurf``
    (``<remove>``, half a spacing of slack: the rows sit on the lattice and the surface bobs)
    or behind the buffer (``d < -w``); :data:`A_ENTER_SPAWN` once it has crossed the plane
    (``d >= 0``) and a replacement is due one width behind (refilling 0, or 1 below
    ``zsurf``), else :data:`A_ENTER`. A fluid particle (ptype 1) inside the buffer of the
    first zone with an ``inputtreatment``: :data:`A_LEAVE` (converted to buffer: treatment
    1, and in a two-phase run of the zone's phase) or :data:`A_LEAVE_REMOVE`. Otherwise
    :data:`A_NONE`. ``solver.inflow``'s docstring gives the rules and their sources.
    """
    dim = pos.shape[1]
    if ptype_i == 3:
        k = int(zone_i)
        d = 0.0
        for c in range(dim):
            d += (pos[i, c] - zf[k, F_ORIGIN + c]) * zf[k, F_DIR + c]
        z = pos[i, dim - 1]
        zs = zsurf[k] + 0.5 * zf[k, F_DP]
        if zi[k, I_REMOVE] != 0 and zs == zs and z > zs:
            return A_REMOVE, k
        if d >= 0.0:
            znew = z - zf[k, F_WIDTH] * zf[k, F_DIR + dim - 1]
            if zi[k, I_REFILL] == 0 or not (zs == zs) or znew < zs:
                return A_ENTER_SPAWN, k
            return A_ENTER, k
        if d < -zf[k, F_WIDTH]:
            return A_REMOVE, k
        return A_NONE, k
    if ptype_i != 1:
        return A_NONE, 0
    for k in range(zf.shape[0]):
        if zi[k, I_TREAT] == T_NONE:
            continue
        d = 0.0
        s1 = 0.0
        s2 = 0.0
        for c in range(dim):
            rel = pos[i, c] - zf[k, F_ORIGIN + c]
            d += rel * zf[k, F_DIR + c]
            s1 += rel * zf[k, F_E1 + c]
            s2 += rel * zf[k, F_E2 + c]
        inside = d < 0.0 and d >= -zf[k, F_WIDTH] and 0.0 <= s1 <= zf[k, F_E1LEN2]
        if inside and zi[k, I_NEDGES] > 1:
            inside = 0.0 <= s2 <= zf[k, F_E2LEN2]
        if inside:
            if zi[k, I_TREAT] == T_CONVERT and (not two_phase or phase_i == zi[k, I_PHASE]):
                return A_LEAVE, k
            return A_LEAVE_REMOVE, k
    return A_NONE, 0


def spawn_buffer(i, m, k, pos, vel, rho, mass, ptype, mk, idp, zone, outflag, hist_v,
                 hist_r, zf):
    """Write the replacement of buffer particle i of zone k (which has just crossed the
    plane) at slot m, one buffer width behind it, with its velocity, density and mass; it
    holds the parent's id until the caller numbers it."""
    dim = pos.shape[1]
    w = zf[k, F_WIDTH]
    for c in range(dim):
        pos[m, c] = pos[i, c] - w * zf[k, F_DIR + c]
        vel[m, c] = vel[i, c]
        hist_v[m, c] = vel[i, c]
    rho[m] = rho[i]
    hist_r[m] = rho[i]
    mass[m] = mass[i]
    ptype[m] = 3
    mk[m] = mk[i]
    zone[m] = k
    idp[m] = idp[i]
    outflag[m] = 0


def ghost_node(pos, i, zf, k):
    """The ghost node of buffer particle i: the particle mirrored across zone k's plane into
    the fluid, ``r_g = r - 2 d direction``; returns ``(x, y, z)`` (``y`` 0 in 2-D)."""
    dim = pos.shape[1]
    d = 0.0
    for c in range(dim):
        d += (pos[i, c] - zf[k, F_ORIGIN + c]) * zf[k, F_DIR + c]
    gx = pos[i, 0] - 2.0 * d * zf[k, F_DIR]
    gz = pos[i, dim - 1] - 2.0 * d * zf[k, F_DIR + dim - 1]
    gy = pos[i, 1] - 2.0 * d * zf[k, F_DIR + 1] if dim == 3 else 0.0
    return gx, gy, gz


def impose_buffer(i, k, vel, rho, zf, zi, sw, sr, sv0, sv1, sv2, rho_hydro, rho0,
                  rho_phase, air, hist_v, hist_r):
    """Impose the velocity and density of buffer particle i of zone k.

    ``sw``, ``sr``, ``sv*`` are the Shepard sums ``sum_j W_gj V_j`` and of ``rho_j``, ``v_j``
    times that weight over the fluid around the ghost node (extrapolation, used when
    ``sw > 0.1``: enough fluid there, DualSPHysics' ``determlimit``; of the velocity only the
    component along the direction, the one buffer particles move with).
    ``rho_hydro`` is :func:`hydrostatic_zone_density` at the particle; ``rho_phase`` the
    air's rest density when ``air`` (an air zone of a two-phase run: imposed unless the
    density is extrapolated). The history arrays get the imposed values.
    """
    dim = vel.shape[1]
    vmode = zi[k, I_VMODE]
    rmode = zi[k, I_RMODE]
    if sw > 0.1:
        if vmode == V_EXTRAPOLATED:
            vn = (sv0 * zf[k, F_DIR] + sv1 * zf[k, F_DIR + 1] + sv2 * zf[k, F_DIR + 2]) / sw
            for c in range(dim):
                vel[i, c] = vn * zf[k, F_DIR + c]
        if rmode == R_EXTRAPOLATED:
            rho[i] = sr / sw
    if vmode == V_FIXED:
        for c in range(dim):
            vel[i, c] = zf[k, F_VEL] * zf[k, F_DIR + c]
    if air and rmode != R_EXTRAPOLATED:
        rho[i] = rho_phase
    elif rmode == R_FIXED:
        rho[i] = rho0
    elif rmode == R_HYDROSTATIC:
        rho[i] = rho_hydro
    for c in range(dim):
        hist_v[i, c] = vel[i, c]
    hist_r[i] = rho[i]


def move_buffer(i, dt, pos, vel, rho, ptype, zone, zf, rho_keep):
    """Buffer particle i moves with its velocity along the zone direction,
    ``r += dt (v . n) n``, and keeps its imposed density ``rho_keep[i]``, as does a wall of a
    zone's slab; other particles are left alone."""
    if ptype[i] == 0 and zone[i] != NO_ZONE:
        rho[i] = rho_keep[i]
        return
    if ptype[i] != 3:
        return
    dim = pos.shape[1]
    k = zone[i]
    vn = 0.0
    for c in range(dim):
        vn += vel[i, c] * zf[k, F_DIR + c]
    for c in range(dim):
        pos[i, c] += dt * vn * zf[k, F_DIR + c]
    rho[i] = rho_keep[i]
