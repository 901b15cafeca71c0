"""Two-phase cases, case side: <phases>, fillair, per-phase mass/density, phase array."""

from __future__ import annotations

import math

import numpy as np
import pytest
from xmlcase_helpers import write_case

from xmlcase import CaseError, load_case
from xmlcase.gencase import generate, write_outputs
from xmlcase.particleset import ParticleType, read_particleset
from xmlcase.phases import PhaseKind

DP = 0.05
G = 9.81
PHASES = '<phases><phase mkfluid="1" type="air" rhop0="1.18" gamma="1.4" /></phases>'
# closed 1 m x 1 m tank: water 0.05..0.5 (10 rows x 19 columns), air above it (9 rows)
TANK = """
<setmkfluid mk="0" />
<drawbox><boxfill>solid</boxfill><point x="0" y="-1" z="0" /><size x="1" y="2" z="0.5" />
</drawbox>
<setmkbound mk="0" />
<drawbox><boxfill>all</boxfill><point x="0" y="-1" z="0" /><size x="1" y="2" z="1" /></drawbox>
<fillair mk="1"><point x="0" y="-1" z="0" /><size x="1" y="2" z="1" /></fillair>
"""


def tank(tmp_path, commands=TANK, phases=PHASES, name="Two_Def.xml", **kw):
    return write_case(tmp_path, commands, name=name, dp=DP, pmin="-0.1 0 -0.1",
                      pmax="1.1 0 1.1", casedef_extra=phases, **kw)


def test_two_layer_tank_counts_phase_and_masses(tmp_path):
    case = load_case(tank(tmp_path, params='<parameter key="TwoPhaseChi" value="50" />'
                          '<parameter key="TwoPhaseBeta" value="0.02" />'))
    assert case.phases is not None and case.phases.chi == 50 and case.phases.beta == 0.02
    res = generate(case)
    p = res.pset
    fluid = p.ptype == ParticleType.FLUID
    air = p.phase == PhaseKind.AIR
    assert p.count(ParticleType.FIXED) == 80  # perimeter of a 21 x 21 node square
    assert np.count_nonzero(fluid & ~air) == 19 * 10
    assert np.count_nonzero(air) == 19 * 9 and np.all(fluid[air])
    assert np.all(p.mk[air] == 2) and np.all(p.mk[fluid & ~air] == 1)
    np.testing.assert_allclose(p.mass[air], 1.18 * DP**2)
    np.testing.assert_allclose(p.mass[fluid & ~air], 1000.0 * DP**2)
    # no air below the water, none outside the tank
    assert p.pos[air, 2].min() > p.pos[fluid & ~air, 2].max()
    assert p.pos[air, 0].min() > 0 and p.pos[air, 0].max() < 1
    # hswl from the water alone: 0.5 - 0.05; c0 = 20 sqrt(g hswl); air c0 auto gives the air
    # the water's B (Colagrossi & Landrini 2003): c0_air = sqrt(1.4 B / 1.18)
    c = res.case.constants
    assert c.hswl == pytest.approx(0.45)
    c0 = 20 * math.sqrt(G * 0.45)
    assert c.speedsound == pytest.approx(c0)
    ph = res.case.phases.air[0]
    b_air = c0**2 * 1000.0 / 7.0
    assert ph.speedsound == pytest.approx(math.sqrt(1.4 * b_air / 1.18))
    assert ph.b == pytest.approx(b_air)
    # air hydrostatic under its own Tait EOS below the top air row (z = 0.95)
    za = p.pos[air, 2]
    np.testing.assert_allclose(p.rho[air], 1.18 * (1 + 1.18 * G * (0.95 - za) / b_air)
                               ** (1 / 1.4), rtol=1e-12)
    # water: hydrostatic below z = 0.5 plus the weight of 0.45 m of air
    zw = p.pos[fluid & ~air, 2]
    b_w = c0**2 * 1000 / 7
    pw = 1000 * G * (0.5 - zw) + 1.18 * G * 0.45
    np.testing.assert_allclose(p.rho[fluid & ~air], 1000 * (1 + pw / b_w) ** (1 / 7),
                               rtol=1e-12)
    assert res.summary()["air"] == 171


def test_resolved_xml_round_trips_phases(tmp_path):
    res = generate(load_case(tank(tmp_path)))
    out = write_outputs(res, tmp_path / "o", save=set())
    back = load_case(out["xml"])
    assert back.phases == res.case.phases
    again = generate(back)
    np.testing.assert_array_equal(again.pset.rho, res.pset.rho)
    pset = read_particleset(out["particles"])
    np.testing.assert_array_equal(pset.phase, res.pset.phase)
    assert pset.meta["phases"][0]["mass"] == pytest.approx(1.18 * DP**2)
    # another dp regenerates the phase constants
    finer = generate(load_case(out["xml"], dp=0.025))
    assert finer.case.phases.air[0].mass == pytest.approx(1.18 * 0.025**2)


def test_single_phase_has_no_phase_array(tmp_path):
    res = generate(load_case(tank(tmp_path, commands=TANK.split("<fillair")[0], phases="")))
    assert res.case.phases is None and res.pset.phase is None
    assert "phase" not in np.load(write_outputs(res, tmp_path / "o", save=set())["particles"])


def test_fillair_whole_domain_and_rhopgradient_1(tmp_path):
    cmds = TANK.replace('<fillair mk="1"><point x="0" y="-1" z="0" /><size x="1" y="2" z="1" />'
                        '</fillair>', '<fillair mk="1" />')
    text = tank(tmp_path, commands=cmds, constants='<rhopgradient value="1" />')
    res = generate(load_case(text))
    air = res.pset.phase == 1
    # the whole drawing box but the 80 walls and 190 water nodes: 24 x 24 nodes, as GenCase
    # keeps floor((pmax - pmin)/dp) nodes per axis (the row at pointmax is not in it; issue 15)
    assert air.sum() == 24 * 24 - 80 - 190
    np.testing.assert_allclose(res.pset.rho[air], 1.18)


@pytest.mark.parametrize("phases,cmds,expect", [
    (PHASES.replace('type="air"', 'type="aire"'), TANK, "did you mean 'air'"),
    ('<phases><phase mkfluid="0" type="water" rhop0="998" /></phases>', TANK,
     "takes rhop0 from <constantsdef>"),
    (PHASES.replace("</phases>", '<phase mkfluid="1" type="air" /></phases>'), TANK,
     "two phases"),
    ("", TANK, "mkfluid 1 is not an air phase"),
    (PHASES.replace('mkfluid="1"', 'mkfluid="9"'), TANK, "out of range"),
    (PHASES.replace('gamma="1.4"', 'gamma="0"'), TANK, "must be > 0"),
])
def test_bad_phases(tmp_path, phases, cmds, expect):
    with pytest.raises(CaseError) as info:
        load_case(tank(tmp_path, commands=cmds, phases=phases))
    assert expect in str(info.value) and info.value.line is not None


INLET = """<special><inout><inoutzone>
  <refilling value="1" /><inputtreatment value="2" /><layers value="2" />
  <zone2d><line><point x="0.025" z="0.025" /><point2 x="0.025" z="0.525" />
    <direction x="1" z="0" /></line></zone2d>
  <imposevelocity mode="0"><velocity q="0.05" /></imposevelocity>
  <imposerhop mode="1" /><imposezsurf mode="0"><zsurf value="0.5" /></imposezsurf>
</inoutzone></inout></special>"""


def test_two_phase_with_inlet_zone(tmp_path):
    # the tank's left wall is open: the inlet buffer (x -0.05..0.025) replaces water and air
    cmds = TANK.replace("<boxfill>all</boxfill>", "<boxfill>bottom | top | right</boxfill>")
    res = generate(load_case(tank(tmp_path, commands=cmds, execution_extra=INLET)))
    p = res.pset
    buf = p.ptype == ParticleType.BUFFER
    assert buf.sum() == 2 * 10 and np.all(p.phase[buf] == 0)  # water rows z 0.05..0.5
    assert res.fills[0].removed == 10  # the water of the x = 0 column (zone z 0.025..0.525)
    np.testing.assert_allclose(p.vel[buf, 0], 0.05 / 0.475)  # depth = zsurf - zlow
    z = res.case.inout.zones[0]
    assert not np.any(z.buffer_mask(p.pos[p.phase == 1], DP))  # no air left in the buffer


AIR_INLET = """<inoutzone mkfluid="2">
  <refilling value="0" /><inputtreatment value="1" /><layers value="2" />
  <zone2d><line><point x="0.025" z="0.525" /><point2 x="0.025" z="0.975" />
    <direction x="1" z="0" /></line></zone2d>
  <imposevelocity mode="2" /><imposerhop mode="0" />
</inoutzone>"""
AIR2 = PHASES.replace("</phases>", '<phase mkfluid="2" type="air" rhop0="1.18" gamma="1.4" />'
                      "</phases>")


def test_air_inlet_zone_has_an_air_buffer(tmp_path):
    # an air zone (mkfluid 2 is an air phase) above the water inlet of the open-left tank:
    # 2 layers x 9 rows (z 0.55..0.95) of air buffer, the air of the x = 0 column converted
    cmds = TANK.replace("<boxfill>all</boxfill>", "<boxfill>bottom | top | right</boxfill>")
    extra = INLET.replace("</inout>", AIR_INLET + "</inout>")
    res = generate(load_case(tank(tmp_path, commands=cmds, phases=AIR2, execution_extra=extra)))
    p = res.pset
    buf = p.ptype == ParticleType.BUFFER
    water_buf = buf & (p.zone == 0)
    air_buf = buf & (p.zone == 1)
    assert water_buf.sum() == 2 * 10 and np.all(p.phase[water_buf] == 0)
    assert air_buf.sum() == 2 * 9 and np.all(p.phase[air_buf] == PhaseKind.AIR)
    assert res.fills[1].converted == 9 and res.fills[1].removed == 0
    np.testing.assert_allclose(p.mass[air_buf], 1.18 * DP**2)
    np.testing.assert_allclose(p.rho[air_buf], 1.18)
    np.testing.assert_allclose(p.vel[air_buf], 0.0)
    # hswl (hence c0) from the water alone, not the air buffer
    assert res.case.constants.hswl == pytest.approx(0.45)


def test_zone_with_a_drawn_air_mk_is_refused(tmp_path):
    zone = INLET.replace("<inoutzone>", '<inoutzone mkfluid="1">')
    with pytest.raises(CaseError, match="drawing also makes ordinary fluid with mkfluid=1"):
        generate(load_case(tank(tmp_path, execution_extra=zone)))


def test_air_bubble_under_water_carries_the_water_above(tmp_path):
    # water 0.05..0.9 in the closed tank, an air box z 0.2..0.3 (3 rows) inside it
    cmds = TANK.replace('size x="1" y="2" z="0.5"', 'size x="1" y="2" z="0.9"').split(
        "<fillair")[0] + ('<setmkfluid mk="1" /><drawbox><boxfill>solid</boxfill>'
                          '<point x="0.4" y="-1" z="0.2" /><size x="0.2" y="2" z="0.1" />'
                          '</drawbox>')
    res = generate(load_case(tank(tmp_path, commands=cmds)))
    p = res.pset
    air = p.phase == 1
    assert air.sum() == 5 * 3
    b_w = res.case.constants.b
    ph = res.case.phases.air[0]
    for k in np.flatnonzero(air):
        z = p.pos[k, 2]
        # above the node: air rows up to 0.3, then water 0.35..0.9 (12 rows)
        pk = G * DP * (1.18 * round((0.3 - z) / DP) + 1000.0 * 12)
        assert p.rho[k] == pytest.approx(1.18 * (1 + pk / ph.b) ** (1 / 1.4), rel=1e-12)
    below = (~air) & (p.ptype == ParticleType.FLUID) & (np.abs(p.pos[:, 0] - 0.5) < 1e-9) & (
        np.abs(p.pos[:, 2] - 0.1) < 1e-9)
    pw = G * DP * (1000.0 * 12 + 1.18 * 3 + 1000.0 * 1)  # z = 0.15 row, then the node at 0.1
    assert p.rho[below][0] == pytest.approx(1000 * (1 + pw / b_w) ** (1 / 7), rel=1e-12)


def test_vtk_preview_shows_phase(tmp_path):
    import meshio

    res = generate(load_case(tank(tmp_path)))
    out = write_outputs(res, tmp_path / "o", save={"vtkall"})
    np.testing.assert_array_equal(meshio.read(out["vtk_all"]).point_data["Phase"],
                                  res.pset.phase)


# DualSPHysics 4.0 LiquidGas vocabulary (shared/reference/dualsphysics.md s. 6): per-phase
# properties linked to fluid mks, FlowType 2, MPCoefficient for the gas cohesion.
LIQUID_GAS = """
<properties>
  <links><link mkfluid="0" property="water" /><link mkfluid="1" property="air" />
         <link mkbound="0" property="steel" /></links>
  <property name="water"><rhop0 value="1000" /><gamma value="7" /><cs0 value="24.14" />
    <phasetype value="0" /></property>
  <property name="air" rhop0="1.18" gamma="1.4" cs0="343.28" phasetype="1" />
  <property name="steel" />
</properties>
"""


def test_liquid_gas_properties_give_the_gas_its_own_sound_speed(tmp_path):
    case = load_case(tank(tmp_path, phases=LIQUID_GAS,
                          params='<parameter key="FlowType" value="2" />'
                          '<parameter key="MPCoefficient" value="0.5" />'))
    (air,) = case.phases.air
    assert air.mkfluid == 1 and air.rhop0 == 1.18 and air.gamma == 1.4
    assert air.speedsound == 343.28 and not air.speedsound_auto
    res = generate(case)
    (air,) = res.case.phases.air
    assert air.b == pytest.approx(343.28**2 * 1.18 / 1.4)  # B = cs0^2 rho0 / gamma
    # DualSPHysics' gas cohesion p -= a rho^2, a = 1.5 MPCoefficient h g rho0_w / rho0_gas
    h = res.case.constants.h
    assert res.case.phases.beta == pytest.approx(1.5 * 0.5 * h * 9.81 * 1000.0 / 1.18)
    assert np.count_nonzero(res.pset.phase == PhaseKind.AIR) == 19 * 9


def test_liquid_gas_resolved_case_keeps_the_cohesion(tmp_path):
    xml = tank(tmp_path, phases=LIQUID_GAS, params='<parameter key="FlowType" value="2" />'
               '<parameter key="MPCoefficient" value="1" />')
    res = generate(load_case(xml))
    out = tmp_path / "out"
    write_outputs(res, out)
    back = load_case(next(out.glob("*.xml")))
    assert back.phases.beta == pytest.approx(res.case.phases.beta) and back.phases.beta > 0
    assert back.phases.air[0].speedsound == 343.28


@pytest.mark.parametrize("props, msg", [
    (LIQUID_GAS.replace('property="air"', 'property="aire"'), "aire"),
    (LIQUID_GAS.replace('phasetype="1"', 'phasetype="3"'), "phasetype"),
    (LIQUID_GAS.replace(' cs0="343.28"', ""), "cs0"),
    (LIQUID_GAS + PHASES, "twice"),
])
def test_liquid_gas_properties_errors_name_the_problem(tmp_path, props, msg):
    with pytest.raises(CaseError, match=msg):
        load_case(tank(tmp_path, phases=props))


def test_properties_without_a_gas_are_single_phase(tmp_path):
    props = LIQUID_GAS.replace('<link mkfluid="1" property="air" />', "")
    no_air = TANK.split("<fillair")[0]
    case = load_case(tank(tmp_path, phases=props, commands=no_air))
    assert case.phases is None
