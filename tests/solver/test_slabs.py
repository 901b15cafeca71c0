"""The once-per-pair loop's slabs (``solver.neighbours.slab_bounds``, ``solver.interact``).

Each pair is evaluated once and added to both particles; threads take slabs of z-planes in two
colours. Checked here: the slabs obey the rule that makes the colours safe (every slab spans
at least the stencil's reach of planes), and cutting the particles into any number of slabs
gives the same rates as one slab, in 2-D and 3-D, with walls and all density-diffusion forms
(a pair lost or counted twice at a slab edge would change them by a whole pair's term).
"""

import numpy as np
import pytest
from test_terms import RHO0, cfg_for

from solver.assemble import make_stepper
from solver.features import DensityDT, Features
from solver.layout import CELLS_PER_SUPPORT, NO_PHASE, NO_PHASE_CONSTANTS
from solver.neighbours import slab_bounds
from solver.state import make_state


def block(dim: int, seed: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """A jittered block of fluid (positions as (n, 3) rows) on a floor of wall particles."""
    rng = np.random.default_rng(seed)
    dp = 0.02
    m = 16 if dim == 2 else 7
    ax = [np.arange(m) * dp] * dim
    grid = np.stack(np.meshgrid(*ax, indexing="ij"), -1).reshape(-1, dim)
    fluid = grid + rng.uniform(-0.2, 0.2, grid.shape) * dp
    fluid[:, -1] += 2 * dp
    floor = grid[grid[:, -1] < 2.5 * dp]
    pos = np.vstack([fluid, floor])
    ptype = np.r_[np.ones(len(fluid)), np.zeros(len(floor))].astype(np.uint8)
    if dim == 2:
        pos = np.column_stack([pos[:, 0], np.zeros(len(pos)), pos[:, 1]])
    return pos, ptype


def rates_with_slabs(features, n_threads: int):
    """(ace, arho, viscdt) by particle id with the slabs cut for ``n_threads`` threads."""
    pos, ptype = block(features.dim)
    n = len(pos)
    rng = np.random.default_rng(2)
    vel = rng.normal(0.0, 0.3, (n, 3))
    rho = RHO0 * (1 + rng.uniform(-0.01, 0.01, n))
    cfg = cfg_for(features)
    st = make_state(cfg, pos, vel, rho, np.full(n, RHO0 * 0.02**features.dim), ptype,
                    np.ones(n, np.uint16), np.arange(n, dtype=np.uint32))
    stp = make_stepper(st)
    stp.sort(st)
    val, acc, slabs = stp.pair_work.rows(st)
    slab_bounds(st.n, st.work["cell_begin"], st.ptype, st.grid, CELLS_PER_SUPPORT, n_threads,
                slabs)
    a = st.arrays
    stp.interact(st.n, a["pos"], a["vel"], a["rho"], a["press"], a["mass"], a["ptype"],
                 NO_PHASE, st.work["cell_begin"], st.grid, st.cst, NO_PHASE_CONSTANTS, a["ace"],
                 a["arho"], a["viscdt"], val, acc, slabs)
    inv = np.argsort(st.idp[:n])
    return int(slabs[0]), [a[k][:n][inv].copy() for k in ("ace", "arho", "viscdt")]


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("ddt", [DensityDT.NONE, DensityDT.MOLTENI, DensityDT.FOURTAKAS,
                                 DensityDT.FOURTAKAS_FULL])
def test_slabs_give_the_rates_of_one_slab(dim, ddt):
    f = Features(dim=dim, density_diffusion=ddt)
    n_one, ref = rates_with_slabs(f, 1)
    assert n_one == 1
    for nt in (2, 3, 4):
        n_slabs, got = rates_with_slabs(f, nt)
        assert n_slabs >= 2  # the block is tall enough to be cut
        for r, g in zip(ref, got, strict=True):
            scale = np.abs(r).max()
            assert np.abs(g - r).max() <= 1e-12 * scale


@pytest.mark.parametrize("seed", range(6))
def test_slab_bounds_keep_every_slab_thick_enough(seed):
    rng = np.random.default_rng(seed)
    ncx, ncz = 5, int(rng.integers(3, 60))
    counts = rng.integers(0, 30, ncx * ncz)
    counts[rng.random(counts.size) < 0.3] = 0  # empty cells and planes
    cell_begin = np.r_[0, np.cumsum(counts), counts.sum()].astype(np.int64)
    n = int(counts.sum())
    ptype = (rng.random(n) < 0.6).astype(np.uint8)
    grid = np.array([ncx, 1, ncz], np.int64)
    for nt in (1, 2, 3, 8):
        slabs = np.zeros(258, np.int64)
        slab_bounds(n, cell_begin, ptype, grid, CELLS_PER_SUPPORT, nt, slabs)
        s = int(slabs[0])
        b = slabs[1:s + 2]
        assert 1 <= s <= max(1, 2 * nt)
        assert b[0] == 0 and b[-1] == ncz
        assert np.all(np.diff(b) >= min(CELLS_PER_SUPPORT, ncz))
        if nt == 1:
            assert s == 1
