"""Inlet/outlet zones, case side: parsing, validation, buffer filling, resolved-XML round trip."""

from __future__ import annotations

import math

import numpy as np
import pytest
from xmlcase_helpers import write_case

from xmlcase import CaseError, load_case
from xmlcase.cli import main as gencase_main
from xmlcase.gencase import generate, write_outputs
from xmlcase.inout import InputTreatment, Refilling, RhopMode, VelocityMode, ZsurfMode
from xmlcase.particleset import NO_ZONE, ParticleType, read_particleset

DP = 0.02
# channel: bed z=0 from x=-0.2 to 2.2, water x 0..2, z 0.02..0.2 (10 rows), lattice origin 0
CHANNEL = """
<setmkbound mk="0" />
<drawline><point x="-0.2" y="0" z="0" /><point x="2.2" y="0" z="0" /></drawline>
<setmkfluid mk="0" />
<drawbox><boxfill>solid</boxfill><point x="{x0}" y="-1" z="0.02" />
  <size x="{lx}" y="2" z="0.18" /></drawbox>
"""


def line_zone(x=-0.01, z0=0.01, z1=0.21, dx=1, dz=0, layers=4, v='q="0.058"',
              treatment=2, refilling=1, rhop=1, zsurf='<zsurf value="0.21" />', zmode=0,
              extra="", attrs=""):
    zs = (f'<imposezsurf mode="{zmode}">{zsurf}</imposezsurf>' if zmode is not None else "")
    return f"""<inoutzone {attrs}>
      <refilling value="{refilling}" /><inputtreatment value="{treatment}" />
      <layers value="{layers}" />
      <zone2d><line><point x="{x}" z="{z0}" /><point2 x="{x}" z="{z1}" />
        <direction x="{dx}" z="{dz}" /></line></zone2d>
      <imposevelocity mode="0"><velocity {v} /></imposevelocity>
      <imposerhop mode="{rhop}" />{zs}{extra}
    </inoutzone>"""


def outlet_zone(x=2.01, layers=4, treatment=1):
    return f"""<inoutzone>
      <refilling value="0" /><inputtreatment value="{treatment}" /><layers value="{layers}" />
      <zone2d><line><point x="{x}" z="0.01" /><point2 x="{x}" z="0.21" />
        <direction x="-1" z="0" /></line></zone2d>
      <imposevelocity mode="2" /><imposerhop mode="2" />
      <imposezsurf mode="2"><remove value="true" /></imposezsurf>
    </inoutzone>"""


def channel(tmp_path, zones: str, *, x0=0.0, lx=2.0, pmin="-0.2 0 -0.1", pmax="2.2 0 0.6",
            name="Ch_Def.xml", options="", params=""):
    special = f"<special><inout>{options}{zones}</inout></special>"
    return write_case(tmp_path, CHANNEL.format(x0=x0, lx=lx), name=name, dp=DP, pmin=pmin,
                      pmax=pmax, execution_extra=special, params=params)


# -- parsing ---------------------------------------------------------------------------------


def test_zone_is_typed(tmp_path):
    case = load_case(channel(tmp_path, line_zone() + outlet_zone()))
    assert case.inout is not None and len(case.inout.zones) == 2
    z = case.inout.zones[0]
    assert z.index == 0 and z.layers == 4 and z.kind == "line"
    assert z.refilling == Refilling.SIMPLE_ZSURF and z.input_treatment == InputTreatment.REMOVE
    assert z.velocity_mode == VelocityMode.FIXED and z.rhop_mode == RhopMode.HYDROSTATIC
    assert z.zsurf_mode == ZsurfMode.FIXED and z.zsurf == pytest.approx(0.21)
    # q = 0.058 m^2/s over depth zsurf - zlow = 0.21 - 0.01 = 0.2 m
    assert z.depth == pytest.approx(0.2) and z.velocity == pytest.approx(0.29)
    assert z.direction == (1.0, 0.0, 0.0) and z.is_inlet
    assert z.mkfluid == 8 and z.mk == 9  # default: fluidcount - 1 - index
    assert z.width(DP) == pytest.approx(0.08)
    out = case.inout.zones[1]
    assert out.mkfluid == 7 and not out.is_inlet and out.velocity is None
    assert out.zsurf_mode == ZsurfMode.COMPUTED and out.zsurf is None and out.remove_above_zsurf
    o = case.inout.options
    assert (o.memory_resize0, o.memory_resize, o.determ_limit, o.extrapolate_mode,
            o.refilling_rate, o.use_box_limit) == (2.0, 4.0, 1e3, 1, 10, True)


def test_options_and_explicit_mk(tmp_path):
    opts = ('<memoryresize size0="3" size="5" /><determlimit value="1e-3" />'
            '<extrapolatemode value="2" /><refillingrate value="5" />'
            '<useboxlimit value="false"><freecentre x="1" y="0" z="0.1" /></useboxlimit>')
    case = load_case(channel(tmp_path, line_zone(attrs='mkfluid="3"'), options=opts))
    o = case.inout.options
    assert (o.memory_resize0, o.memory_resize, o.determ_limit, o.extrapolate_mode,
            o.refilling_rate, o.use_box_limit, o.free_centre) == (
        3.0, 5.0, 1e-3, 2, 5, False, (1.0, 0.0, 0.1))
    assert case.inout.zones[0].mkfluid == 3


def test_no_special_means_no_zones(tmp_path):
    case = load_case(write_case(tmp_path, CHANNEL.format(x0=0, lx=2), dp=DP,
                                pmin="-0.2 0 -0.1", pmax="2.2 0 0.6"))
    assert case.inout is None
    res = generate(case)
    assert res.pset.zone is None and res.summary()["buffer"] == 0


# -- gencase ---------------------------------------------------------------------------------


def test_inlet_buffer_rows_velocity_and_hydrostatic_density(tmp_path):
    base = generate(load_case(write_case(tmp_path, CHANNEL.format(x0=0, lx=2), name="B_Def.xml",
                                         dp=DP, pmin="-0.2 0 -0.1", pmax="2.2 0 0.6")))
    res = generate(load_case(channel(tmp_path, line_zone())))
    p = res.pset
    buf = p.ptype == ParticleType.BUFFER
    # 4 layers x 10 rows (z = 0.02..0.20 below zsurf 0.21), rows at x = -0.02 .. -0.08
    assert buf.sum() == 40
    assert p.count(ParticleType.FLUID) == base.pset.count(ParticleType.FLUID)
    assert p.count(ParticleType.FIXED) == base.pset.count(ParticleType.FIXED)
    np.testing.assert_allclose(np.unique(np.round(p.pos[buf, 0], 9)), [-0.08, -0.06, -0.04,
                                                                       -0.02])
    np.testing.assert_allclose(np.unique(np.round(p.pos[buf, 2], 9)),
                               np.round(np.arange(1, 11) * DP, 9))
    assert np.all(p.zone[buf] == 0) and np.all(p.zone[~buf] == NO_ZONE)
    assert np.all(p.mk[buf] == 9)
    np.testing.assert_allclose(p.vel[buf], np.tile([0.29, 0, 0], (40, 1)))
    # imposerhop 1: rho = rho0 (1 + rho0 g (zsurf - z) / B)^(1/7), B = c0^2 rho0 / 7
    c = res.case.constants
    b = c.speedsound**2 * 1000.0 / 7.0
    assert c.b == pytest.approx(b)
    expect = 1000.0 * (1 + 1000.0 * 9.81 * (0.21 - p.pos[buf, 2]) / b) ** (1 / 7)
    np.testing.assert_allclose(p.rho[buf], expect, rtol=1e-12)
    np.testing.assert_allclose(p.mass[buf], 1000.0 * DP**2)
    # buffer particles come last, one block per zone
    assert np.all(np.flatnonzero(buf) >= p.n - 40)
    blk = [b for b in res.blocks if b.zone is not None]
    assert len(blk) == 1 and (blk[0].begin, blk[0].count, blk[0].mk) == (p.n - 40, 40, 9)
    assert p.meta["inout_blocks"] == [{"zone": 0, "mk": 9, "begin": p.n - 40, "count": 40}]


def test_fluid_drawn_in_an_inlet_buffer_is_removed(tmp_path):
    ref = generate(load_case(channel(tmp_path, line_zone(), name="A_Def.xml")))
    res = generate(load_case(channel(tmp_path, line_zone(), x0=-0.1, lx=2.1, name="B_Def.xml")))
    # fluid at x = -0.08..-0.02 (4 columns x 10 rows) gives way to the buffer; x=-0.1 stays
    nf = res.pset.count(ParticleType.FLUID)
    assert nf == ref.pset.count(ParticleType.FLUID) + 10
    assert res.pset.count(ParticleType.BUFFER) == 40
    assert res.fills[0].removed == 40 and res.fills[0].converted == 0


def test_outlet_converts_fluid_and_computes_zsurf(tmp_path):
    # water drawn up to x = 2.1: the outlet buffer (x 1.93..2.01 behind the plane at x=2.01,
    # inward -x) ... holds the columns x = 2.02..2.08 of the drawn water
    res = generate(load_case(channel(tmp_path, outlet_zone(), x0=0.0, lx=2.1)))
    f = res.fills[0]
    assert f.converted == 40 and f.removed == 0
    assert f.zone.zsurf == pytest.approx(0.2)  # top fluid row near the zone
    assert res.pset.count(ParticleType.BUFFER) == 40  # no generated point above zsurf or on
    buf = res.pset.ptype == ParticleType.BUFFER
    np.testing.assert_allclose(np.unique(np.round(res.pset.pos[buf, 0], 9)),
                               [2.02, 2.04, 2.06, 2.08])
    np.testing.assert_allclose(res.pset.vel[buf], 0.0)  # extrapolated: starts at rest


def test_sloping_zone_rows_are_behind_the_plane(tmp_path):
    # a line at 30 deg from the vertical; direction is its normal, pointing down-right
    a = math.radians(30.0)
    length = 0.2
    x0, z0 = 1.0, 0.1
    x1, z1 = x0 + length * math.sin(a), z0 + length * math.cos(a)
    zone = f"""<inoutzone><refilling value="0" /><inputtreatment value="1" />
      <layers value="3" />
      <zone2d><line><point x="{x0}" z="{z0}" /><point2 x="{x1}" z="{z1}" />
        <direction x="{-math.cos(a)}" z="{math.sin(a)}" /></line></zone2d>
      <imposevelocity mode="2" /></inoutzone>"""
    case = load_case(write_case(tmp_path, '<setmkbound mk="0" /><drawpoint x="0" y="0" z="0"/>',
                                dp=DP, pmin="0 0 0", pmax="2 0 1", execution_extra=
                                f"<special><inout>{zone}</inout></special>", c0=10.0))
    res = generate(case)
    z = res.case.inout.zones[0]
    buf = res.pset.pos[res.pset.ptype == ParticleType.BUFFER]
    assert len(buf) == 3 * 10
    d = np.sort(np.unique(np.round(z.signed_distance(buf), 9)))
    np.testing.assert_allclose(d, [-0.05, -0.03, -0.01])
    assert np.all(z.in_extent(buf))


def test_3d_box_zone(tmp_path):
    cmds = ('<setmkbound mk="0" /><drawbox><boxfill>bottom</boxfill><point x="0" y="0" z="0" />'
            '<size x="1" y="0.2" z="0.4" /></drawbox>')
    zone = """<inoutzone><refilling value="0" /><inputtreatment value="2" /><layers value="2" />
      <zone3d><box><point x="0.05" y="0.0" z="0.0" /><size x="0" y="0.2" z="0.1" />
        <direction x="1" y="0" z="0" /></box></zone3d>
      <imposevelocity mode="0"><velocity v="0.5" /></imposevelocity></inoutzone>"""
    # pointmax y 0.25: GenCase's drawing box holds floor((pmax - pmin)/dp) nodes per axis,
    # y 0..0.2 here (issue 15)
    res = generate(load_case(write_case(tmp_path, cmds, dp=0.05, pmin="-0.1 0 0",
                                        pmax="1 0.25 0.4",
                                        execution_extra=f"<special><inout>{zone}</inout>"
                                        "</special>", c0=10.0)))
    buf = res.pset.ptype == ParticleType.BUFFER
    # 2 layers x (0.2/0.05 = 4) x (0.1/0.05 = 2), none on the bed (z = 0.025, 0.075)
    assert buf.sum() == 16
    np.testing.assert_allclose(np.unique(res.pset.pos[buf, 0]), [-0.025, 0.025])
    np.testing.assert_allclose(np.unique(res.pset.pos[buf, 1]), [0.025, 0.075, 0.125, 0.175])
    np.testing.assert_allclose(np.unique(res.pset.pos[buf, 2]), [0.025, 0.075])
    np.testing.assert_allclose(res.pset.vel[buf], np.tile([0.5, 0, 0], (16, 1)))


def test_resolved_xml_round_trips_zones(tmp_path):
    path = channel(tmp_path, line_zone() + outlet_zone(), lx=2.1)
    res = generate(load_case(path))
    write_outputs(res, tmp_path / "out", save=set())
    back = load_case(tmp_path / "out" / "Ch.xml")
    assert back.inout == res.case.inout  # computed outlet zsurf written into the resolved XML
    assert back.inout.zones[1].zsurf == pytest.approx(0.2)
    assert [b.zone for b in back.particles if b.zone is not None] == [0, 1]
    assert tuple(back.particles) == tuple(res.blocks)
    again = generate(back)
    np.testing.assert_array_equal(again.pset.pos, res.pset.pos)
    np.testing.assert_array_equal(again.pset.zone, res.pset.zone)
    p = read_particleset(tmp_path / "out" / "Ch.particles.npz")
    np.testing.assert_array_equal(p.zone, res.pset.zone)
    assert p.meta["inout_blocks"] == res.pset.meta["inout_blocks"]


def test_still_reservoir_zone_is_accepted(tmp_path):
    """v = 0 with inputtreatment 2 is a still reservoir (stepsph): it creates nothing and
    takes out what flows into it (the open top of the two-phase dam break)."""
    case = load_case(channel(tmp_path, line_zone(v='v="0"', refilling=0, rhop=0, zmode=None)))
    (z,) = case.inout.zones
    assert z.is_inlet and z.velocity == 0.0 and z.velocity_vector == (0.0, 0.0, 0.0)


# -- bad zones: clear errors before any particle is made --------------------------------------


BAD = [
    ("outside", line_zone(x=-0.15, layers=4), "outside the drawing box"),
    ("zero_dir", line_zone(dx=0, dz=0), "zero direction vector"),
    ("not_normal", line_zone(dx=1, dz=1), "direction is not normal"),
    ("overlap", line_zone() + line_zone(x=-0.03, attrs='mkfluid="2"'), "overlap"),
    ("outflow_v", line_zone(v='v="-0.3"'), "the inlet would outflow"),
    ("outflow_q", line_zone(v='q="-0.05"'), "the inlet would outflow"),
    ("layers0", line_zone(layers=0), "out of range"),
    ("layers251", line_zone(layers=251), "out of range"),
    ("v_and_q", line_zone(v='v="1" q="0.1"'), "exactly one of v or q"),
    ("refill_no_zsurf", line_zone(zmode=None, rhop=0, v='v="1"'), "needs a zsurf"),
    ("convertfluid", line_zone(extra='<convertfluid value="true" />'), "inputtreatment"),
    ("zbottom", line_zone(zsurf='<zsurf value="0.2" /><zbottom value="0" />'), "zbottom"),
    ("rhop_zsurf", line_zone().replace('<imposerhop mode="1" />',
                                       '<imposerhop mode="1"><zsurf value="1" /></imposerhop>'),
     "imposezsurf"),
    ("velmode1", line_zone().replace('imposevelocity mode="0"', 'imposevelocity mode="1"'),
     "mode=1 is not supported"),
    ("zone3d_in_2d", line_zone().replace("zone2d", "zone3d"), "<zone3d> in a 2-D case"),
    ("mk_range", line_zone(attrs='mkfluid="9"'), "out of range"),
]


@pytest.mark.parametrize("name,zones,expect", BAD, ids=[b[0] for b in BAD])
def test_bad_zone_is_a_clear_error(tmp_path, capsys, name, zones, expect):
    path = channel(tmp_path, zones)
    with pytest.raises(CaseError) as info:
        load_case(path)
    err = info.value
    assert expect in str(err)
    assert err.file == str(path) and err.line is not None and err.element
    assert gencase_main([str(path), str(tmp_path / "out")]) == 2
    out = capsys.readouterr()
    assert expect in out.err and "Traceback" not in out.err
    assert not (tmp_path / "out").exists()  # nothing made


def test_userefilling_is_rejected(tmp_path):
    with pytest.raises(CaseError, match="refilling value"):
        load_case(channel(tmp_path, line_zone(), options='<userefilling value="true" />'))


def test_more_than_16_zones(tmp_path):
    zones = "".join(line_zone(x=0.1 * k + 0.2, layers=1, attrs=f'mkfluid="{k}"')
                    for k in range(17))
    path = write_case(tmp_path, CHANNEL.format(x0=0, lx=2), dp=DP, pmin="-0.2 0 -0.1",
                      pmax="2.2 0 0.6", execution_extra=f"<special><inout>{zones}</inout>"
                      "</special>", constants="")
    text = path.read_text().replace('fluidcount="9"', 'fluidcount="20"')
    path.write_text(text)
    with pytest.raises(CaseError, match="17 inout zones; expected at most 16"):
        load_case(path)


def test_zone_outside_absolute_simulation_domain(tmp_path):
    params = ('<simulationdomain><posmin x="-0.05" y="default" z="default" />'
              '<posmax x="default" y="default" z="default" /></simulationdomain>')
    with pytest.raises(CaseError, match="outside <simulationdomain> along x"):
        load_case(channel(tmp_path, line_zone(), params=params))


def test_zone_mk_also_drawn_as_fluid(tmp_path):
    with pytest.raises(CaseError, match="mkfluid=0 for its buffer"):
        generate(load_case(channel(tmp_path, line_zone(attrs='mkfluid="0"'))))


def test_vtk_preview_shows_zones(tmp_path):
    import meshio

    res = generate(load_case(channel(tmp_path, line_zone())))
    out = write_outputs(res, tmp_path / "o", save={"vtkall"})
    mesh = meshio.read(out["vtk_all"])
    np.testing.assert_array_equal(mesh.point_data["Zone"], res.pset.zone)
