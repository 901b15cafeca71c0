"""Inlet/outlet buffer zones (solver.inflow): exchange rules, feature pruning, restart, balance."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from solver import inflow
from solver.assemble import required_arrays
from solver.features import FeatureError, Features, Inflow


def _zone(treatment=inflow.T_REMOVE, refilling=0, zsurf=float("nan"), remove=False, phase=0):
    """A 2-D zone on the plane x = 0, inward +x, 4 layers of dp = 0.01, extent z in [0, 0.1]."""
    return inflow.ZoneSpec(index=0, mk=9, layers=4, width=0.04, origin=(0.0, 0.0),
                           edges=((0.0, 0.1),), direction=(1.0, 0.0), velocity_mode=0,
                           velocity=0.5, rhop_mode=0, zsurf_mode=-1 if zsurf != zsurf else 0,
                           zsurf=zsurf, remove_above_zsurf=remove, refilling=refilling,
                           input_treatment=treatment, phase=phase)


def _exchange(zone, pos, ptype, cap=16, phase=None):
    n = len(pos)
    P = np.zeros((cap, 2))
    P[:n] = pos
    vel = np.zeros((cap, 2))
    vel[:n, 0] = 0.5
    rho = np.full(cap, 1000.0)
    mass = np.full(cap, 0.1)
    pt = np.zeros(cap, np.uint8)
    pt[:n] = ptype
    mk = np.full(cap, 9, np.uint16)
    idp = np.arange(cap, dtype=np.uint32)
    zone_arr = np.where(pt == 3, 0, 255).astype(np.uint8)
    outflag = np.zeros(cap, np.uint8)
    hv = np.zeros((cap, 2))
    hr = np.zeros(cap)
    zf, zi = inflow.zone_tables((zone,), 0.01)
    counts = np.zeros((1, 4), np.int64)
    zs = np.array([zone.zsurf])
    ph = np.zeros(0, np.uint8)  # empty: single-phase
    if phase is not None:
        ph = np.zeros(cap, np.uint8)
        ph[:n] = phase
    m, nid = inflow.zone_exchange(n, P, vel, rho, mass, pt, mk, idp, zone_arr, ph, outflag,
                                  hv, hr, zf, zi, zs, counts, 100, np.zeros(cap, np.uint16))
    if phase is not None:
        return m, nid, P, pt, idp, zone_arr, outflag, counts, ph
    return m, nid, P, pt, idp, zone_arr, outflag, counts


def test_buffer_crossing_the_plane_becomes_fluid_and_is_replaced():
    # buffer particles at d = +0.001 (crossed), -0.02 (stays), -0.0405 (past the width)
    pos = [[0.001, 0.05], [-0.02, 0.05], [-0.0405, 0.05]]
    m, nid, P, pt, idp, zarr, out, counts = _exchange(_zone(), pos, [3, 3, 3])
    assert m == 4 and nid == 101
    assert pt[0] == 1 and zarr[0] == 255  # converted, keeps its id
    assert pt[3] == 3 and zarr[3] == 0 and idp[3] == 100
    np.testing.assert_allclose(P[3], [0.001 - 0.04, 0.05])  # spawned at pos - width dir
    assert out[1] == 0 and out[2] == inflow.OUT_ZONE
    assert counts[0].tolist() == [1, 0, 1, 1]  # entered, left, created, removed


def test_refilling_below_zsurf_only():
    pos = [[0.001, 0.05], [0.001, 0.095]]
    m, *_ = _exchange(_zone(refilling=1, zsurf=0.06), pos, [3, 3])
    assert m == 3  # only the lower one is replaced (0.095 > zsurf + dp/2)


@pytest.mark.parametrize("treatment, ptype_after, flag", [
    (inflow.T_REMOVE, 1, inflow.OUT_ZONE), (inflow.T_CONVERT, 3, 0), (inflow.T_NONE, 1, 0)])
def test_fluid_entering_a_zone(treatment, ptype_after, flag):
    m, _, _, pt, _, zarr, out, counts = _exchange(_zone(treatment), [[-0.01, 0.05]], [1])
    assert pt[0] == ptype_after and out[0] == flag
    assert counts[0, inflow.LEFT] == (0 if treatment == inflow.T_NONE else 1)
    # "removed" counts every particle the zone deleted, fluid included
    assert counts[0, inflow.REMOVED] == (1 if treatment == inflow.T_REMOVE else 0)
    # outside the zone's extent nothing happens
    m, _, _, pt, _, _, out, _ = _exchange(_zone(treatment), [[-0.01, 0.15]], [1])
    assert pt[0] == 1 and out[0] == 0


def test_two_phase_exchange_keeps_phases_apart():
    # an air zone converts air, removes water; a spawned buffer particle keeps its phase
    air_zone = _zone(inflow.T_CONVERT, phase=1)
    *_, pt, _, zarr, out, counts, ph = _exchange(air_zone, [[-0.01, 0.05], [-0.01, 0.07]],
                                                 [1, 1], phase=[1, 0])
    assert pt[0] == 3 and out[0] == 0 and zarr[0] == 0  # air -> air buffer
    assert pt[1] == 1 and out[1] == inflow.OUT_ZONE  # water in the air zone: removed
    assert counts[0].tolist() == [0, 2, 0, 1]
    m, *_, ph = _exchange(air_zone, [[0.001, 0.05]], [3], phase=[1])
    assert m == 2 and ph[1] == 1


def test_zone_array_only_with_zones():
    assert "zone" not in required_arrays(Features(dim=2))
    assert "zone" in required_arrays(Features(dim=2, inflow=Inflow(zones=2)))
    with pytest.raises(FeatureError, match="zones"):
        Features(dim=2, inflow=Inflow(zones=0))


def test_case_without_zones_does_not_import_inflow(tmp_path):
    code = (
        "import sys; from solver.run import run_case\n"
        "run_case(sys.argv[1], max_steps=3, progress=None, stream=None)\n"
        "print('solver.inflow' in sys.modules)\n"
    )
    case = _gencase(tmp_path, "stilltank", ["dp=0.05"])
    out = subprocess.run([sys.executable, "-c", code, str(case)], capture_output=True,
                         text=True, check=True)
    assert out.stdout.strip().splitlines()[-1] == "False"


def _gencase(tmp_path, template, sets):
    args = [sys.executable, "-m", "templates.cli", "render", template, "-o",
            str(tmp_path / "r")]
    for s in sets:
        args += ["--set", s]
    subprocess.run(args, check=True, capture_output=True)
    xml = next((tmp_path / "r").glob("*_Def.xml"))
    subprocess.run([sys.executable, "-m", "xmlcase.cli", str(xml), str(tmp_path / "out")],
                   check=True, capture_output=True)
    return tmp_path / "out"


@pytest.fixture(scope="module")
def channel(tmp_path_factory):
    return _gencase(tmp_path_factory.mktemp("channel"), "channel",
                    ["dp=0.02", "length=0.4", "depth=0.1", "q=0.05"])


def test_channel_balance_and_restart_without_duplicate_ids(channel):
    from solver import snapshot as snap_io
    from solver.run import run_case

    data = channel / "data"
    full = run_case(channel, overrides={"time_max": 0.2, "time_out": 0.1}, progress=None,
                    stream=None)
    assert full["status"] == "finished"
    end_full = snap_io.read_snapshot(snap_io.snapshot_path(data, 2))
    # inflow happened: the inlet buffer moved 0.1 m (5 rows of 5 particles at dp 0.02)
    zones = full["inout"]["zones"]
    assert zones[0]["entered"] >= 20 and zones[0]["created"] == zones[0]["entered"]
    # mass balance: fluid that left a zone's side became buffer (inputtreatment 1, zone 1) or
    # was removed (2, zone 0), and "removed" counts every particle a zone deleted, so
    # buffer count = initial + created + left - entered - removed for every zone
    first = snap_io.read_snapshot(snap_io.snapshot_path(data, 0), restart=True)
    z0 = first.restart["zone"]
    for row in zones:
        k = row["zone"]
        init = int(np.count_nonzero((first.ptype == 3) & (z0 == k)))
        assert row["buffer"] == (init + row["created"] + row["left"] - row["entered"]
                                 - row["removed"])
    fluid0 = int(np.count_nonzero(first.ptype == 1))
    fluid = fluid0 + sum(r["entered"] - r["left"] for r in zones) - full["particles_out"]
    assert full["inout"]["fluid"] == fluid
    for p in snap_io.list_snapshots(data):
        ids = snap_io.read_snapshot(p).idp
        assert len(np.unique(ids)) == len(ids)
    # restart from part 1 reproduces the uninterrupted run, ids included
    run_case(channel, restart=1, overrides={"time_max": 0.2, "time_out": 0.1}, progress=None,
             stream=None)
    end_restart = snap_io.read_snapshot(snap_io.snapshot_path(data, 2))
    assert len(np.unique(end_restart.idp)) == end_restart.n
    np.testing.assert_array_equal(np.sort(end_restart.idp), np.sort(end_full.idp))
    o1 = np.argsort(end_full.idp)
    o2 = np.argsort(end_restart.idp)
    np.testing.assert_allclose(end_restart.pos[o2], end_full.pos[o1], atol=1e-12)
    header = (channel / "Run.csv").read_text().splitlines()[0].split(",")
    assert header[-7:] == ["fluid", "zone0_in", "zone0_out", "zone0_buffer", "zone1_in",
                           "zone1_out", "zone1_buffer"]
    assert "inout" in json.loads((channel / "run.json").read_text())


def test_3d_inlet_zone_runs_with_balance_and_unique_ids(tmp_path):
    """A 3-D box zone (zone3d, plane x = 0.05 facing +x, 2 layers) feeds a flat tray 0.2 m wide
    with side walls at v = 0.5 m/s for 0.1 s (dp 0.05): the inlet buffer's rows cross the
    plane and are replaced one for one (refilling 0), every particle is accounted for by the
    zone's counters, ids stay unique and the buffer stays inside its slab behind the plane."""
    sys.path.insert(0, str(Path(__file__).parents[1] / "xmlcase"))
    from xmlcase_helpers import write_case

    from solver import snapshot as snap_io
    from solver.run import run_case
    from xmlcase.cli import main as gencase

    cmds = ('<setmkfluid mk="0" /><drawbox><boxfill>solid</boxfill>'
            '<point x="0.1" y="0.05" z="0.05" /><size x="0.5" y="0.1" z="0.05" /></drawbox>'
            '<setmkbound mk="0" /><drawbox><boxfill>bottom | front | back</boxfill>'
            '<point x="-0.1" y="0" z="0" /><size x="1.1" y="0.2" z="0.3" /></drawbox>')
    zone = """<inoutzone><refilling value="0" /><inputtreatment value="2" /><layers value="2" />
      <zone3d><box><point x="0.075" y="0.025" z="0.025" /><size x="0" y="0.15" z="0.05" />
        <direction x="1" y="0" z="0" /></box></zone3d>
      <imposevelocity mode="0"><velocity v="0.5" /></imposevelocity>
      <imposerhop mode="0" /></inoutzone>"""
    xml = write_case(tmp_path, cmds, dp=0.05, pmin="-0.1 0 0", pmax="1 0.2 0.3",
                     execution_extra=f"<special><inout>{zone}</inout></special>")
    out = tmp_path / "out"
    assert gencase([str(xml), str(out), "-save:-all"]) == 0
    summary = run_case(out, overrides={"time_max": 0.1, "time_out": 0.05}, progress=None,
                       stream=None)
    assert summary["status"] == "finished"
    row = summary["inout"]["zones"][0]
    # 3 x 1 cross-section rows of the 2-layer buffer: 0.1 s at 0.5 m/s is one dp of travel
    assert row["entered"] >= 3 and row["created"] == row["entered"]
    snaps = snap_io.list_snapshots(out / "data")
    s0 = snap_io.read_snapshot(snaps[0])
    s1 = snap_io.read_snapshot(snaps[-1])
    buf0 = int(np.count_nonzero(s0.ptype == 3))
    assert row["buffer"] == buf0 + row["created"] + row["left"] - row["entered"] - row["removed"]
    assert len(s1.ptype) + summary["particles_out"] == len(s0.ptype) + row["created"] \
        - row["removed"]
    assert len(np.unique(s1.idp)) == len(s1.idp)
    bx = s1.pos[s1.ptype == 3]
    assert np.all((bx[:, 0] < 0.075) & (bx[:, 0] >= 0.075 - 0.1 - 1e-9))
    assert np.all((bx[:, 1] > 0.0) & (bx[:, 1] < 0.2))
