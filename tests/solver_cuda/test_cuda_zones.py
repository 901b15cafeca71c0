"""Inlet/outlet zones on the GPU backend (solver.cuda_inflow) against the CPU (solver.inflow).

Under Numba's CUDA simulator (tests/conftest.py), on the tiny zone cases of cuda_cases.py: the
channel template (2-D, 109 particles) and a 3-D tray with the same two zones (180 particles),
between them every velocity, density and zsurf mode of the zones, refilling 0 and 1 and
inputtreatment 1 and 2. The buffers and the fluid in front of the outlet are moved along +x
(cuda_cases.zone_state) so that buffer particles cross the inlet plane (conversion to fluid,
a spawned replacement), outlet buffer particles are removed and fluid enters the outlet's
buffer: in float64 by 8 mm, so that these events come from the flow within 12 steps; else just
past the planes, so that they happen in the first of 2 steps (float32 rounding differences
grow with the steps: in the channel case after 2 steps the largest is 1.3e-5 of max |ace|,
after 3 steps 2.4e-5, over the float32 tolerance, which test_cuda_backend.py measures for its
3 steps). The particle arrays start without spare room, so both backends grow them in the
first step.

The reference is the CPU backend (the zones' physics is checked against the imposed discharge
by tests/solver/test_inflow_channel.py). Compared: the particle count, the ids (spawned ones
are numbered in the order of their parents' ids on both), ptype and zone per id, every zone
counter, zsurf, the array growth and the fields per id within the tolerances of
test_cuda_backend.py (relative to each field's largest magnitude: 1e-12 in float64, 2e-5 in
float32).
"""

import json

import numpy as np
import pytest
from cuda_cases import by_id, channel_case, tray_case, zone_state
from numba import cuda

from solver.features import DensityDT, Kernel, StepAlgorithm, ViscoTreatment

pytestmark = pytest.mark.skipif(not cuda.is_available(),
                                reason="no CUDA GPU and NUMBA_ENABLE_CUDASIM is 0")

RTOL = {64: 1e-12, 32: 2e-5}
FIELDS = ("pos", "vel", "rho", "ace", "arho", "viscdt")


@pytest.fixture(scope="module")
def cases(tmp_path_factory):
    return {"channel": channel_case(tmp_path_factory.mktemp("gpu_channel")),
            "tray": tray_case(tmp_path_factory.mktemp("gpu_tray"))}


def run(case_dir, features, shift, steps, device):
    from solver.assemble import make_stepper

    st = zone_state(case_dir, features, shift)
    sp = make_stepper(st, device=device)
    dts = []
    for _ in range(steps):
        r = sp.step(st)
        assert r.bad < 0 and r.n_new_out == 0
        st.time += r.dt
        dts.append(r.dt)
    sp.sync_host(st)
    return st, by_id(st, FIELDS), np.array(dts)


def assert_same_run(st_c, cpu, dt_c, st_g, gpu, dt_g, prec):
    """Everything the module docstring lists agrees (the zone events happened)."""
    from solver.inflow import CREATED, ENTERED, LEFT, REMOVED

    counts = st_c.zones.counts
    # the events the case was set up for all happened (inlet 0, outlet 1)
    assert counts[0, ENTERED] > 0 and counts[0, CREATED] > 0
    assert counts[1, REMOVED] > 0 and counts[1, LEFT] > 0
    assert st_c.zones.resizes == 1
    np.testing.assert_array_equal(st_g.zones.counts, counts)
    assert st_g.zones.next_id == st_c.zones.next_id
    assert st_g.zones.resizes == 1 and st_g.n_alloc == st_c.n_alloc
    assert st_g.zones.log == st_c.zones.log
    np.testing.assert_allclose(st_g.zones.zsurf, st_c.zones.zsurf, rtol=RTOL[prec])
    assert st_c.n == st_g.n
    np.testing.assert_array_equal(np.sort(st_g.idp[:st_g.n]), np.sort(st_c.idp[:st_c.n]))
    np.testing.assert_array_equal(gpu["ptype"], cpu["ptype"])
    np.testing.assert_array_equal(gpu["zone"], cpu["zone"])
    np.testing.assert_allclose(dt_g, dt_c, rtol=RTOL[prec])
    for k in FIELDS:
        scale = max(np.abs(cpu[k]).max(), 1e-300)
        err = np.abs(cpu[k] - gpu[k]).max() / scale
        assert err <= RTOL[prec], f"{k}: relative difference {err:.3g}"


F32 = dict(kernel=Kernel.CUBIC, tensile_correction=True, integrator=StepAlgorithm.SYMPLECTIC,
           viscosity=ViscoTreatment.LAMINAR, density_diffusion=DensityDT.FOURTAKAS_FULL,
           precision=32)
#: name -> (case, features replaced in the case's, shift [m], steps); the cases' own features:
#: Wendland, Verlet, artificial viscosity, Fourtakas, float64
VARIANTS = {
    "channel": ("channel", {}, 0.008, 12),
    "channel-symplectic-f32": ("channel", F32, 0.0105, 2),
    "tray": ("tray", {}, 0.0255, 2),
    "tray-symplectic-f32": ("tray", F32, 0.0255, 2),
}


@pytest.mark.parametrize("variant", sorted(VARIANTS))
def test_zones_on_the_gpu_match_the_cpu(cases, variant):
    case, features, shift, steps = VARIANTS[variant]
    prec = features.get("precision", 64)
    cpu = run(cases[case], features, shift, steps, "cpu")
    gpu = run(cases[case], features, shift, steps, "gpu")
    assert_same_run(*cpu, *gpu, prec)


def test_sphrun_gpu_with_zones_reports_the_cpu_balance(cases, tmp_path):
    """``sphrun --gpu`` on the channel: the run's zone balance (run.json) and Run.csv's zone
    columns are those of the CPU run."""
    from solver.cli import main as sphrun

    args = ["--tmax", "0.004", "--tout", "0.002", "--quiet"]
    res = {}
    for device in ("cpu", "gpu"):
        out = tmp_path / device
        out.mkdir()
        for p in cases["channel"].iterdir():
            if p.is_file():
                (out / p.name).write_bytes(p.read_bytes())
        assert sphrun([str(out), f"--{device}", *args]) == 0
        summary = json.loads((out / "run.json").read_text())
        rows = (out / "Run.csv").read_text().splitlines()
        res[device] = (summary, [r.split(",")[-7:] for r in rows])
    (sc, rc), (sg, rg) = res["cpu"], res["gpu"]
    assert sg["device"] == "cuda-simulator" and sg["status"] == "finished"
    for zg, zc in zip(sg["inout"]["zones"], sc["inout"]["zones"], strict=True):
        assert zg.pop("zsurf") == pytest.approx(zc.pop("zsurf"), rel=RTOL[64])
        assert zg == zc
    assert sg["inout"]["next_id"] == sc["inout"]["next_id"]
    assert sg["particles_end"] == sc["particles_end"]
    assert rg == rc
