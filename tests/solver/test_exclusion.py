"""Exclusion rules after an update (``solver.exclusion``), for every kind of particle fate.

The rules are DualSPHysics' (``JSphCpu::ComputeVerlet``: a fluid particle out of the domain
or of RhopOut is excluded; a non-finite value means divergence). The CPU integrators decide
the common case, a particle that stays, with ``fluid_stays`` (one chain of comparisons) and
only then apply the full rules of ``flag_fluid``: each fate below is checked for the plain
Python functions and for the compiled ones the CPU integrators call (``solver.cpu_terms``).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from numba import njit

from solver import cpu_terms, exclusion
from solver import layout as lay
from solver.layout import DIVERGED_NONFINITE, OUT_DENSITY, OUT_POSITION

CASES = [
    # (position x, z; density; expected flag)
    ((0.5, 0.5), 1000.0, 0),
    ((0.0, 1.0), 700.0, 0),  # on the domain's and RhopOut's limits: stays
    ((1.0, 0.0), 1300.0, 0),
    ((1.2, 0.5), 1000.0, OUT_POSITION),
    ((0.5, -0.1), 1000.0, OUT_POSITION),
    ((0.5, 0.5), 1300.5, OUT_DENSITY),
    ((0.5, 0.5), 650.0, OUT_DENSITY),
    ((1.2, 0.5), 2000.0, OUT_POSITION),  # the position is decided first
    ((0.5, 0.5), math.nan, DIVERGED_NONFINITE),
    ((math.nan, 0.5), 1000.0, DIVERGED_NONFINITE),
    ((0.5, math.inf), 1000.0, DIVERGED_NONFINITE),
    ((-math.inf, 0.5), 2000.0, DIVERGED_NONFINITE),
]


def _constants() -> np.ndarray:
    cst = np.zeros(lay.N_CONSTANTS)
    cst[lay.C_DOMAIN_MIN:lay.C_DOMAIN_MIN + 3] = 0.0
    cst[lay.C_DOMAIN_MAX:lay.C_DOMAIN_MAX + 3] = 1.0
    cst[lay.C_RHOPOUT_MIN] = 700.0
    cst[lay.C_RHOPOUT_MAX] = 1300.0
    return cst


@njit
def _compiled(i, pos, rho, cst, outflag):
    cpu_terms.flag_fluid(i, pos, rho, cst, outflag)


@pytest.mark.parametrize("flag", [exclusion.flag_fluid, _compiled], ids=["python", "compiled"])
@pytest.mark.parametrize(("xz", "rho", "expected"), CASES)
def test_fluid_particle_fates(flag, xz, rho, expected):
    pos = np.array([[0.5, 0.5], list(xz)])
    outflag = np.zeros(2, dtype=np.uint8)
    flag(1, pos, rho, _constants(), outflag)
    assert outflag[1] == expected and outflag[0] == 0


@njit
def _compiled_stays(i, pos, rho, cst):
    return cpu_terms.fluid_stays(i, pos.shape[1], pos, rho, cst)


def _python_stays(i, pos, rho, cst):
    return exclusion.fluid_stays(i, pos.shape[1], pos, rho, cst)


@pytest.mark.parametrize("stays", [_python_stays, _compiled_stays], ids=["python", "compiled"])
@pytest.mark.parametrize(("xz", "rho", "expected"), CASES)
def test_fast_test_passes_exactly_the_particles_that_stay(stays, xz, rho, expected):
    pos = np.array([[0.5, 0.5], list(xz)])
    assert bool(stays(1, pos, rho, _constants())) == (expected == 0)


@pytest.mark.parametrize("stays", [_python_stays, _compiled_stays], ids=["python", "compiled"])
@pytest.mark.parametrize(("y", "expected"), [(0.5, True), (1.0, True), (1.01, False),
                                             (-0.01, False), (math.nan, False)])
def test_fast_test_in_3d_checks_y(stays, y, expected):
    pos = np.array([[0.5, y, 0.5]])
    assert bool(stays(0, pos, 1000.0, _constants())) == expected
