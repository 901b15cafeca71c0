"""Only the physics a case calls for: feature set, compiled code and state layout."""

import json
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import numba
import numpy as np
import pytest

from solver.assemble import kernels_for, required_arrays
from solver.features import (
    DensityDT,
    FeatureError,
    Features,
    StepAlgorithm,
    ViscoTreatment,
)
from solver.interact import FASTMATH
from solver.layout import pair_row_width

ROOT = Path(__file__).resolve().parents[2]


def test_features_hashable_and_normalised():
    a = Features(dim=2, density_diffusion=2)
    b = Features(dim=2, density_diffusion=DensityDT.FOURTAKAS)
    assert a == b and hash(a) == hash(b)
    assert kernels_for(a) is kernels_for(b)
    assert a.as_dict()["density_diffusion"] == "fourtakas"
    json.dumps(a.as_dict())


@pytest.mark.parametrize("kw, msg", [
    ({"dim": 1}, "dim"), ({"dim": 2, "precision": 16}, "precision"),
    ({"dim": 2, "density_diffusion": 7}, "density_diffusion"),
    ({"dim": 2, "viscosity": ViscoTreatment.LAMINAR_SPS}, "SPS"),
])
def test_unsupported_features_are_clear_errors(kw, msg):
    with pytest.raises(FeatureError, match=msg):
        Features(**kw)


def _fresh_ir(features):
    """LLVM IR of the interaction kernel compiled now (the disk-cached one can't be inspected)."""
    k = kernels_for(features).interact
    # Unoptimised (LLVM -O0), so that the IR grows with the code compiled in: the optimiser
    # unrolls and vectorises each variant differently. Numba prunes the disabled branches
    # itself, before LLVM.
    saved = numba.config.OPT
    numba.config.OPT = 0
    fresh = numba.njit(parallel=True, fastmath=set(FASTMATH), error_model="numpy")(k.py_func)
    n = 2
    args = (n, np.zeros((n, features.dim)), np.zeros((n, features.dim)), np.ones(n), np.zeros(n),
            np.ones(n), np.ones(n, np.uint8), np.zeros(n, np.uint8), np.zeros(4, np.int64),
            np.ones(3, np.int64), np.ones(40), np.ones(16), np.zeros((n, features.dim)),
            np.zeros(n), np.zeros(n), np.zeros((n, pair_row_width(features.dim, False))),
            np.zeros((2, n)), np.array([1, 1, 0, 0, 1]),  # PairWork rows: one slab
            np.zeros(n, np.uint8))
    try:
        fresh(*args)
    finally:
        numba.config.OPT = saved
    return "".join(fresh.inspect_llvm().values())


def _flops(ir: str) -> int:
    """Floating-point arithmetic instructions in LLVM IR (the code a term adds)."""
    return len(re.findall(r"= (?:fadd|fsub|fmul|fdiv)\b", ir))


@pytest.mark.long  # 33 s on a 2-core machine at load 2.5: run by .ci/run's second step
def test_disabled_density_diffusion_is_not_compiled():
    ir_none = _fresh_ir(Features(dim=2))
    ir_molteni = _fresh_ir(Features(dim=2, density_diffusion=DensityDT.MOLTENI))
    ir_fourtakas = _fresh_ir(Features(dim=2, density_diffusion=DensityDT.FOURTAKAS))
    assert _flops(ir_none) < _flops(ir_molteni) < _flops(ir_fourtakas)
    # No pow() in any pair loop: Fourtakas' hydrostatic part is a series (solver.terms).
    for ir in (ir_none, ir_molteni, ir_fourtakas):
        assert not re.search(r"pow", ir)


def test_state_layout_follows_integrator():
    verlet = required_arrays(Features(dim=2, integrator=StepAlgorithm.VERLET))
    sym = required_arrays(Features(dim=2, integrator=StepAlgorithm.SYMPLECTIC))
    assert {"vel_m1", "rho_m1"} <= set(verlet) and not {"pos_pre", "vel_pre"} & set(verlet)
    assert {"pos_pre", "vel_pre", "rho_pre"} <= set(sym) and "vel_m1" not in sym


def test_state_layout_has_phase_only_when_two_phase():
    from solver.features import TwoPhaseModel

    assert "phase" not in required_arrays(Features(dim=2))
    assert "phase" in required_arrays(Features(dim=2, two_phase=TwoPhaseModel.MOKOS2015))


def test_kernels_load_from_disk_cache_in_a_new_process():
    code = textwrap.dedent("""
        import json, sys
        sys.path.insert(0, "tests/solver")
        import numpy as np
        from test_terms import rates, TWO_POS
        from solver.features import Features
        from solver.assemble import kernels_for
        f = Features(dim=2)
        rates(f, TWO_POS, np.zeros((2, 3)), [1000.0, 1000.0], [1, 1])
        s = kernels_for(f).interact.stats
        print(json.dumps([s.cache_hits and sum(s.cache_hits.values()),
                          s.cache_misses and sum(s.cache_misses.values())]))
    """)
    out = None
    for _ in range(2):
        res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                             check=True, cwd=ROOT)
        out = json.loads(res.stdout.strip().splitlines()[-1])
    hits, misses = out
    assert hits and hits > 0 and not misses


def test_pair_loop_refuses_too_small_work_arrays():
    """The pair loop reads and writes without bounds checks: work arrays with a row too few
    (an earlier PairWork layout) are refused instead of written past their end."""
    k = kernels_for(Features(dim=2)).interact
    n = 2
    args = [n, np.zeros((n, 2)), np.zeros((n, 2)), np.ones(n), np.zeros(n), np.ones(n),
            np.ones(n, np.uint8), np.zeros(0, np.uint8), np.zeros(4, np.int64),
            np.ones(3, np.int64), np.ones(40), np.ones(16), np.zeros((n, 2)), np.zeros(n),
            np.zeros(n), np.zeros((n, 2 + 3)), np.zeros((2, n)), np.array([1, 1, 0, 0, 1]),
            np.zeros(0, np.uint8)]
    with pytest.raises(ValueError, match="pair work arrays too small"):
        k(*args)
    # 3-D: the rows wide enough, the quiet flags (one a particle) missing
    k3 = kernels_for(Features(dim=3)).interact
    args3 = [n, np.zeros((n, 3)), np.zeros((n, 3)), np.ones(n), np.zeros(n), np.ones(n),
             np.ones(n, np.uint8), np.zeros(0, np.uint8), np.zeros(4, np.int64),
             np.ones(3, np.int64), np.ones(40), np.ones(16), np.zeros((n, 3)), np.zeros(n),
             np.zeros(n), np.zeros((n, pair_row_width(3, False))), np.zeros((2, n)),
             np.array([1, 1, 0, 0, 1]), np.zeros(0, np.uint8)]
    with pytest.raises(ValueError, match="pair work arrays too small"):
        k3(*args3)
