"""Slot layouts and codes shared by every solver kernel: the bottom layer of ``solver/``.

Nothing here imports another solver module, so every kernel module (CPU or GPU) can read the
same slots without an import cycle. Renumbering a slot changes this file, whose bytes are part
of every compiled kernel's cache key (``solver.assemble.SOURCE_KEY``), so no stale cached
kernel survives it.
"""

from __future__ import annotations

import numpy as np

# Index of each physical constant in the float64 ``cst`` array handed to the kernels.
C_H, C_SUPPORT2, C_AK, C_BK, C_C0, C_B, C_RHO0, C_GAMMA, C_ETA2 = range(9)
C_VISCO, C_VISCO_BOUND, C_DDTKH, C_DDTGZ, C_TENSILE_ODW = range(9, 14)
C_RHOPOUT_MIN, C_RHOPOUT_MAX, C_CELL_INV = range(14, 17)
C_GRAV = 17  # 3 slots: gravity in internal components (2-D: x, z, unused)
C_ORIGIN = 20  # 3 slots: grid origin
C_DOMAIN_MIN = 23  # 3 slots
C_DOMAIN_MAX = 26  # 3 slots
N_CONSTANTS = 29

# Index of each per-phase constant in the float64 ``pcst`` array of a two-phase run (2 slots
# each: water, air; filled by ``solver.multiphase.phase_constants``).
P_RHO0, P_B, P_GAMMA, P_C0, P_DDTGZ, P_RHOMIN, P_RHOMAX = 0, 2, 4, 6, 8, 10, 12
P_CHI, P_BETA = 14, 15
N_PHASE_CONSTANTS = 16
#: ``phase`` and ``pcst`` arguments of a single-phase run (read by no compiled branch)
NO_PHASE = np.zeros(0, dtype=np.uint8)
NO_PHASE_CONSTANTS = np.zeros(N_PHASE_CONSTANTS, dtype=np.float64)

#: Cells per kernel support 2h: 1 gives cells of 2h (3 x 3 neighbour cells in 2-D), 2 gives
#: cells of h (5 x 5), which checks fewer candidate pairs (DualSPHysics' -cellmode:half).
CELLS_PER_SUPPORT = 2

# Particle types (``ptype``): fixed boundary, fluid, inlet/outlet buffer (solver.inflow).
BOUND = 0
FLUID = 1
BUFFER = 3

# ``outflag`` codes: 1 out of the domain, 2 density outside RhopOut, 3 removed by a zone
# (solver.inflow); 254 a boundary particle whose density left RhopOut and 255 a non-finite
# value are divergence (the run stops).
OUT_POSITION = 1
OUT_DENSITY = 2
OUT_ZONE = 3
DIVERGED_BOUNDARY = 254
DIVERGED_NONFINITE = 255
OUT_REASONS = {OUT_POSITION: "position", OUT_DENSITY: "density"}

#: Arrays carried from step to step (re-ordered by the cell sort); the others are rewritten
#: every step.
PERSISTENT = ("pos", "vel", "rho", "mass", "ptype", "mk", "idp", "vel_m1", "rho_m1", "phase",
              "zone")


def pair_row_start(dim: int, f32: bool) -> int:
    """Column of the velocity in a ``pair_val`` row: float64 rows start with the position."""
    return 0 if f32 else dim


def pair_row_width(dim: int, f32: bool) -> int:
    """Columns of a ``pair_val`` row (``solver.stepper.PairWork``)."""
    return pair_row_start(dim, f32) + dim + 4

#: Header of the pair loop's slab table (``solver.stepper.PairWork.slabs``, cut by
#: ``solver.neighbours.slab_bounds``): the slab count, the segments of a slab and the rows of
#: cells between two segments; the slabs' bounds follow.
SLAB_HEADER = 3
