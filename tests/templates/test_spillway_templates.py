"""Spillway templates (ucchute, steppedspillway) and the two-phase template variants."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import templates
from postproc.spillway import SpillwaySpec
from templates.cli import main
from xmlcase import load_case
from xmlcase.gencase import generate, write_outputs
from xmlcase.particleset import ParticleType


def build(tmp_path, name, **params):
    paths = templates.write_all(name, tmp_path, **params)
    res = generate(load_case(paths["xml"]))
    return paths, res


def test_ucchute_geometry_and_inlet(tmp_path):
    paths, res = build(tmp_path, "ucchute")
    spec = json.loads(paths["spillway"].read_text())
    edges = np.array(spec["edges"])
    assert len(edges) == 10  # the UQ chute's 10 steps
    # steps 0.10 m high and 0.25 m long: slope atan(0.4) = 21.8 deg (Chanson & Toombes 2002)
    np.testing.assert_allclose(np.diff(edges, axis=0), np.tile([0.25, -0.10], (9, 1)),
                               atol=1e-12)
    assert math.degrees(math.atan2(0.10, 0.25)) == pytest.approx(21.80, abs=0.005)
    assert spec["crest_z"] == pytest.approx(1.0) and spec["q"] == 0.058
    # approach 0.6 m, then the 0.60 m broad crest, then step 1's tread of 0.25 m
    assert edges[0, 0] == pytest.approx(0.6 + 0.6 + 0.25)
    # dc = (q^2/g)^(1/3) = 0.0700 m for Q22 (validation-data.md 3.1): the inlet level is the
    # crest plus 1.5 dc, snapped to the 0.02 m lattice
    dc = (0.058**2 / 9.81) ** (1 / 3)
    assert dc == pytest.approx(0.0700, abs=5e-5)
    zone = res.case.inout.zones[0]
    assert zone.is_inlet and abs(zone.zsurf - (1.0 + 1.5 * dc)) <= 0.01 + 1e-9
    assert zone.velocity == pytest.approx(0.058 / (zone.zsurf - 0.8))
    assert zone.velocity * zone.depth == pytest.approx(0.058)  # the imposed discharge
    assert res.case.inout.zones[1].input_treatment == 1  # the outlet converts
    buf = res.pset.ptype == ParticleType.BUFFER
    assert buf.sum() == 4 * round((zone.zsurf - 0.8) / 0.02)
    # postproc reads the geometry as written
    loaded = SpillwaySpec.load(paths["spillway"])
    assert len(loaded.edges) == 10 and loaded.crest_z == pytest.approx(1.0)


def test_ucchute_resolved_xml_round_trips(tmp_path):
    _, res = build(tmp_path, "ucchute")
    out = write_outputs(res, tmp_path / "out", save=set())
    back = load_case(out["xml"])
    assert back.inout == res.case.inout
    np.testing.assert_array_equal(generate(back).pset.pos, res.pset.pos)


@pytest.mark.parametrize("n", [10, 20])
def test_steppedspillway_height_is_fixed(tmp_path, n):
    paths, _ = build(tmp_path, "steppedspillway", N=n, alpha=30.0, chute_height=1.2, dp=0.02)
    spec = json.loads(paths["spillway"].read_text())
    edges = np.array(spec["edges"])
    assert len(edges) == n and spec["crest_z"] == pytest.approx(1.2)
    d = np.diff(edges, axis=0)
    np.testing.assert_allclose(-d[:, 1], 1.2 / n)
    np.testing.assert_allclose(np.degrees(np.arctan2(-d[:, 1], d[:, 0])), 30.0)
    assert edges[-1, 1] == pytest.approx(0.0)


def test_steppedspillway_basin(tmp_path):
    _, res = build(tmp_path, "steppedspillway", N=10, downstream="basin")
    assert len(res.case.inout.zones) == 1  # no outlet


@pytest.mark.parametrize("params,expect", [
    ({"N": 60}, "parameter 'N': step height 0.05 m is lower than 3 dp = 0.06 m"),
    ({"alpha": 90}, "parameter 'alpha': slope alpha=90 deg must be in (0, 90)"),
    ({"alpha": 0}, "parameter 'alpha'"),
    ({"alpha": 80, "N": 10}, "parameter 'alpha': step length"),
    ({"q": 0}, "parameter 'q': unit discharge q=0 m^2/s must be > 0"),
    ({"q": -0.1}, "parameter 'q'"),
    ({"weir_height": 0.01}, "parameter 'weir_height'"),
    ({"downstream": "sea"}, "parameter 'downstream'"),
])
def test_steppedspillway_bad_parameters(params, expect):
    with pytest.raises(templates.TemplateError) as info:
        templates.render("steppedspillway", **params)
    assert expect in str(info.value)


def test_ucchute_too_coarse(tmp_path):
    with pytest.raises(templates.TemplateError, match="parameter 'dp': step height 0.1 m"):
        templates.render("ucchute", dp=0.04)


def test_cli_render_writes_spillway_json_and_prints_xml_last(tmp_path, capsys):
    assert main(["render", "ucchute", "-o", str(tmp_path)]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines[-1].endswith("UQChute_Def.xml") and lines[0].endswith("UQChute_Spillway.json")
    assert (tmp_path / "UQChute_Spillway.json").is_file()
    assert main(["render", "steppedspillway", "-o", str(tmp_path), "--set", "N=100"]) == 2
    assert "parameter 'N'" in capsys.readouterr().err


@pytest.mark.parametrize("name,params", [
    ("dambreak2d", {"dp": 0.05}), ("stilltank", {"dp": 0.05}), ("ucchute", {}),
])
def test_two_phase_variants(tmp_path, name, params):
    _, one = build(tmp_path / "a", name, **params)
    _, two = build(tmp_path / "b", name, two_phase=True, **params)
    assert one.pset.phase is None
    p = two.pset
    air = p.phase == 1
    water = (p.ptype != ParticleType.FIXED) & ~air
    assert air.sum() > 0 and np.count_nonzero(water) == np.count_nonzero(
        one.pset.ptype != ParticleType.FIXED)  # the same water, air added
    np.testing.assert_allclose(p.mass[air], 1.18 * params.get("dp", 0.02) ** 2)
    # RhopOut applies per phase, scaled by rhop0/rhop0_water (solver.multiphase): the water's
    # 700 is the air's 0.826
    assert two.case.parameters.rhop_out_min == 700.0
    # no air below the water surface of any water column
    for x in np.unique(np.round(p.pos[water, 0], 9))[::7]:
        col_w = water & (np.abs(p.pos[:, 0] - x) < 1e-9)
        col_a = air & (np.abs(p.pos[:, 0] - x) < 1e-9)
        if col_a.any():
            assert p.pos[col_a, 2].min() > p.pos[col_w, 2].max()


def test_stilltank_two_layer_counts(tmp_path):
    # 2.0 m x 1.2 m tank at dp 0.1, water to 0.9 m: 19 columns x 9 rows of water and 19 x 2
    # of air (z 1.0, 1.1) under the lid at 1.2 m
    _, res = build(tmp_path, "stilltank", dp=0.1, two_phase=True)
    air = res.pset.phase == 1
    assert air.sum() == 19 * 2
    assert np.count_nonzero((res.pset.ptype == ParticleType.FLUID) & ~air) == 19 * 9


def test_channel_inlet_and_full_outlet(tmp_path):
    paths, res = build(tmp_path, "channel", dp=0.02, depth=0.1, q=0.05, length=1.0)
    p = res.pset
    # water: 51 columns (x 0..1.0) x 5 rows (z 0.02..0.10); inlet and outlet 4 x 5 each
    assert p.count(ParticleType.FLUID) == 51 * 5
    inlet, outlet = res.case.inout.zones
    assert inlet.velocity == pytest.approx(0.5) and inlet.velocity * 0.1 == pytest.approx(0.05)
    assert outlet.zsurf == pytest.approx(0.1)  # computed from the water at the outlet
    assert [f.pos.shape[0] for f in res.fills] == [20, 20]
    np.testing.assert_allclose(p.vel[p.ptype == ParticleType.FLUID, 0], 0.5)
    assert SpillwaySpec.load(paths["spillway"]).section1["x"] == pytest.approx(0.5)


@pytest.mark.parametrize("params,expect", [
    ({"depth": 0.02}, "parameter 'depth'"), ({"q": 0}, "parameter 'q'"),
    ({"length": 0.1}, "parameter 'length'"),
])
def test_channel_bad_parameters(params, expect):
    with pytest.raises(templates.TemplateError, match=expect):
        templates.render("channel", **params)


def test_two_phase_chute_lid_keeps_the_air_a_band(tmp_path):
    _, flat = build(tmp_path / "h", "ucchute", two_phase=True, air_lid="horizontal")
    _, band = build(tmp_path / "c", "ucchute", two_phase=True)
    n_flat, n_band = (int((r.pset.phase == 1).sum()) for r in (flat, band))
    assert n_band < 0.5 * n_flat
    # the same water either way, and every air particle at most the lid offset above the bed
    water = [int(((r.pset.ptype == ParticleType.FLUID) & (r.pset.phase == 0)).sum())
             for r in (flat, band)]
    assert water[0] == water[1]
    air = band.pset.pos[band.pset.phase == 1]
    edges = np.array(json.loads((tmp_path / "c" / "UQChute_Spillway.json").read_text())["edges"])
    on_chute = (air[:, 0] > edges[0, 0]) & (air[:, 0] < edges[-1, 0])
    z_pb = np.interp(air[on_chute, 0], edges[:, 0], edges[:, 1])
    assert np.all(air[on_chute, 2] - z_pb < 0.35)


@pytest.mark.parametrize("name, extra", [("ucchute", {}),
                                         ("steppedspillway", {"N": 5, "alpha": 45.0})])
def test_prefill_fills_the_step_cavities(tmp_path, name, extra):
    """prefill = "cavities": still water fills the N triangles l h / 2 between the step profile
    and the pseudo-bottom (the lattice nodes inside them, less the bed line drawn over them);
    "none" leaves the chute dry at t = 0."""
    dp = 0.02
    counts = {}
    for mode in ("cavities", "none"):
        paths, res = build(tmp_path / mode, name, dp=dp, prefill=mode, **extra)
        spec = json.loads(paths["spillway"].read_text())
        edges = np.array(spec["edges"])
        fl = res.pset.ptype == ParticleType.FLUID
        x = res.pset.pos[fl, 0]
        step_l = edges[1, 0] - edges[0, 0]
        step_h = edges[0, 1] - edges[1, 1]
        x_crest_end = edges[0, 0] - step_l
        counts[mode] = int(((x > x_crest_end + 1e-9) & (x < edges[-1, 0] + 0.5 * dp)).sum())
    assert counts["none"] == 0
    n_steps = len(edges)
    area = n_steps * step_l * step_h / 2
    # rasterised: the nodes of the triangles' interior; the bed line (riser and tread, one
    # row each) takes about (l + h)/dp nodes of each step
    lost = n_steps * (step_l + step_h) / dp
    assert abs(counts["cavities"] * dp * dp - area) <= lost * dp * dp
    assert counts["cavities"] * dp * dp > 0.5 * area
