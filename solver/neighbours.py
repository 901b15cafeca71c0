"""Cell-linked list: particles sorted by cell with a stable counting sort.

The domain is divided into cubic cells of side 2h (the kernel support, DualSPHysics'
``-cellmode:full``), so all neighbours of a particle lie in the 3 (2-D: 3 x 3) or 3 x 3 (3-D:
3 x 3 x 3) surrounding cells. Cell ids run x fastest, then y, then z:
``c = (cz * ncy + cy) * ncx + cx``; cells of one x-row are contiguous, so a row of three
neighbour cells is one contiguous range of sorted particles.

Particles flagged in ``outflag`` (excluded) are given the sentinel cell ``ncells`` and end up
after all particles still in the simulation. No kernel here allocates: every work array is
preallocated by ``solver.state``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

import solver.jitcache  # noqa: F401  (solver kernels' cache key; before any @njit)
from solver.layout import FLUID


def grid_shape(dmin: np.ndarray, dmax: np.ndarray, cell: float, dim: int) -> np.ndarray:
    """Number of cells per axis ``(ncx, ncy, ncz)`` covering ``[dmin, dmax]`` (int64)."""
    n = [max(1, int(math.floor((dmax[d] - dmin[d]) / cell)) + 1) for d in range(dim)]
    if dim == 2:
        return np.array([n[0], 1, n[1]], dtype=np.int64)
    return np.array(n, dtype=np.int64)


@njit(cache=True)
def sort_by_cell(n, pos, outflag, grid, origin, cell_inv, cell_of, cell_begin, order):
    """Stable counting sort of particles ``0..n-1`` by cell.

    Fills ``order`` (new position k holds old particle ``order[k]``) and ``cell_begin``
    (``ncells + 2`` entries: first sorted index of each cell, then the sentinel cell, then n).
    Returns the number of particles still in the simulation.
    """
    dim = pos.shape[1]
    ncx = grid[0]
    ncy = grid[1]
    ncz = grid[2]
    ncells = ncx * ncy * ncz
    for c in range(ncells + 2):
        cell_begin[c] = 0
    for i in range(n):
        if outflag[i] != 0:
            c = ncells
        else:
            cx = min(max(int((pos[i, 0] - origin[0]) * cell_inv), 0), ncx - 1)
            cz = min(max(int((pos[i, dim - 1] - origin[2]) * cell_inv), 0), ncz - 1)
            cy = 0
            if dim == 3:
                cy = min(max(int((pos[i, 1] - origin[1]) * cell_inv), 0), ncy - 1)
            c = (cz * ncy + cy) * ncx + cx
        cell_of[i] = c
        cell_begin[c + 1] += 1
    for c in range(ncells + 1):
        cell_begin[c + 1] += cell_begin[c]
    # cell_begin[c] is now the start of cell c; use it as a running cursor, then shift back.
    for i in range(n):
        c = cell_of[i]
        order[cell_begin[c]] = i
        cell_begin[c] += 1
    for c in range(ncells, 0, -1):
        cell_begin[c] = cell_begin[c - 1]
    cell_begin[0] = 0
    cell_begin[ncells + 1] = n
    return cell_begin[ncells]


@njit(parallel=True, cache=True)
def gather_rows(arr, order, out, n):
    """Rows ``0..n-1`` of a 2-D array in sorted order: ``out[k] = arr[order[k]]``."""
    m = arr.shape[1]
    # The particle arrays' widths spelt out: a loop over a run-time width copied a 2-column
    # row in 4 ns against 1 ns for a 1-D entry (21k particles, one thread, 2026-12-21).
    if m == 2:
        for k in prange(n):
            src = order[k]
            out[k, 0] = arr[src, 0]
            out[k, 1] = arr[src, 1]
    elif m == 3:
        for k in prange(n):
            src = order[k]
            out[k, 0] = arr[src, 0]
            out[k, 1] = arr[src, 1]
            out[k, 2] = arr[src, 2]
    else:
        for k in prange(n):
            src = order[k]
            for d in range(m):
                out[k, d] = arr[src, d]


@njit(parallel=True, cache=True)
def gather(arr, order, out, n):
    """Entries ``0..n-1`` of a 1-D array in sorted order: ``out[k] = arr[order[k]]``."""
    for k in prange(n):
        out[k] = arr[order[k]]


#: Pair-loop work of a fluid particle against a wall particle's (which only tests candidates
#: and takes continuity from fluid ones): 2.3-3.1 us against 0.23 us a particle, measured on
#: the 3-D dam break's slabs (dp 0.02, 1 thread, 2026-12-21).
FLUID_WORK = 10


@njit(cache=True)
def slab_bounds(n, cell_begin, ptype, grid, nc, nt, slabs):
    """Cut the cell grid into slabs of whole z-planes for the pair loop's two colours.

    Fills ``slabs[0]`` with the slab count S and ``slabs[1..S+1]`` with the slabs' first
    planes (``slabs[S + 1] = ncz``), for ``nt`` threads. A slab's pairs write to its own
    planes and to the ``nc`` planes above it, so every slab spans at least ``nc`` planes: then
    slabs ``s`` and ``s + 2`` never write to the same particle, and the slabs of one colour
    can run in parallel. Two slabs a thread (one slab for one thread), cut where the running
    sum of the work (:data:`FLUID_WORK` a fluid particle, 1 any other) is nearest equal shares.
    """
    plane = grid[0] * grid[1]
    ncz = grid[2]
    b = slabs[1:]
    b[0] = 0
    want = min(2 * nt, b.shape[0] - 1) if nt > 1 else 1
    s = 0
    if want >= 2:
        total = 0
        for i in range(n):
            total += FLUID_WORK if ptype[i] == FLUID else 1
        run = 0
        for zz in range(ncz - 1):
            before = run
            for i in range(cell_begin[zz * plane], cell_begin[(zz + 1) * plane]):
                run += FLUID_WORK if ptype[i] == FLUID else 1
            share = (s + 1) * total
            if s + 1 < want and run * want >= share and cell_begin[(zz + 1) * plane] < n:
                # plane zz crosses the next equal share: cut before or after it, whichever
                # is nearer the share (planes are coarse in 3-D), if the slab stays thick
                if share - before * want < run * want - share and zz - b[s] >= nc:
                    s += 1
                    b[s] = zz
                elif zz + 1 - b[s] >= nc:
                    s += 1
                    b[s] = zz + 1
        if s > 0 and ncz - b[s] < nc:
            s -= 1  # the last slab would be too thin: it joins the one before
    b[s + 1] = ncz
    slabs[0] = s + 1
