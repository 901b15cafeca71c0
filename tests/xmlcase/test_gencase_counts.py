"""Particle counts and spacing of gencase against analytic lattice counts and DualSPHysics runs.

DualSPHysics figures (xml-case-format.md §1.1 and §1.7, GenCase v5.0/v5.4 runs): the minimal 2-D
dam break gives 3,341 particles (341 bound, 3,000 fluid, c0 48.12 m/s, h 0.014142 m); the 2-D
validation dam break at dp 0.01 gives 21,001 (1,001 bound + 20,000 fluid), hswl 1.99 m,
speedsystem 4.41836 m/s, c0 88.3672 m/s, B 1,115,537 Pa, h 0.0141421 m, mass 0.1 kg.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial import cKDTree
from xmlcase_helpers import box, write_case

import templates
from xmlcase import load_case
from xmlcase.gencase import generate
from xmlcase.particleset import ParticleType

DATA = Path(__file__).parent / "data"


def gen(path: Path):
    return generate(load_case(path))


def test_minimal_case_matches_dualsphysics():
    res = gen(DATA / "Minimal2D_Def.xml")
    s = res.summary()
    assert (s["total"], s["bound"], s["fluid"]) == (3341, 341, 3000)
    assert s["mk"] == {"10": 341, "1": 3000}
    assert s["c0"] == pytest.approx(48.12, abs=0.005)
    assert s["h"] == pytest.approx(0.014142, rel=1e-4)


def test_val2d_dambreak_matches_dualsphysics(tmp_path):
    path = templates.write("dambreak2d", tmp_path)
    res = gen(path)
    s = res.summary()
    assert (s["total"], s["bound"], s["fluid"]) == (21001, 1001, 20000)
    assert s["hswl"] == pytest.approx(1.99, abs=1e-9)
    assert s["speedsystem"] == pytest.approx(4.41836, abs=5e-6)
    assert s["c0"] == pytest.approx(88.3672, abs=5e-5)
    assert s["b"] == pytest.approx(1_115_537, abs=1.0)
    assert s["h"] == pytest.approx(0.0141421, abs=1e-7)
    assert s["mass_fluid"] == pytest.approx(0.1) and s["mass_bound"] == pytest.approx(0.1)
    d, _ = cKDTree(res.pset.pos).query(res.pset.pos, k=2)
    assert d[:, 1].min() == pytest.approx(0.01, rel=1e-9)  # minimum spacing is dp


@pytest.mark.parametrize("lx,lz", [(1.0, 0.5), (0.7, 1.3), (2.0, 2.0)])
def test_solid_box_2d_count_is_analytic(tmp_path, lx, lz):
    dp = 0.1
    p = write_case(tmp_path, '<setmkfluid mk="0" />' + box("0 -1 0", f"{lx} 2 {lz}"), dp=dp)
    res = gen(p)
    nx, nz = round(lx / dp) + 1, round(lz / dp) + 1
    assert res.pset.n == nx * nz


def test_solid_box_3d_count_and_spacing(tmp_path):
    dp = 0.05
    p = write_case(tmp_path, '<setmkfluid mk="0" />' + box("0 0 0", "0.5 0.3 0.4"), dp=dp,
                   pmin="-0.2 -0.2 -0.2", pmax="1 1 1")
    res = gen(p)
    assert res.case.dim == 3
    assert res.pset.n == 11 * 7 * 9
    d, _ = cKDTree(res.pset.pos).query(res.pset.pos, k=2)
    assert d[:, 1].min() == pytest.approx(dp, rel=1e-9)
    assert d[:, 1].max() == pytest.approx(dp, rel=1e-9)


@pytest.mark.parametrize("mode,x0,x1,count", [
    ("full", 0.05, 0.95, 10), ("full", 0.04, 0.96, 11), ("full", 0.06, 0.94, 9),
    ("full", 0.0, 0.9, 10), ("full", 0.049, 0.951, 11), ("full", 0.051, 0.949, 9),
    ("solid", 0.05, 0.95, 8), ("solid", 0.04, 0.96, 9), ("solid", 0.0, 0.9, 8),
    ("solid", 0.051, 0.949, 7), ("face", 0.05, 0.95, 10), ("face", 0.06, 0.94, 9),
])
def test_box_corners_go_to_the_nearest_node(tmp_path, mode, x0, x1, count):
    # GenCase v5.0.229 count: a 2-D square box x0..x1 (x and z) at dp 0.1, pointmin -1.
    # full: corners rounded to the nearest node, a half-way corner rounds up (0.05 -> 0.1,
    # 0.95 -> 1.0); solid: full less its surface layer; face: full less solid
    cmds = (f'<setdrawmode mode="{mode}" /><setmkfluid mk="0" />'
            + box(f"{x0} -1 {x0}", f"{x1 - x0} 2 {x1 - x0}"))
    n = gen(write_case(tmp_path, cmds)).pset.n
    assert n == (count * count if mode != "face" else count * count - (count - 2) ** 2)


def test_default_draw_mode_is_solid(tmp_path):
    # GenCase v5.0.229 count: without setdrawmode, box 0.05..0.95 at dp 0.1 gives 8 x 8 = 64
    text = write_case(tmp_path, '<setmkfluid mk="0" />' + box("0.05 -1 0.05", "0.9 2 0.9"))
    path = tmp_path / "S_Def.xml"
    path.write_text(text.read_text().replace('<setdrawmode mode="full" />', ""))
    assert gen(path).pset.n == 64


def test_box_faces_2d_and_3d(tmp_path):
    p = write_case(tmp_path, '<setmkbound mk="0" />' + box("0 -1 0", "2 2 1", "bottom | top"),
                   c0=10)
    assert gen(p).pset.n == 2 * 21
    p = write_case(tmp_path, '<setmkbound mk="0" />' + box("0 0 0", "1 1 1", "all"),
                   pmin="-1 -1 -1", pmax="2 2 2", name="B3_Def.xml", c0=10)
    assert gen(p).pset.n == 11**3 - 9**3  # closed cube surface


def test_later_drawing_wins(tmp_path):
    cmds = ('<setmkfluid mk="0" />' + box("0 -1 0", "1 2 1") +
            '<setmkbound mk="3" />' + box("0 -1 0", "1 2 1", "bottom | left"))
    res = gen(write_case(tmp_path, cmds))
    s = res.summary()
    assert s["bound"] == 21 and s["fluid"] == 121 - 21
    assert s["mk"] == {str(3 + 9 + 1): 21, "1": 100}


def test_drawmode_wire_and_face(tmp_path):
    cmds = '<setmkbound mk="0" /><setdrawmode mode="wire" />' + box("0 0 0", "1 1 1")
    p = write_case(tmp_path, cmds, pmin="-1 -1 -1", pmax="2 2 2", c0=10)
    assert gen(p).pset.n == 8 + 12 * 9  # cube edges
    cmds = '<setmkbound mk="0" /><setdrawmode mode="face" />' + box("0 0 0", "1 1 1")
    p = write_case(tmp_path, cmds, pmin="-1 -1 -1", pmax="2 2 2", name="F_Def.xml", c0=10)
    assert gen(p).pset.n == 11**3 - 9**3


def _poly(pts):
    return "<drawpolygon>" + "".join(
        f'<point x="{x}" y="0" z="{z}" />' for x, z in pts) + "</drawpolygon>"


def test_polygon_triangle_count_is_analytic(tmp_path):
    # right triangle with legs n dp: nodes i, j >= 0, i + j <= n -> (n+1)(n+2)/2
    n = 10
    cmds = '<setmkfluid mk="0" />' + _poly([(0, 0), (1, 0), (0, 1)])
    assert gen(write_case(tmp_path, cmds)).pset.n == (n + 1) * (n + 2) // 2


def test_polygon_rectangle_equals_box(tmp_path):
    cmds = '<setmkfluid mk="0" />' + _poly([(0, 0), (1.5, 0), (1.5, 0.7), (0, 0.7)])
    assert gen(write_case(tmp_path, cmds)).pset.n == 16 * 8


def test_drawline_counts(tmp_path):
    cmds = ('<setmkbound mk="0" /><drawline><point x="0" y="0" z="0" />'
            '<point x="1" y="0" z="0" /></drawline>'
            '<drawline><point x="0" y="0" z="0.5" /><point x="1" y="0" z="1.5" /></drawline>')
    assert gen(write_case(tmp_path, cmds, c0=10)).pset.n == 11 + 11


def test_fillpoint_fills_closed_tank(tmp_path):
    cmds = ('<setmkbound mk="0" />' + box("0 -1 0", "1 2 1", "all") +
            '<setmkfluid mk="0" /><fillpoint x="0.5" y="0" z="0.5"><modefill>void</modefill>'
            "</fillpoint>")
    s = gen(write_case(tmp_path, cmds)).summary()
    assert s["bound"] == 40 and s["fluid"] == 81


def test_fillbox_limits_the_fill(tmp_path):
    cmds = ('<setmkbound mk="0" />' + box("0 -1 0", "2 2 1", "bottom | left | right") +
            '<setmkfluid mk="0" /><fillbox x="1" y="0" z="0.2"><modefill>void</modefill>'
            '<point x="0" y="-1" z="0" /><size x="2" y="2" z="0.5" /></fillbox>')
    s = gen(write_case(tmp_path, cmds)).summary()
    # GenCase v5.0.229 count: the fillbox takes its inner nodes, x 0.1..1.9, z 0.1..0.4
    assert s["fluid"] == 19 * 4


def test_setmkvoid_erases(tmp_path):
    cmds = ('<setmkfluid mk="0" />' + box("0 -1 0", "1 2 1") + "<setmkvoid />" +
            box("0 -1 0", "0.4 2 1"))
    assert gen(write_case(tmp_path, cmds)).pset.n == 121 - 5 * 11


def test_move_and_matrix_stack(tmp_path):
    cmds = ('<setmkfluid mk="0" /><matrixstack mode="push" /><move x="1" y="0" z="0" />'
            + box("0 -1 0", "0.5 2 0.5") + '<matrixstack mode="pop" />' +
            box("0 -1 0", "0.5 2 0.5"))
    res = gen(write_case(tmp_path, cmds))
    assert res.pset.n == 2 * 36
    assert res.pset.pos[:, 0].max() == pytest.approx(1.5)


def test_rotate_90_swaps_box_axes(tmp_path):
    cmds = ('<setmkfluid mk="0" /><rotate ang="90" x="0" y="1" z="0" />' +
            box("0 -1 0", "1 2 0.5"))
    res = gen(write_case(tmp_path, cmds))
    assert res.pset.n == 11 * 6
    assert np.ptp(res.pset.pos[:, 2]) == pytest.approx(1.0)


def test_rotate_45_area(tmp_path):
    side, dp = 1.0, 0.02
    cmds = ('<setmkfluid mk="0" /><move x="1" y="0" z="0" /><rotate ang="45" x="0" y="1" z="0" />'
            + box("0 -1 0", f"{side} 2 {side}"))
    n = gen(write_case(tmp_path, cmds, dp=dp)).pset.n
    # a lattice count differs from area/dp^2 by at most a perimeter term (4 side / dp)
    assert abs(n - (side / dp) ** 2) <= 4 * side / dp


def test_drawextrude_profile_surface_3d(tmp_path):
    cmds = ('<setmkbound mk="0" /><drawextrude><extrude x="0" y="0.5" z="0" />'
            '<point x="0" y="0" z="0" /><point x="1" y="0" z="0" /></drawextrude>')
    p = write_case(tmp_path, cmds, pmin="-1 -1 -1", pmax="2 2 2", c0=10)
    assert gen(p).pset.n == 11 * 6


def test_drawprism_solid_is_extruded_triangle(tmp_path):
    # base points in right-handed order about the sweep (the top along the base's normal)
    pts = [(0, 0, 0), (0, 0, 1), (1, 0, 0), (0, 0.5, 0), (0, 0.5, 1), (1, 0.5, 0)]
    cmds = '<setmkfluid mk="0" /><drawprism>' + "".join(
        f'<point x="{x}" y="{y}" z="{z}" />' for x, y, z in pts) + "</drawprism>"
    p = write_case(tmp_path, cmds, pmin="-1 -1 -1", pmax="2 2 2")
    assert gen(p).pset.n == 66 * 6
    # the other order draws the faces only: the two end triangles (66 nodes each) and, on the
    # 4 layers between, the triangle's outline (3 x 11 - 3 = 30): 132 + 120 = 252, as
    # GenCase v5.0.229 gives
    pts = pts[:1] + pts[2:3] + pts[1:2] + pts[3:4] + pts[5:6] + pts[4:5]
    cmds = '<setmkfluid mk="0" /><drawprism>' + "".join(
        f'<point x="{x}" y="{y}" z="{z}" />' for x, y, z in pts) + "</drawprism>"
    assert gen(write_case(tmp_path, cmds, pmin="-1 -1 -1", pmax="2 2 2")).pset.n == 252


def test_mk_numbering_and_order(tmp_path):
    cmds = ('<setmkfluid mk="2" />' + box("0 -1 0", "0.5 2 0.5") +
            '<setmkbound mk="1" />' + box("1 -1 0", "0.5 2 0.5"))
    res = gen(write_case(tmp_path, cmds))
    p = res.pset
    assert list(np.unique(p.mk)) == [3, 11]
    assert np.all(p.ptype[:36] == ParticleType.FIXED) and np.all(p.mk[:36] == 11)
    assert np.all(p.ptype[36:] == ParticleType.FLUID) and np.all(p.mk[36:] == 3)
    assert np.array_equal(p.idp, np.arange(p.n))


def test_hydrostatic_initial_density(tmp_path):
    res = gen(DATA / "Minimal2D_Def.xml")
    p, c = res.pset, res.case.constants
    fl = p.ptype == ParticleType.FLUID
    depth = 0.6 - p.pos[fl, 2]  # column top particle at z = 0.6
    expect = c.rhop0 * (1 + c.rhop0 * 9.81 * depth / c.b) ** (1 / c.gamma)
    np.testing.assert_allclose(p.rho[fl], expect, rtol=1e-12)
    assert np.all(p.rho[~fl] == c.rhop0)  # boundaries at rho0, as DualSPHysics


def test_bound_rhop_init_hydrostatic(tmp_path):
    path = templates.write("stilltank", tmp_path, dp=0.05)
    res = gen(path)
    p, c = res.pset, res.case.constants
    bottom = (p.ptype == ParticleType.FIXED) & np.isclose(p.pos[:, 2], 0.0)
    mid = bottom & (p.pos[:, 0] > 0.5) & (p.pos[:, 0] < 1.5)
    # bottom under 0.9 m of water: Tait density for a 0.9 m depth
    expect = c.rhop0 * (1 + c.rhop0 * 9.81 * 0.9 / c.b) ** (1 / c.gamma)
    np.testing.assert_allclose(p.rho[mid], expect, rtol=1e-12)
    top = (p.ptype == ParticleType.FIXED) & (p.pos[:, 2] > 1.0)
    assert np.all(p.rho[top] == c.rhop0)


def test_rhopgradient_3_uses_max_height(tmp_path):
    cmds = ('<setmkfluid mk="0" />' + box("0 -1 0", "0.5 2 1") + box("1 -1 0", "0.5 2 0.5"))
    p = write_case(tmp_path, cmds, constants="", dp=0.1)
    text = p.read_text().replace('<rhop0 value="1000" />',
                                 '<rhop0 value="1000" /><rhopgradient value="3" />')
    p.write_text(text)
    res = gen(p)
    ps, c = res.pset, res.case.constants
    expect = c.rhop0 * (1 + c.rhop0 * 9.81 * (1.0 - ps.pos[:, 2]) / c.b) ** (1 / c.gamma)
    np.testing.assert_allclose(ps.rho, expect, rtol=1e-12)


def test_initial_velocity(tmp_path):
    extra = '<initials><velocity mkfluid="0" x="1.5" y="0" z="-0.5" /></initials>'
    p = write_case(tmp_path, '<setmkfluid mk="0" />' + box("0 -1 0", "0.3 2 0.3"),
                   casedef_extra=extra)
    v = gen(p).pset.vel
    assert np.all(v == [1.5, 0.0, -0.5])


def test_hdp_and_explicit_constants(tmp_path):
    p = write_case(tmp_path, '<setmkfluid mk="0" />' + box("0 -1 0", "1 2 1"),
                   constants="")
    text = p.read_text().replace('<coefh value="1.0" />', '<hdp value="1.5" />').replace(
        '<speedsound value="0" auto="true" />', '<speedsound value="30" auto="false" />')
    p.write_text(text)
    c = gen(p).case.constants
    assert c.h == pytest.approx(0.15) and c.speedsound == 30.0
    assert c.b == pytest.approx(30.0**2 * 1000 / 7)
    assert c.massfluid == pytest.approx(1000 * 0.1**2)


def test_c0_floor_is_ten_sqrt_gh(tmp_path):
    p = write_case(tmp_path, '<setmkfluid mk="0" />' + box("0 -1 0", "1 2 1"))
    p.write_text(p.read_text().replace('<coefsound value="20" />', '<coefsound value="2" />'))
    c = gen(p).case.constants
    # hswl = 1.0 (fluid z 0..1, no walls); coefsound 2 -> 2 sqrt(g hswl) < 10 sqrt(g hswl)
    assert c.hswl == pytest.approx(1.0)
    assert c.speedsound == pytest.approx(10 * math.sqrt(9.81 * 1.0))


def test_rotated_box_faces_match_swapped_faces(tmp_path):
    # rotating 90 degrees about y maps the local bottom (z = 0) onto a world x face
    cmds = ('<setmkbound mk="0" /><rotate ang="90" x="0" y="1" z="0" />' +
            box("0 -1 0", "1 2 0.5", "bottom"))
    res = gen(write_case(tmp_path, cmds, c0=10))
    assert res.pset.n == 11  # one row of nodes along the former x extent
    assert np.ptp(res.pset.pos[:, 0]) == pytest.approx(0.0)


def test_shapeout_writes_vtk(tmp_path):
    import meshio

    from xmlcase.gencase import write_outputs

    cmds = ('<shapeout file="tank" /><setmkfluid mk="0" />' + box("0 -1 0", "1 2 1"))
    res = gen(write_case(tmp_path, cmds))
    out = write_outputs(res, tmp_path / "o")
    m = meshio.read(out["shape_tank"])
    assert len(m.points) == 8 and "hexahedron" in m.cells_dict


def test_commented_out_and_inactive_elements_are_skipped(tmp_path):
    cmds = ('<setmkfluid mk="0" comment="water" />' + box("0 -1 0", "1 2 1") +
            '<_drawbox><point x="2" y="0" z="0" /></_drawbox>' +
            '<drawbox active="false"><point x="2" y="-1" z="0" /><size x="0.5" y="2" z="0.5" />'
            "</drawbox>")
    assert gen(write_case(tmp_path, cmds)).pset.n == 121


def test_runlist_repeats_a_named_list(tmp_path):
    from xmlcase_helpers import case_xml

    text = case_xml('<setmkfluid mk="0" /><runlist name="col" times="3" />').replace(
        "</mainlist>", '</mainlist><list name="col">' + box("0 -1 0", "0.2 2 0.2") +
        '<move x="0.5" y="0" z="0" /></list>')
    path = tmp_path / "R_Def.xml"
    path.write_text(text)
    res = gen(path)
    assert res.pset.n == 3 * 9
    assert res.pset.pos[:, 0].max() == pytest.approx(1.2)


def _staircase(k: int, ls: float, hs: float) -> list[tuple[float, float]]:
    """Closed outline of the solid under k descending steps (tread ls, riser hs)."""
    pts = [(0.0, 0.0), (k * ls, 0.0)]
    for j in range(k, 0, -1):
        pts += [(j * ls, (k - j + 1) * hs), ((j - 1) * ls, (k - j + 1) * hs)]
    return pts


def _staircase_nodes(k: int, ls: float, hs: float, dp: float) -> int:
    """Lattice nodes in the closed staircase: per node column, 1 + top height / dp."""
    per_tread = round(ls / dp)
    total = 0
    for i in range(k * per_tread + 1):
        j = i // per_tread  # tread index counted from x = 0 (highest step first)
        on_riser = i % per_tread == 0 and i > 0
        step = k - j if not on_riser else k - j + 1  # risers belong to the higher tread
        step = min(step, k)
        total += round(step * hs / dp) + 1
    return total


def test_stepped_polygon_count_2d(tmp_path):
    k, ls, hs, dp = 4, 0.3, 0.2, 0.05
    cmds = '<setmkbound mk="0" />' + _poly(_staircase(k, ls, hs))
    n = gen(write_case(tmp_path, cmds, dp=dp, c0=10)).pset.n
    assert n == _staircase_nodes(k, ls, hs, dp)


def test_stepped_extrusion_count_3d(tmp_path):
    k, ls, hs, dp, width = 3, 0.2, 0.1, 0.05, 0.3
    layers = round(width / dp) + 1
    outline = _staircase(k, ls, hs)
    kw = {"dp": dp, "c0": 10, "pmin": "-0.5 -0.5 -0.5", "pmax": "1 1 1"}
    # the staircase as a prism (points right-handed about the sweep) is solid
    ring = outline[::-1]
    pts = "".join(f'<point x="{x}" y="0" z="{z}" />' for x, z in ring) + "".join(
        f'<point x="{x}" y="{width}" z="{z}" />' for x, z in ring)
    n = gen(write_case(tmp_path, f'<setmkbound mk="0" /><drawprism>{pts}</drawprism>',
                       **kw)).pset.n
    assert n == _staircase_nodes(k, ls, hs, dp) * layers
    # a closed drawextrude is its sides only, as GenCase v5.0.229 draws it: per layer the
    # outline, perimeter 0.6 + 0.3 + 3 (0.2 + 0.1) = 1.8, 36 nodes
    pts = "".join(f'<point x="{x}" y="0" z="{z}" />' for x, z in outline)
    cmds = (f'<setmkbound mk="0" /><drawextrude closed="true"><extrude x="0" y="{width}" z="0" />'
            f"{pts}</drawextrude>")
    assert gen(write_case(tmp_path, cmds, **kw)).pset.n == 36 * layers
