"""The once-per-pair loop's slabs (``solver.neighbours.slab_bounds``, ``solver.interact``).

Each pair is evaluated once and added to both particles; threads take slabs of rows of cells
(or, in 3-D, of cy across all planes) in two colours. Checked here: the slabs obey the rule
that makes the colours safe (no two slabs of one colour can write to one particle: the rows
each slab's particles write to, by the pair loop's forward stencil, are disjoint), and
cutting the particles into any number of slabs of either kind gives the same rates as one
slab, in 2-D and 3-D, with walls and all density-diffusion forms (a pair lost or counted
twice at a slab edge would change them by a whole pair's term).
"""

import numpy as np
import pytest
from test_terms import RHO0, cfg_for

from solver.assemble import make_stepper
from solver.features import DensityDT, Features
from solver.layout import CELLS_PER_SUPPORT, NO_PHASE, NO_PHASE_CONSTANTS, SLAB_HEADER
from solver.neighbours import pair_work_by_row, slab_bounds
from solver.state import make_state


def block(dim: int, seed: int = 1, wide: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """A jittered block of fluid (positions as (n, 3) rows) on a floor of wall particles;
    ``wide``: a shallow 3-D block, 30 particles across y, 3 deep."""
    rng = np.random.default_rng(seed)
    dp = 0.02
    shape = [16] * 2 if dim == 2 else ([6, 30, 3] if wide else [7] * 3)
    ax = [np.arange(m) * dp for m in shape]
    grid = np.stack(np.meshgrid(*ax, indexing="ij"), -1).reshape(-1, dim)
    fluid = grid + rng.uniform(-0.2, 0.2, grid.shape) * dp
    fluid[:, -1] += 2 * dp
    floor = grid[grid[:, -1] < 2.5 * dp]
    pos = np.vstack([fluid, floor])
    ptype = np.r_[np.ones(len(fluid)), np.zeros(len(floor))].astype(np.uint8)
    if dim == 2:
        pos = np.column_stack([pos[:, 0], np.zeros(len(pos)), pos[:, 1]])
    return pos, ptype


def rates_with_slabs(features, n_threads: int, wide: bool = False):
    """(slab table, (ace, arho, viscdt) by particle id) with the slabs cut for ``n_threads``
    threads (the cut's arithmetic runs for that many threads on the cores there are)."""
    pos, ptype = block(features.dim, wide=wide)
    n = len(pos)
    rng = np.random.default_rng(2)
    vel = rng.normal(0.0, 0.3, (n, 3))
    rho = RHO0 * (1 + rng.uniform(-0.01, 0.01, n))
    cfg = cfg_for(features)
    st = make_state(cfg, pos, vel, rho, np.full(n, RHO0 * 0.02**features.dim), ptype,
                    np.ones(n, np.uint16), np.arange(n, dtype=np.uint32))
    stp = make_stepper(st)
    stp.sort(st)
    val, acc, slabs, quiet = stp.pair_work.rows(st)
    row_work = np.zeros(st.grid[1] * st.grid[2])
    pair_work_by_row(st.n, st.work["cell_begin"], st.ptype, st.grid, CELLS_PER_SUPPORT,
                     n_threads, acc.reshape(-1).view(np.int64), row_work, quiet)
    slab_bounds(st.grid, CELLS_PER_SUPPORT, n_threads, row_work, slabs)
    a = st.arrays
    stp.interact(st.n, a["pos"], a["vel"], a["rho"], a["press"], a["mass"], a["ptype"],
                 NO_PHASE, st.work["cell_begin"], st.grid, st.cst, NO_PHASE_CONSTANTS, a["ace"],
                 a["arho"], a["viscdt"], val, acc, slabs, quiet)
    inv = np.argsort(st.idp[:n])
    return slabs.copy(), [a[k][:n][inv].copy() for k in ("ace", "arho", "viscdt")]


@pytest.mark.parametrize(("dim", "wide"), [(2, False), (3, False), (3, True)])
@pytest.mark.parametrize("ddt", [DensityDT.NONE, DensityDT.MOLTENI, DensityDT.FOURTAKAS,
                                 DensityDT.FOURTAKAS_FULL])
def test_slabs_give_the_rates_of_one_slab(dim, wide, ddt):
    f = Features(dim=dim, density_diffusion=ddt)
    one, ref = rates_with_slabs(f, 1, wide)
    assert one[0] == 1
    for nt in (2, 3, 4):
        slabs, got = rates_with_slabs(f, nt, wide)
        assert slabs[0] >= 2  # the block is large enough to be cut
        # the tall blocks are cut by rows of cells, the shallow wide one across y
        assert (slabs[1] > 1) == wide
        for r, g in zip(ref, got, strict=True):
            scale = np.abs(r).max()
            assert np.abs(g - r).max() <= 1e-12 * scale


def written_rows(slabs: np.ndarray, grid: np.ndarray, nc: int) -> list[set[int]]:
    """Each slab's rows of cells, and those its particles' pairs can write to: the pair loop's
    forward stencil from row (cz, cy) reaches (cz, cy..cy+nc) and (cz+1..cz+nc, cy-nc..cy+nc)."""
    ncy, ncz = int(grid[1]), int(grid[2])
    s, n_seg, seg_rows = int(slabs[0]), int(slabs[1]), int(slabs[2])
    b = slabs[SLAB_HEADER:SLAB_HEADER + s + 1]
    out = []
    for k in range(s):
        rows = set()
        for seg in range(n_seg):
            for r in range(seg * seg_rows + b[k], seg * seg_rows + b[k + 1]):
                cz, cy = divmod(r, ncy)
                for zz in range(cz, min(cz + nc + 1, ncz)):
                    lo = cy if zz == cz else max(cy - nc, 0)
                    rows.update(zz * ncy + yy for yy in range(lo, min(cy + nc + 1, ncy)))
        out.append(rows)
    return out


@pytest.mark.parametrize("seed", range(8))
def test_slabs_of_one_colour_never_write_to_one_particle(seed):
    rng = np.random.default_rng(seed)
    dim = 2 if seed % 2 == 0 else 3
    ncx = int(rng.integers(2, 9))
    ncy = 1 if dim == 2 else int(rng.integers(1, 30))
    ncz = int(rng.integers(3, 60 if dim == 2 else 12))
    counts = rng.integers(0, 12, ncx * ncy * ncz)
    counts[rng.random(counts.size) < 0.3] = 0  # empty cells and rows
    cell_begin = np.r_[0, np.cumsum(counts), counts.sum()].astype(np.int64)
    n = int(counts.sum())
    ptype = (rng.random(n) < 0.6).astype(np.uint8)
    grid = np.array([ncx, ncy, ncz], np.int64)
    nrows = ncy * ncz
    for nt in (1, 2, 3, 8):
        row_work = np.zeros(nrows)
        pair_work_by_row(n, cell_begin, ptype, grid, CELLS_PER_SUPPORT, nt,
                         np.zeros(n + 1, np.int64), row_work, np.zeros(0, np.uint8))
        slabs = np.zeros(256 + SLAB_HEADER + 1, np.int64)
        slab_bounds(grid, CELLS_PER_SUPPORT, nt, row_work, slabs)
        s = int(slabs[0])
        assert 1 <= s <= max(1, 2 * nt)
        if nt == 1:
            assert s == 1
        units = ncy if slabs[1] > 1 else nrows
        b = slabs[SLAB_HEADER:SLAB_HEADER + s + 1]
        assert b[0] == 0 and b[-1] == units and np.all(np.diff(b) > 0)
        owned = written_rows(np.r_[s, slabs[1:SLAB_HEADER], b], grid, 0)
        assert sorted(set().union(*owned)) == list(range(nrows))  # every row in one slab
        assert sum(len(o) for o in owned) == nrows
        writes = written_rows(np.r_[s, slabs[1:SLAB_HEADER], b], grid, CELLS_PER_SUPPORT)
        for k in range(s):
            for k2 in range(k + 2, s, 2):
                assert not writes[k] & writes[k2], (nt, k, k2)


def test_pair_work_by_row_counts_the_stencil():
    """The 3-D estimate against a direct count: one fluid particle in each cell of a 5 x 5 x 5
    block of cells."""
    grid = np.array([5, 5, 5], np.int64)
    counts = np.ones(125, np.int64)
    cell_begin = np.r_[0, np.cumsum(counts), 125].astype(np.int64)
    ptype = np.ones(125, np.uint8)
    row_work = np.zeros(25)
    pair_work_by_row(125, cell_begin, ptype, grid, CELLS_PER_SUPPORT, 2,
                     np.zeros(126, np.int64), row_work, np.zeros(0, np.uint8))
    # row (cz 0, cy 0): cells cx 0..4, each meeting the rest of its row (x within 2, itself
    # included) and rows cy 1, 2 of plane 0 and cy 0..2 of planes 1, 2 (x within 2)
    want = 0.0
    for cx in range(5):
        win = min(cx + 2, 4) - max(cx - 2, 0) + 1
        nn = (min(cx + 2, 4) - cx + 1) + 2 * win + 2 * 3 * win
        want += nn + 0.25 * nn
    assert row_work[0] == pytest.approx(want)


def test_quiet_walls_change_no_rate():
    """3-D: the walls the pair loop skips (no fluid in their forward stencil) are the ones
    with no pair to evaluate. A floor four times the block's width and a wall column away from
    the water: the rates with the skip equal those without it, bit for bit."""
    pos, ptype = block(3)
    dp = 0.02
    far = np.stack(np.meshgrid(np.arange(-8, 16) * dp, np.arange(-8, 16) * dp, [0.0],
                               indexing="ij"), -1).reshape(-1, 3)
    far = far[(far[:, 0] < 0) | (far[:, 0] > 6.5 * dp) | (far[:, 1] < 0) | (far[:, 1] > 6.5 * dp)]
    column = np.stack(np.meshgrid([0.4], [0.0, dp], np.arange(12) * dp, indexing="ij"),
                      -1).reshape(-1, 3)
    pos = np.vstack([pos, far, column])
    ptype = np.r_[ptype, np.zeros(len(far) + len(column), np.uint8)]
    n = len(pos)
    rng = np.random.default_rng(3)
    vel = rng.normal(0.0, 0.3, (n, 3))
    rho = RHO0 * (1 + rng.uniform(-0.01, 0.01, n))
    st = make_state(cfg_for(Features(dim=3)), pos, vel, rho, np.full(n, RHO0 * dp**3), ptype,
                    np.ones(n, np.uint16), np.arange(n, dtype=np.uint32))
    stp = make_stepper(st)
    stp.sort(st)
    val, acc, slabs, quiet = stp.pair_work.rows(st)
    a = st.arrays
    got = {}
    for skip in (True, False):
        stp.pair_work.cut_slabs(st)
        if not skip:
            quiet[:] = 0
        else:
            assert quiet[:n].sum() > len(column)  # the column and most of the far floor
            assert np.all(a["ptype"][:n][quiet[:n] == 1] == 0)  # walls only
        stp.forces(st)
        got[skip] = [a[k][:n].copy() for k in ("ace", "arho", "viscdt")]
    for g, r in zip(got[True], got[False], strict=True):
        assert np.array_equal(g, r)


def test_pair_work_by_row_refuses_too_small_arrays():
    grid = np.array([2, 2, 2], np.int64)
    cell_begin = np.r_[0, np.arange(1, 9), 8].astype(np.int64)
    ptype = np.ones(8, np.uint8)
    ok = dict(fluid_before=np.zeros(9, np.int64), row_work=np.zeros(4),
              quiet=np.zeros(8, np.uint8))
    pair_work_by_row(8, cell_begin, ptype, grid, CELLS_PER_SUPPORT, 1, *ok.values())
    for key, short in (("fluid_before", np.zeros(8, np.int64)), ("row_work", np.zeros(3)),
                       ("quiet", np.zeros(7, np.uint8))):
        bad = {**ok, key: short}
        with pytest.raises(ValueError, match="too small"):
            pair_work_by_row(8, cell_begin, ptype, grid, CELLS_PER_SUPPORT, 1, *bad.values())
