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
from solver.layout import BUFFER, FLUID, SLAB_HEADER


def grid_shape(dmin: np.ndarray, dmax: np.ndarray, cell: float, dim: int) -> np.ndarray:
    """Number of cells per axis ``(ncx, ncy, ncz)`` covering ``[dmin, dmax]`` (int64)."""
    n = [max(1, int(math.floor((dmax[d] - dmin[d]) / cell)) + 1) for d in range(dim)]
    if dim == 2:
        return np.array([n[0], 1, n[1]], dtype=np.int64)
    return np.array(n, dtype=np.int64)


@njit(parallel=True, cache=True)
def sort_by_cell(n, pos, outflag, grid, origin, cell_inv, cell_of, cell_begin, order):
    """Stable counting sort of particles ``0..n-1`` by cell.

    Fills ``order`` (new position k holds old particle ``order[k]``) and ``cell_begin``
    (``ncells + 2`` entries: first sorted index of each cell, then the sentinel cell, then n).
    Returns the number of particles still in the simulation. The cells are found in
    parallel, the counts and the scatter run in particle order (1 M particles, 2 threads:
    8.0-9.4 -> 6.2-9.1 ms, 2026-12-21).
    """
    dim = pos.shape[1]
    ncx = grid[0]
    ncy = grid[1]
    ncz = grid[2]
    ncells = ncx * ncy * ncz
    for c in prange(ncells + 2):
        cell_begin[c] = 0
    if dim == 2:
        for i in prange(n):
            c = ncells
            if outflag[i] == 0:
                cx = min(max(int((pos[i, 0] - origin[0]) * cell_inv), 0), ncx - 1)
                cz = min(max(int((pos[i, 1] - origin[2]) * cell_inv), 0), ncz - 1)
                c = cz * ncx + cx
            cell_of[i] = c
    else:
        for i in prange(n):
            c = ncells
            if outflag[i] == 0:
                cx = min(max(int((pos[i, 0] - origin[0]) * cell_inv), 0), ncx - 1)
                cy = min(max(int((pos[i, 1] - origin[1]) * cell_inv), 0), ncy - 1)
                cz = min(max(int((pos[i, 2] - origin[2]) * cell_inv), 0), ncz - 1)
                c = (cz * ncy + cy) * ncx + cx
            cell_of[i] = c
    for i in range(n):
        cell_begin[cell_of[i] + 1] += 1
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


#: Pair-loop work of a candidate neighbour that leaves at the distance test, against a
#: candidate of a pair with work (a fluid particle's, or a wall particle's fluid one): the
#: wall-only planes of the 3-D dam break (dp 0.02, 1 thread, 2026-12-21) take 4-16 ns a
#: candidate, its planes with water 20 ns a candidate with work.
CANDIDATE_WORK = 0.25

#: 2-D: pair-loop work of a fluid particle against a wall particle's (which only tests
#: candidates and takes continuity from fluid ones), measured on the 3-D dam break's slabs
#: (2.3-3.1 us against 0.23 us a particle, 2026-12-21); in 2-D a row of cells is a whole
#: plane and these weights cut the 21k-particle dam break into slabs within 1-3 % of equal
#: time (each slab timed alone, 2026-12-21)
FLUID_WORK = 10.0


@njit(inline="always")
def _acts_as_fluid(p):
    """A fluid particle, or a buffer one (a fluid neighbour to walls): 1, else 0."""
    return 1 if (p == FLUID) | (p == BUFFER) else 0


@njit(inline="always")
def _cell_of(cell_begin, c, last, k):
    """The cell of sorted particle ``k``: the first cell from ``c`` on (at most ``last``)
    that ends after k, found by doubling steps then halving (empty cells are skipped in
    log time: the tank's walls leave most cells of a row empty)."""
    if cell_begin[c + 1] > k:
        return c
    lo = c
    step = 1
    hi = min(c + 1, last)
    while cell_begin[hi + 1] <= k and hi < last:
        lo = hi
        step *= 2
        hi = min(lo + step, last)
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if cell_begin[mid + 1] <= k:
            lo = mid
        else:
            hi = mid
    return hi


@njit(parallel=True, cache=True)
def pair_work_by_row(n, cell_begin, ptype, grid, nc, nt, fluid_before, row_work, quiet):
    """Estimated pair-loop work of each row of cells (``row = cz * ncy + cy``).

    In 3-D: a particle of cell c meets the candidates of its forward stencil (the rest of
    its row of cells, the later rows: :func:`solver.interact.make_interact`), N of them, F
    fluid. A fluid particle works on every candidate, a wall particle only on its fluid ones
    (DBC: wall-wall pairs do nothing), and every candidate costs a distance test:
    ``w(c) = F_c N + W_c F + CANDIDATE_WORK N_c N`` summed over the row's cells, with
    ``F_c``, ``W_c`` and ``N_c`` the cell's fluid, other and all particles (on the 3-D dam
    break a wall particle's work ranges from none, above the water, to a fluid particle's,
    under it). ``fluid_before`` (>= n + 1 entries, an integer type) is scratch: it receives
    the fluid particles before each sorted index. In 2-D a row is a plane of cells and
    ``FLUID_WORK F + W`` of the row is enough (and costs one pass over the particles, where
    the stencil's sums cost a tenth of the 2-D pair loop).

    ``quiet`` (>= n entries, or none) receives 1 for each particle of a cell whose forward
    stencil holds no fluid or buffer particle: wall particles with no pair to evaluate (in
    the 3-D dam break three quarters of the walls: above the water and away from it), which
    the pair loop skips; 0 for every other particle (and for all when ``ncy`` is 1). Buffer
    particles count as fluid here, as they are fluid neighbours to walls.
    """
    ncx = grid[0]
    ncy = grid[1]
    ncz = grid[2]
    nrows = ncy * ncz
    # the loops do not check bounds: arrays too small would be written past their end
    if (row_work.shape[0] < nrows or (ncy > 1 and fluid_before.shape[0] < n + 1)
            or 0 < quiet.shape[0] < n):
        raise ValueError("pair_work_by_row: work arrays too small")
    # each of the nt threads takes every nt-th row: the water fills the low rows
    for t in prange(nt):
        for r in range(t, nrows, nt):
            cnt = 0.0
            for k in range(cell_begin[r * ncx], cell_begin[(r + 1) * ncx]):
                cnt += _acts_as_fluid(ptype[k])
                if ncy == 1 and quiet.shape[0] > 0:
                    quiet[k] = 0
            if ncy == 1:
                cnt = FLUID_WORK * cnt + (cell_begin[(r + 1) * ncx] - cell_begin[r * ncx] - cnt)
            row_work[r] = cnt
    if ncy == 1:
        return
    run = 0
    for r in range(nrows):
        cnt = int(row_work[r])
        row_work[r] = run
        run += cnt
    fluid_before[n] = run
    for t in prange(nt):
        for r in range(t, nrows, nt):
            cnt = int(row_work[r])
            for k in range(cell_begin[r * ncx], cell_begin[(r + 1) * ncx]):
                fluid_before[k] = cnt
                cnt += _acts_as_fluid(ptype[k])
    for t in prange(nt):
        for r in range(t, nrows, nt):
            row_work[r] = _row_stencil_work(r, cell_begin, grid, nc, fluid_before, quiet)


@njit(inline="always")
def _row_stencil_work(r, cell_begin, grid, nc, fluid_before, quiet):
    """``sum_c F_c N + W_c F + CANDIDATE_WORK N_c N`` over the occupied cells of row r, and
    the quiet flags of their particles (:func:`pair_work_by_row`)."""
    ncx = grid[0]
    ncy = grid[1]
    ncz = grid[2]
    w = 0.0
    base = r * ncx
    row_end = cell_begin[base + ncx]
    cz = r // ncy
    cy = r - cz * ncy
    c = base
    k = cell_begin[base]
    while k < row_end:
        c = _cell_of(cell_begin, c, base + ncx - 1, k)
        a = k
        b = cell_begin[c + 1]
        k = b
        cx = c - base
        n_c = b - a
        f_c = fluid_before[b] - fluid_before[a]
        x0 = max(cx - nc, 0)
        x1 = min(cx + nc, ncx - 1)
        # the rest of the own row, then the later rows of the stencil
        nn = np.int64(cell_begin[base + x1 + 1] - a)
        fn = np.int64(fluid_before[cell_begin[base + x1 + 1]] - fluid_before[a])
        for zz in range(cz, min(cz + nc + 1, ncz)):
            for yy in range(max(cy - nc, 0) if zz > cz else cy + 1, min(cy + nc + 1, ncy)):
                row = (zz * ncy + yy) * ncx
                lo = cell_begin[row + x0]
                hi = cell_begin[row + x1 + 1]
                nn += hi - lo
                fn += fluid_before[hi] - fluid_before[lo]
        w += float(f_c * nn + (n_c - f_c) * fn) + CANDIDATE_WORK * float(n_c * nn)
        if quiet.shape[0] > 0:
            for q in range(a, b):
                quiet[q] = 1 if fn == 0 else 0
    return w


@njit(cache=True)
def _cut(profile, m, span, want, bounds):
    """Cut units ``0..m-1`` with work ``profile`` into at most ``want`` slabs of at least
    ``span`` units each, where the running sum is nearest equal shares; fills ``bounds``
    (first units, then m) and returns (slab count, the two colours' summed slowest slab)."""
    total = 0.0
    last = -1  # the last unit with work: no cut after it
    for u in range(m):
        total += profile[u]
        if profile[u] > 0.0:
            last = u
    bounds[0] = 0
    s = 0
    run = 0.0
    for u in range(m - 1):
        before = run
        run += profile[u]
        share = (s + 1) * total
        if s + 1 < want and run * want >= share and total > 0.0 and u < last:
            # unit u crosses the next equal share: cut before or after it, whichever is
            # nearer the share, if the slab stays thick enough
            if share - before * want < run * want - share and u - bounds[s] >= span:
                s += 1
                bounds[s] = u
            elif u + 1 - bounds[s] >= span:
                s += 1
                bounds[s] = u + 1
    if s > 0 and m - bounds[s] < span:
        s -= 1  # the last slab would be too thin: it joins the one before
    bounds[s + 1] = m
    slowest_even = 0.0
    slowest_odd = 0.0
    for t in range(s + 1):
        w = 0.0
        for u in range(bounds[t], bounds[t + 1]):
            w += profile[u]
        if t % 2 == 0:
            slowest_even = max(slowest_even, w)
        else:
            slowest_odd = max(slowest_odd, w)
    return s + 1, slowest_even + slowest_odd


@njit(cache=True)
def slab_bounds(grid, nc, nt, row_work, slabs):
    """Cut the particles into slabs for the pair loop's two colours, for ``nt`` threads.

    A slab is a range of rows of cells (``row = cz * ncy + cy``: one range of sorted
    particles), or in 3-D a range of cy across all z-planes, whichever gives the more even
    work (``row_work``, :func:`pair_work_by_row`): planes of cells of h are coarse in 3-D,
    and shallow water fills few of them. ``slabs`` receives :data:`SLAB_HEADER` entries (the
    slab count S; the segments of a slab, 1 or ncz; the rows between segments, 0 or ncy),
    then the S + 1 bounds (first rows of the slabs or first cy, then the end).

    A particle writes only to the neighbours after it in the cell order: the rows up to
    ``nc * ncy + min(nc, ncy - 1)`` after its own, and cy within ``nc`` of its own. Every
    slab spans at least that reach (rows) or ``2 nc`` (cy), so slabs ``s`` and ``s + 2``
    never write to the same particle and the slabs of one colour can run in parallel. Two
    slabs a thread, cut where the running sum of the work is nearest equal shares.
    """
    ncy = grid[1]
    ncz = grid[2]
    nrows = ncy * ncz
    want = min(2 * nt, slabs.shape[0] - SLAB_HEADER - 1)
    b = slabs[SLAB_HEADER:]
    slabs[1] = 1
    slabs[2] = 0
    if nt < 2 or want < 2:
        slabs[0] = 1
        b[0] = 0
        b[1] = nrows
        return
    n_rows, cost_rows = _cut(row_work, nrows, nc * ncy + min(nc, ncy - 1), want, b)
    slabs[0] = n_rows
    if ncy > 1:
        by_y = np.zeros(ncy)
        for r in range(nrows):
            by_y[r % ncy] += row_work[r]
        bounds_y = np.zeros(want + 1, np.int64)
        n_y, cost_y = _cut(by_y, ncy, 2 * nc, want, bounds_y)
        if n_y > 1 and cost_y < cost_rows:
            slabs[0] = n_y
            slabs[1] = ncz
            slabs[2] = ncy
            b[:n_y + 1] = bounds_y[:n_y + 1]
