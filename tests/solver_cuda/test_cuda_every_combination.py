"""Every feature combination the GPU path accepts agrees with the CPU backend (issue 14).

The accepted set (``solver.cuda_stepper.check_features``): dimension 2 or 3, Wendland or
cubic kernel (the cubic with or without the tensile correction), Verlet or Symplectic,
artificial or laminar viscosity, the four DensityDT variants, precision 64 or 32, with and
without inlet/outlet zones: 2 x 3 x 2 x 2 x 4 x 2 x 2 = 384 combinations, all run here, one
step each (sort, zone exchange and imposition, EOS, pair forces, time step, update, zone
motion; test_cuda_backend.py and test_cuda_zones.py run more steps on a covering subset).

Cases (cuda_cases.py): without zones the jittered tank (2-D 84 particles, 3-D 148); with
zones the channel (2-D, 109) and the tray (3-D) with their buffers moved just past the zone
planes, so that in that one step buffer particles become fluid and are replaced, outlet buffer
particles are removed and fluid enters a buffer.

The reference is the CPU stepper with the CPU pair kernel's own Python source
(``make_interact(...).py_func``; every other CPU stage compiled, as in a run): compiling a
CPU pair kernel for each of the 384 combinations would take hours on CI's two cores, whereas
the source runs in about a second here. test_cuda_backend.py and test_cuda_zones.py compare
with the compiled CPU kernels. Tolerances are those of test_cuda_backend.py (relative to each
field's largest magnitude: 1e-12 in float64, 2e-5 in float32).
"""

import numpy as np
import pytest
from cuda_cases import by_id, channel_case, reference_stepper, tank_case, tray_case, zone_state
from numba import cuda

from solver.features import DensityDT, Features, Kernel, StepAlgorithm, ViscoTreatment

pytestmark = pytest.mark.skipif(not cuda.is_available(),
                                reason="no CUDA GPU and NUMBA_ENABLE_CUDASIM is 0")

RTOL = {64: 1e-12, 32: 2e-5}
FIELDS = ("pos", "vel", "rho", "ace", "arho", "viscdt")
W, C = Kernel.WENDLAND, Kernel.CUBIC

#: (dim, kernel, tensile, integrator, viscosity, density diffusion, precision, zones)
EVERY = [(dim, k, t, i, v, d, p, z) for z in (False, True) for dim in (2, 3)
         for k, t in ((W, False), (C, False), (C, True))
         for i in StepAlgorithm for v in (ViscoTreatment.ARTIFICIAL, ViscoTreatment.LAMINAR)
         for d in DensityDT for p in (64, 32)]


def _name(combo) -> str:
    *core, zones = combo
    return "-".join(str(getattr(v, "name", v)) for v in core) + ("-zones" if zones else "")


@pytest.fixture(scope="module")
def zone_cases(tmp_path_factory):
    return {2: channel_case(tmp_path_factory.mktemp("every_channel")),
            3: tray_case(tmp_path_factory.mktemp("every_tray"))}


def _state(combo, zone_cases):
    from solver.state import make_state

    dim, kernel, tensile, integrator, visco, ddt, precision, zones = combo
    feats = dict(kernel=kernel, tensile_correction=tensile, integrator=integrator,
                 viscosity=visco, density_diffusion=ddt, precision=precision)
    if zones:
        case = zone_cases[dim]
        shift = {2: 0.0105, 3: 0.0255}[dim]  # dp / 2 + dp / 40: just past the planes
        return zone_state(case, feats, shift)
    cfg, arrs = tank_case(Features(dim=dim, **feats), tiny=True)
    return make_state(cfg, *arrs)


def test_every_combination_is_accepted_by_the_gpu_path():
    from solver.cuda_stepper import check_features
    from solver.features import Inflow

    assert len(EVERY) == 384
    for *core, zones in EVERY:
        dim, kernel, tensile, integrator, visco, ddt, precision = core
        check_features(Features(dim=dim, kernel=kernel, tensile_correction=tensile,
                                integrator=integrator, viscosity=visco, density_diffusion=ddt,
                                precision=precision, inflow=Inflow(2) if zones else None))


@pytest.mark.parametrize("combo", EVERY, ids=_name)
def test_one_step_matches_the_cpu(combo, zone_cases):
    from solver.assemble import make_stepper

    precision, zones = combo[6], combo[7]
    st_c = _state(combo, zone_cases)
    st_g = _state(combo, zone_cases)
    r_c = reference_stepper(st_c).step(st_c)
    sp = make_stepper(st_g, device="gpu")
    r_g = sp.step(st_g)
    sp.sync_host(st_g)
    assert r_c.bad < 0 and r_g.bad < 0
    assert r_g.n_new_out == r_c.n_new_out
    assert r_g.dt == pytest.approx(r_c.dt, rel=RTOL[precision])
    assert st_g.n == st_c.n
    if zones:
        from solver.inflow import CREATED, ENTERED, LEFT, REMOVED

        # the events of the module docstring happened (inlet 0, outlet 1)
        c = st_c.zones.counts
        assert c[0, ENTERED] and c[0, CREATED] and c[1, REMOVED] and c[1, LEFT]
        np.testing.assert_array_equal(st_g.zones.counts, st_c.zones.counts)
        assert st_g.zones.next_id == st_c.zones.next_id and st_g.n_alloc == st_c.n_alloc
    cpu, gpu = by_id(st_c, FIELDS), by_id(st_g, FIELDS)
    np.testing.assert_array_equal(np.sort(st_g.idp[:st_g.n]), np.sort(st_c.idp[:st_c.n]))
    np.testing.assert_array_equal(gpu["ptype"], cpu["ptype"])
    for k in FIELDS:
        scale = max(np.abs(cpu[k]).max(), 1e-300)
        err = np.abs(cpu[k] - gpu[k]).max() / scale
        assert err <= RTOL[precision], f"{k}: relative difference {err:.3g}"
