"""The CUDA backend (solver.cuda_*) against the CPU backend, particle by particle.

Run under Numba's CUDA simulator (``NUMBA_ENABLE_CUDASIM=1``, set by tests/conftest.py), so on
machines without a GPU; ``NUMBA_ENABLE_CUDASIM=0`` runs the same tests on a real GPU. Cases are
tiny (a few hundred particles, a few steps): the simulator runs every thread in Python.

The reference is the CPU backend itself (the physics of both is checked against published
numbers by tests/solver). The GPU sort by cell is not stable, so the two backends sum each
particle's neighbours in different orders: fields are compared per particle id, within
``RTOL`` of the field's largest magnitude: 1e-12 in float64 (a few hundred ulps of rounding
in sums of ~100 pairs over a few steps) and 2e-5 in float32 (the same count of float32 ulps,
eps 6e-8).
"""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from cuda_cases import tank_case
from numba import cuda

from solver.assemble import make_stepper
from solver.features import DensityDT, Features, Inflow, Kernel, StepAlgorithm, ViscoTreatment

pytestmark = pytest.mark.skipif(not cuda.is_available(),
                                reason="no CUDA GPU and NUMBA_ENABLE_CUDASIM is 0")

RTOL = {64: 1e-12, 32: 2e-5}
FIELDS = ("pos", "vel", "rho", "ace", "arho", "viscdt")
BIN = Path(sys.executable).parent

W, C = Kernel.WENDLAND, Kernel.CUBIC
V, S = StepAlgorithm.VERLET, StepAlgorithm.SYMPLECTIC
A, L = ViscoTreatment.ARTIFICIAL, ViscoTreatment.LAMINAR
D = DensityDT

#: Every value of every feature of the single-phase core, each at least once, in 6 runs with
#: the compiled CPU pair kernels (test_cuda_every_combination.py checks every combination):
#: (dim, kernel, tensile, integrator, viscosity, density diffusion, precision).
COVER = [
    (2, W, False, V, A, D.FOURTAKAS, 64),
    (2, C, True, S, L, D.MOLTENI, 32),
    (3, W, False, S, A, D.FOURTAKAS_FULL, 32),
    (3, C, False, V, L, D.NONE, 64),
    (2, W, False, S, L, D.FOURTAKAS_FULL, 64),
    (2, C, True, V, A, D.NONE, 32),
]


def features_of(dim, kernel, tensile, integrator, visco, ddt, precision):
    return Features(dim=dim, kernel=kernel, tensile_correction=tensile, integrator=integrator,
                    viscosity=visco, density_diffusion=ddt, precision=precision)


def run(f, device, steps, seed=1, prepare=None):
    from solver.state import make_state

    cfg, arrs = tank_case(f, seed)
    st = make_state(cfg, *arrs)
    if prepare is not None:
        prepare(st)
    sp = make_stepper(st, device=device)
    dts = []
    st.extra["excluded"] = {}  # idp -> outflag code, as the run loop records them
    for _ in range(steps):
        r = sp.step(st)
        st.time += r.dt
        st.step += 1
        dts.append(r.dt)
        assert r.bad < 0
        if r.n_new_out:  # the GPU stepper has copied the particles back
            fo = np.flatnonzero(st.outflag[:st.n])
            st.extra["excluded"].update(zip(st.idp[fo].tolist(), st.outflag[fo].tolist(),
                                            strict=True))
    sp.sync_host(st)
    order = np.argsort(st.idp[:st.n])
    fields = {k: st.arrays[k][:st.n][order].astype(np.float64) for k in FIELDS}
    return st, fields, np.array(dts)


def assert_close(cpu, gpu, precision):
    for k in FIELDS:
        scale = max(np.abs(cpu[k]).max(), 1e-300)
        err = np.abs(cpu[k] - gpu[k]).max() / scale
        assert err <= RTOL[precision], f"{k}: relative difference {err:.3g}"


@pytest.mark.parametrize("combo", COVER, ids=lambda c: "-".join(str(getattr(v, "name", v))
                                                                 for v in c))
def test_gpu_steps_match_cpu_per_particle(combo):
    """Three steps of sort, EOS, pair forces, dt and update agree with the CPU backend."""
    f = features_of(*combo)
    st_c, cpu, dt_c = run(f, "cpu", 3)
    st_g, gpu, dt_g = run(f, "gpu", 3)
    assert st_c.n == st_g.n
    np.testing.assert_array_equal(np.sort(st_c.idp[:st_c.n]), np.sort(st_g.idp[:st_g.n]))
    np.testing.assert_allclose(dt_g, dt_c, rtol=RTOL[f.precision])
    assert st_c.dt_pre == pytest.approx(st_g.dt_pre, rel=RTOL[f.precision])
    assert_close(cpu, gpu, f.precision)


def test_exclusions_match_cpu():
    """A particle thrown out of the domain and one whose density leaves RhopOut are excluded
    on the device, as on the CPU, and the active set shrinks the same way."""
    from solver.layout import OUT_DENSITY, OUT_POSITION

    f = Features(dim=2, density_diffusion=D.FOURTAKAS)

    def prepare(st):
        fl = np.flatnonzero(st.ptype == 1)
        st.pos[fl[-1], 1] = 0.495  # alone 5 mm below the domain's top, at 100 m/s upwards
        st.vel[fl[-1], 1] = 100.0
        st.rho[fl[0]] = 1400.0  # above RhopOutMax 1300
    st_c, cpu, _ = run(f, "cpu", 3, prepare=prepare)
    st_g, gpu, _ = run(f, "gpu", 3, prepare=prepare)
    assert sorted(st_c.extra["excluded"].values()) == [OUT_POSITION, OUT_DENSITY]
    assert st_g.extra["excluded"] == st_c.extra["excluded"]
    assert st_c.n == st_g.n == len(st_c.idp) - 2
    np.testing.assert_array_equal(np.sort(st_c.idp[st_c.n:]), np.sort(st_g.idp[st_g.n:]))
    assert_close(cpu, gpu, 64)


def test_refused_features_name_themselves():
    from solver.cuda_stepper import GpuError, check_features

    with pytest.raises(GpuError, match=r"two-phase.*--cpu"):
        check_features(Features(dim=2, two_phase=1))
    with pytest.raises(GpuError, match=r"two-phase"):  # two-phase zones too
        check_features(Features(dim=2, two_phase=1, inflow=Inflow(zones=2)))
    with pytest.raises(GpuError, match=r"prescribed boundary motion \(<motion>\).*--cpu"):
        check_features(Features(dim=2, motion=True))
    check_features(features_of(*COVER[1]))  # the single-phase core is accepted
    check_features(Features(dim=3, inflow=Inflow(zones=1)))  # and zones (test_cuda_zones.py)


@pytest.fixture(scope="module")
def case_dir(tmp_path_factory):
    """The dambreak2d template at dp = 0.1, rendered and built by gencase."""
    root = tmp_path_factory.mktemp("sphrun_gpu")
    subprocess.run([str(BIN / "stepsph"), "render", "dambreak2d", "-o", str(root / "def"),
                    "--set", "dp=0.1"], check=True, capture_output=True)
    (xml,) = (root / "def").glob("*_Def.xml")
    subprocess.run([str(BIN / "gencase"), str(xml), str(root / "out")], check=True,
                   capture_output=True)
    return root / "out"


def _copy(src: Path, dst: Path) -> Path:
    dst.mkdir()
    for p in src.iterdir():
        if p.is_file():
            (dst / p.name).write_bytes(p.read_bytes())
    return dst


def test_sphrun_gpu_outputs_and_cross_restarts(case_dir, tmp_path):
    """``sphrun --gpu`` writes the CPU run's files (run.json names the device); a CPU run
    continues a GPU snapshot and a GPU run a CPU snapshot, ending where a CPU run ends."""
    from solver.cli import main as sphrun
    from solver.snapshot import list_snapshots, read_snapshot

    args = ["--tout", "0.002", "--quiet"]
    cpu = _copy(case_dir, tmp_path / "cpu")
    assert sphrun([str(cpu), "--tmax", "0.004", *args]) == 0
    mixed = _copy(case_dir, tmp_path / "mixed")
    assert sphrun([str(mixed), "--gpu", "--tmax", "0.002", *args]) == 0
    summary = json.loads((mixed / "run.json").read_text())
    assert summary["device"] == "cuda-simulator" and summary["status"] == "finished"
    assert summary["device_bytes_per_particle"] > 0
    assert (mixed / "Run.csv").read_text().count("\n") == 3  # header, part 0, part 1
    assert sphrun([str(mixed), "--cpu", "--restart", "last", "--tmax", "0.004", *args]) == 0
    assert json.loads((mixed / "run.json").read_text())["device"] == "cpu"
    gpu2 = _copy(case_dir, tmp_path / "gpu2")
    assert sphrun([str(gpu2), "--tmax", "0.002", *args]) == 0
    assert sphrun([str(gpu2), "--gpu", "--restart", "last", "--tmax", "0.004", *args]) == 0
    ref = read_snapshot(list_snapshots(cpu / "data")[-1], restart=True)
    for out in (mixed, gpu2):
        snap = read_snapshot(list_snapshots(out / "data")[-1], restart=True)
        assert snap.time == pytest.approx(ref.time, rel=1e-12) and snap.step == ref.step
        a, b = np.argsort(ref.idp), np.argsort(snap.idp)
        # positions and the restart arrays (full precision; the snapshot's vel is float32)
        for x, y in ((ref.pos, snap.pos), (ref.restart["vel"], snap.restart["vel"]),
                     (ref.restart["rho"], snap.restart["rho"])):
            x, y = x[a].astype(float), y[b].astype(float)
            assert np.abs(x - y).max() <= RTOL[64] * np.abs(x).max()


def test_sphrun_gpu_without_a_gpu_is_refused(case_dir, tmp_path, capsys, monkeypatch):
    from solver.cli import main as sphrun

    monkeypatch.setattr(cuda, "is_available", lambda: False)
    out = _copy(case_dir, tmp_path / "run")
    assert sphrun([str(out), "--gpu", "--tmax", "0.002", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "no CUDA GPU found" in err and "--cpu" in err and "Traceback" not in err
    assert not (out / "data").exists()  # refused before anything was written
