"""The measuretool command on synthetic runs: outputs read back, bad requests exit 2."""

import json
import subprocess
import sys

import meshio
import numpy as np
import pandas as pd
import pytest
from pp_synthetic import lattice, make_snapshot, write_series

from postproc.cli import main
from postproc.csvio import read_measure_csv
from postproc.series import SnapshotSeries

DP = 0.01


@pytest.fixture()
def tank_run(tmp_path):
    """A 2-D still tank (depth 0.3 m) at three times, with a bottom wall and a pressure field."""
    pos = lattice(DP, (0.0, 0.0, 0.0), (0.5, 0.0, 0.3))
    wall = np.concatenate([lattice(DP, (0.0, 0.0, -0.03), (0.5, 0.0, 0.0)),
                           lattice(DP, (-0.03, 0.0, -0.03), (0.0, 0.0, 0.6)),
                           lattice(DP, (0.5, 0.0, -0.03), (0.53, 0.0, 0.6))])
    snaps = [
        make_snapshot(pos, DP, 2, vel=(0.1 * k, 0.0, 0.0), bound_pos=wall, time=0.1 * k, part=k,
                      press_fluid=1000 * 9.81 * (0.3 - pos[:, 2]))
        for k in range(3)
    ]
    return write_series(tmp_path / "run", snaps)


def test_series_reader_by_index_and_time(tank_run):
    s = SnapshotSeries(tank_run)
    assert len(s) == 3 and list(s.parts) == [0, 1, 2]
    assert s.times == pytest.approx([0.0, 0.1, 0.2])
    sub = s.select(tmin=0.05)
    assert list(sub.parts) == [1, 2] and sub[0].time == pytest.approx(0.1)
    assert list(s.select(first=1, last=1).parts) == [1]
    assert len(SnapshotSeries(tank_run / "data")) == 3
    assert main(["-dirdata", str(tank_run / "data"), "-savepng", str(tank_run / "p"), "-first:2",
                 "-quiet"]) == 0


def test_points_csv_and_elevation(tank_run, tmp_path, capsys):
    prefix = tmp_path / "out" / "M"
    rc = main([str(tank_run), "-pointsdef:pt=0.25:0:0.15,pt=0.25:0:0.5", "-vars:+vel.x,-rhop",
               "-savecsv", str(prefix), "-quiet"])
    assert rc == 0, capsys.readouterr().err
    pos, vel = read_measure_csv(f"{prefix}_Vel.csv")
    assert list(vel.columns[:3]) == ["Part", "Time [s]", "Vel_0.x [m/s]"]
    assert vel["Vel_0.x [m/s]"].to_numpy() == pytest.approx([0.0, 0.1, 0.2])
    assert np.isnan(vel["Vel_1.x [m/s]"]).all()  # above the water: dry
    assert pos.loc["Vel_0.z [m/s]", "z"] == pytest.approx(0.15)
    _, press = read_measure_csv(f"{prefix}_Press.csv")
    assert press["Press_0 [Pa]"].to_numpy() == pytest.approx(1000 * 9.81 * 0.15, rel=2e-3)
    assert not (tmp_path / "out" / "M_Rhop.csv").exists()
    rc = main([str(tank_run), "-pointsdef:ptels[x=0.1:0.15:0.4,z=0:0.0025:0.5]", "-elevation",
               "-savecsv", str(prefix), "-quiet"])
    assert rc == 0
    pos, elev = read_measure_csv(f"{prefix}_Elevation.csv")
    assert elev.shape == (3, 2 + 3)
    assert np.abs(elev.iloc[:, 2:].to_numpy() - 0.3).max() < DP / 2


def test_vtk_export_reads_back(tank_run, tmp_path):
    out = tmp_path / "vtk"
    rc = main([str(tank_run), "-savepartvtk", str(out), "-onlytype:-all,+fluid",
               "-partvars:-all,+vel,+press", "-first:1", "-quiet"])
    assert rc == 0
    pvd = (out / "PartVtk.pvd").read_text()
    assert pvd.count("<DataSet") == 2 and 'timestep="0.1"' in pvd
    mesh = meshio.read(out / "PartVtk_0002.vtu")
    assert len(mesh.points) == 50 * 30
    assert set(mesh.point_data) == {"Vel", "Press"}
    assert mesh.point_data["Vel"][:, 0] == pytest.approx(0.2)
    rc = main([str(tank_run), "-pointsdef:ptls[x=0.1:0.1:4,z=0.1:0.1:2]", "-vars:-all,+press",
               "-savevtk", str(tmp_path / "pts" / "Probe"), "-savecsv", str(tmp_path / "c"),
               "-quiet"])
    assert rc == 0
    assert (tmp_path / "pts" / "Probe.pvd").read_text().count("<DataSet") == 3
    pm = meshio.read(tmp_path / "pts" / "Probe_0001.vtu")
    assert len(pm.points) == 8 and set(pm.point_data) == {"Press"}


def test_pictures_written(tank_run, tmp_path):
    rc = main([str(tank_run), "-savepng", str(tmp_path / "pic"), "-last:0", "-quiet"])
    assert rc == 0
    assert (tmp_path / "pic_0000.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_spillway_command_on_uniform_layer(tmp_path):
    """Sections and profiles on a horizontal uniform flow; steady window given and detected."""
    pos = lattice(0.005, (0.0, 0.0, 0.0), (0.6, 0.0, 0.1))
    wall = lattice(0.005, (0.0, 0.0, -0.015), (0.6, 0.0, 0.0))
    run = write_series(tmp_path / "run", [
        make_snapshot(pos, 0.005, 2, vel=(1.5, 0, 0), bound_pos=wall, time=0.1 * k, part=k,
                      domain=((-0.1, 0.0, -0.1), (0.7, 0.0, 0.4)))
        for k in range(6)
    ])
    spec = tmp_path / "spill.json"
    spec.write_text(json.dumps({
        "edges": [[0.2, 0.0], [0.4, 0.0]], "ymax": 0.15, "dy": 0.001, "crest_z": 0.0,
        "section1": {"x": 0.1, "zbed": 0.0, "ztop": 0.15},
        "section2": {"x": 0.5, "zbed": 0.0, "length": 0.15},
    }))
    prefix = tmp_path / "S"
    rc = main([str(run), "-spillway", str(spec), "-savecsv", str(prefix),
               "-savepng", str(tmp_path / "p"), "-last:5", "-quiet"])
    assert rc == 0
    table = pd.read_csv(f"{prefix}_Spillway.csv", sep=";")
    assert table["q2"].to_numpy() == pytest.approx(0.15, rel=0.01)
    assert table["eta"].to_numpy() == pytest.approx(0.0, abs=1.5)  # no drop, no loss
    summary = pd.read_csv(f"{prefix}_SpillwaySummary.csv", sep=";").set_index("quantity")
    assert summary.loc["q2", "mean"] == pytest.approx(0.15, rel=0.01)
    assert summary.loc["q2", "n"] == 6  # a constant series is steady from its first sample
    rc = main([str(run), "-spillway", str(spec), "-savecsv", str(prefix), "-steady:0.2:0.4",
               "-quiet"])
    summary = pd.read_csv(f"{prefix}_SpillwaySummary.csv", sep=";").set_index("quantity")
    assert rc == 0 and summary.loc["q2", "n"] == 3 and summary["t_start [s]"].iloc[0] == 0.2
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"edges": [[0.2, 0.0], [0.4, 0.0]],
                               "section2": {"x": 5.0, "zbed": 0.0, "length": 0.1}}))
    assert main([str(run), "-spillway", str(bad), "-quiet"]) == 2
    assert main([str(run), "-spillway", str(spec), "-steady:0.2", "-quiet"]) == 2
    assert (tmp_path / "p_Profiles.png").is_file()
    prof = pd.read_csv(f"{prefix}_SpillwayProfiles.csv", sep=";")
    assert set(prof["step"]) == {0, 1}


def test_spillway_command_counts_the_discharge_by_particle(tmp_path):
    """measuretool -spillway: q2p counted by particle and the time-mean profile's Y90.

    A layer 0.1 m deep moving at 0.5 m/s: between snapshots 0.1 s apart every particle moves
    0.05 m (10 lattice columns) and the layer is drawn again on the same lattice, those that
    leave at x = 0.6 m coming back at x = 0 with their ids (outside section 2-2's band of
    0.2 m, so they are not matched). 10 columns of dp^2 cross x = 0.5 m per interval:
    q2p = 10 x 0.005 m x 0.1 m / 0.1 s = 0.05 m^2/s = U d, as the interpolated q2.
    """
    dp = 0.005
    base = lattice(dp, (0.0, 0.0, 0.0), (0.6, 0.0, 0.1))
    wall = lattice(dp, (0.0, 0.0, -0.015), (0.6, 0.0, 0.0))
    snaps = []
    for k in range(6):
        pos = base.copy()
        pos[:, 0] = np.mod(pos[:, 0] + 0.05 * k, 0.6)
        snaps.append(make_snapshot(pos, dp, 2, vel=(0.5, 0, 0), bound_pos=wall, time=0.1 * k,
                                   part=k, domain=((-0.1, 0.0, -0.1), (0.7, 0.0, 0.4))))
    run = write_series(tmp_path / "run", snaps)
    spec = tmp_path / "spill.json"
    spec.write_text(json.dumps({
        "edges": [[0.2, 0.0], [0.4, 0.0]], "ymax": 0.15, "dy": 0.001,
        "section2": {"x": 0.5, "zbed": 0.0, "length": 0.15, "band": 0.2},
    }))
    prefix = tmp_path / "S"
    assert main([str(run), "-spillway", str(spec), "-savecsv", str(prefix), "-steady:0:0.5",
                 "-quiet"]) == 0
    table = pd.read_csv(f"{prefix}_Spillway.csv", sep=";")
    assert np.isnan(table["q2p"].iloc[0])
    # exact but for the snapshots' float32 masses (m/rho = dp^2 to 1.5e-8)
    assert table["q2p"].iloc[1:].to_numpy() == pytest.approx(0.05, rel=1e-7)
    assert table["q2"].to_numpy() == pytest.approx(0.05, rel=0.01)
    summary = pd.read_csv(f"{prefix}_SpillwaySummary.csv", sep=";").set_index("quantity")
    assert summary.loc["q2p", "mean"] == pytest.approx(0.05, rel=1e-7)
    # the same layer in every snapshot: the time-mean profile's Y90 is each snapshot's
    assert summary.loc["Y90p_0", "mean"] == pytest.approx(summary.loc["Y90_0", "mean"],
                                                          rel=1e-9)
    assert summary.loc["Y90p_0", "sem"] == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize(
    "args,message",
    [
        (["-pointsdef:pt=5:0:0.1"], "outside the domain"),
        (["-pointsdef:pt=0.2:0:0.1", "-vars:+velocity"], "unknown name 'velocity'"),
        (["-pointsdef:pt=0.2:0:0.1", "-tmin:5"], "no snapshot in the requested range"),
        (["-pointsdef:pt=0.2:0:0.1", "-onlytype:+fluids"], "-onlytype: unknown name"),
        (["-pointsdef:pt=0.2:0:0.1", "-elevation"], "single point"),
        (["-points", "missing.txt"], "points file not found"),
        (["-pointsdef:ptls[x=0:0.1]"], "pointsdef item"),
        (["-bogus"], "unknown option"),
        ([], "nothing to do"),
        (["-savepng", "x", "-steady:0:1"], "-steady applies to -spillway"),
    ],
)
def test_bad_requests_exit_2(tank_run, capsys, args, message):
    assert main([str(tank_run), *args]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


def test_points_file_errors_name_the_line(tank_run, tmp_path, capsys):
    f = tmp_path / "pts.txt"
    f.write_text("POINTS\n0.2 0 0.1\nPOINTSLIST\n0.1 0 0.1\n0 0 0.01\nmany\n")
    assert main([str(tank_run), "-points", str(f)]) == 2
    assert f"{f}:6: expected a point count" in capsys.readouterr().err


def test_console_script_empty_run_dir(tmp_path):
    """The installed command: an empty run directory is a clear error with exit status 2."""
    (tmp_path / "empty" / "data").mkdir(parents=True)
    proc = subprocess.run(
        [sys.executable, "-m", "postproc.cli", str(tmp_path / "empty"), "-pointsdef:pt=0:0:0"],
        capture_output=True, text=True, timeout=120,
    )
    assert proc.returncode == 2
    assert "no snapshots" in proc.stderr and "Traceback" not in proc.stderr


def test_help_and_kcdummy(tank_run, tmp_path, capsys):
    assert main(["-h"]) == 0 and "-pointsdef" in capsys.readouterr().out
    assert main([]) == 2
    prefix = tmp_path / "K"
    assert main([str(tank_run), "-pointsdef:pt=0.25:0:0.5", "-vars:-all,+rhop", "-kcdummy:0",
                 "-savecsv", str(prefix), "-quiet"]) == 0
    _, rho = read_measure_csv(f"{prefix}_Rhop.csv")
    assert (rho["Rhop_0 [kg/m^3]"] == 0.0).all()
