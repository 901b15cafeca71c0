"""Drawing commands against GenCase's lattice (issue 15).

Every expected count is a "GenCase v5.0.229 count": the GenCase binary of DualSPHysics commit
1dfd0cd run on the same case (2-D cases: pointmin -1, pointmax 3, dp 0.1, lattice nodes at
-1 + k dp; 3-D: -1..2). ``full`` is set first by the test helper. The rules they pin: a shape in
``full`` mode takes the nodes within dp/2 outside it (boxes: corners to the nearest node,
half-way up), ``solid`` mode the nodes more than dp/2 inside, ``face`` the layer between;
fillbox and redrawbox take a box's inner nodes. Lines, the faces of turned boxes and the
surfaces of spheres and cylinders put their points on the nearest nodes and take the nodes
within 0.6 dp.
"""

from __future__ import annotations

import pytest
from xmlcase_helpers import write_case

from xmlcase import load_case
from xmlcase.gencase import generate

B3 = {"pmin": "-1 -1 -1", "pmax": "2 2 2"}
PRISM = ('<point x="0" y="0" z="0"/><point x="1" y="0" z="0"/><point x="0" y="1" z="0"/>'
         '<point x="0" y="0" z="1"/><point x="1" y="0" z="1"/><point x="0" y="1" z="1"/>')
CYL = '<point x="0.5" y="0" z="0.5"/><point x="0.5" y="1" z="0.5"/>'
SPHERE = '<drawsphere radius="0.5"><point x="0.5" y="0.5" z="0.5"/></drawsphere>'
SPHERE_OFF = '<drawsphere radius="0.46"><point x="0.53" y="0.5" z="0.47"/></drawsphere>'

BEACH = [(0, 1), (0.5, 0), (1.5, 0)]
PROFILE = [(0, 1), (0.5, 0), (1.5, 0.13)]
THIN = [(-0.01, 0.3), (0, 0.3), (0, 0), (0.45, 0), (0.45, 0.02), (0.48, 0.02), (0.48, 0),
        (0.8, 0), (0.8, -0.01), (-0.01, -0.01)]


def _pts(xz, y: float) -> str:
    return "".join(f'<point x="{x}" y="{y}" z="{z}"/>' for x, z in xz)


def _prism(xz, y: float) -> str:
    """The drawprism from y = 0 to ``y`` of an x-z profile."""
    return _pts(xz, 0) + _pts(xz, y)


def _box(point: str, size: str, fill: str = "solid", extra: str = "") -> str:
    (px, py, pz), (sx, sy, sz) = point.split(), size.split()
    return (f'<drawbox><boxfill>{fill}</boxfill><point x="{px}" y="{py}" z="{pz}"/>'
            f'<size x="{sx}" y="{sy}" z="{sz}"/>{extra}</drawbox>')


TANK = '<setmkbound mk="0"/>' + _box("0 -1 0", "1 2 1", "all")
TANK_OPEN = '<setmkbound mk="0"/>' + _box("0 -1 0", "1 2 1", "bottom|left|right")
FILL46 = ('<setmkfluid mk="0"/><fillbox x="0.5" y="0" z="0.2"><modefill>void</modefill>'
          '<point x="0" y="-1" z="0"/><size x="1" y="2" z="0.46"/></fillbox>')

FLUID_ALL = '<setmkfluid mk="0"/>' + _box("-1 -1 -1", "4 2 4")
BOX_AFTER = '<setdrawmode mode="full"/><setmkbound mk="1"/>' + _box("0.71 -1 0.33", "3 2 3")


def _free_cyl(r: float, x: float, z: float, mode: str) -> str:
    """A cylinder across a 2-D case drawn in free mode."""
    return (f'<setdrawmode mode="{mode}"/><setfrdrawmode auto="true"/><setmkbound mk="0"/>'
            f'<drawcylinder radius="{r}"><point x="{x}" y="-1" z="{z}"/><point x="{x}" y="1" '
            f'z="{z}"/></drawcylinder><setfrdrawmode auto="false"/>')


def _sq(x: float) -> str:
    """A 4 x 4 node square (full mode) at x."""
    return _box(f"{x} -1 0", "0.3 2 0.3")


def _line(z: float) -> str:
    """A line of 6 nodes at height z."""
    return f'<drawline><point x="0" y="0" z="{z}"/><point x="0.5" y="0" z="{z}"/></drawline>'

CASES = {
    # fillbox top a hair below a row in floating point (-1 + 1.66): that row stays empty
    "fillbox_top": ('<setmkbound mk="0"/>' + _box("0 -1 0", "1 2 2", "bottom|left|right")
                    + '<setmkfluid mk="0"/><fillbox x="0.5" y="0" z="0.5"><modefill>void'
                    '</modefill><point x="0" y="-1" z="-1"/><size x="1" y="2" z="1.66"/>'
                    '</fillbox>', {"dp": 0.01, "pmin": "-0.1 0 -0.1", "pmax": "1.1 0 2.1"},
                    {10: 501, 1: 6435}),
    # drawprism mask: a bit mask ("0" draws the solid prism, "3" hides base and top,
    # "4" hides side 0)
    "prism_mask0": ('<setmkfluid mk="0"/><drawprism mask="0">' + PRISM + "</drawprism>", B3,
                    {1: 726}),
    "prism_mask3": ('<setmkfluid mk="0"/><drawprism mask="3">' + PRISM + "</drawprism>", B3,
                    {1: 330}),
    "prism_mask4": ('<setmkfluid mk="0"/><drawprism mask="4">' + PRISM + "</drawprism>", B3,
                    {1: 321}),
    "sphere3d": ('<setmkfluid mk="0"/>' + SPHERE, B3, {1: 739}),  # ball of radius 5.5 dp
    "sphere2d": ('<setmkfluid mk="0"/><drawsphere radius="0.5"><point x="0.5" y="0" z="0.5"/>'
                 "</drawsphere>", {}, {1: 97}),
    "cylinder3d": ('<setmkfluid mk="0"/><drawcylinder radius="0.5">' + CYL + "</drawcylinder>",
                   B3, {1: 1067}),  # 11 discs of 97
    "cylinder_mask0": ('<setmkbound mk="0"/><drawcylinder radius="0.5" mask="0">' + CYL
                       + "</drawcylinder>", {**B3, "c0": 10}, {10: 1067}),
    "cylinder2d": ('<setmkbound mk="0"/><drawcylinder radius="0.5"><point x="0.5" y="-1" '
                   'z="0.5"/><point x="0.5" y="1" z="0.5"/></drawcylinder>', {"c0": 10},
                   {10: 97}),
    # <layers vdp>: each layer grows the box by v dp on the sides of its drawn faces
    "layers": ('<setmkbound mk="0"/>' + _box("0 -1 0", "1 2 1", "bottom|left|right",
                                             '<layers vdp="0,1,2"/>'), {"c0": 10}, {10: 105}),
    "layers_negative": ('<setmkbound mk="0"/>' + _box("0 -1 0", "1 2 1", "bottom|left|right",
                                                      '<layers vdp="-1,0"/>'), {"c0": 10},
                        {10: 58}),
    "layers3d": ('<setmkbound mk="0"/>' + _box("0 0 0", "1 1 1", "bottom|left",
                                               '<layers vdp="0,1"/>'), {**B3, "c0": 10},
                 {10: 484}),
    "layers_empty": ('<setmkbound mk="0"/>' + _box("0 -1 0", "1 2 1", "bottom|left|right",
                                                   '<layers vdp=""/>'), {"c0": 10}, {10: 31}),
    "boxfill_all_but_top": ('<setmkbound mk="0"/>' + _box("0 0 0", "1 1 1", "all^top"),
                            {**B3, "c0": 10}, {10: 521}),
    "negative_size": ('<setmkfluid mk="0"/>' + _box("1 -1 1", "-0.5 2 -0.7"), {}, {1: 48}),
    "fillvoidpoint": (TANK + '<setmkfluid mk="0"/><fillvoidpoint x="0.5" y="0" z="0.5"/>', {},
                      {10: 40, 1: 81}),
    # setactive drawpoints="0" draws no particle; resetdraw goes back to solid mode
    "setactive_resetdraw": ('<setactive drawpoints="0"/><setmkbound mk="1"/>'
                            + _box("0 -1 0", "1 2 1") + '<resetdraw/><setmkfluid mk="0"/>'
                            + _box("0 -1 0", "0.5 2 0.5"), {}, {1: 16}),
    "matrixsave_load": ('<setmkfluid mk="0"/><move x="0.3" y="0" z="0"/><matrixsave/>'
                        '<move x="5" y="0" z="0"/><matrixload/>' + _box("0 -1 0", "0.5 2 0.5"),
                        {}, {1: 36}),
    "redraw_mkfluid": ('<setmkfluid mk="0"/>' + _box("0 -1 0", "0.5 2 0.5")
                       + '<setmkbound mk="2"/><redraw mkfluid="0"/>', {"c0": 10}, {12: 36}),
    "redraw_all": ('<setmkfluid mk="0"/>' + _box("0 -1 0", "0.5 2 1")
                   + '<setmkbound mk="2"/><redraw/>', {"c0": 10}, {12: 1600}),
    "redrawbox_void": ('<setmkfluid mk="0"/>' + _box("0 -1 0", "0.5 2 1") + '<setmkbound mk="2"/>'
                       '<redrawbox><point x="0" y="-1" z="0"/><size x="1" y="2" z="0.5"/>'
                       "</redrawbox>", {"c0": 10}, {12: 16, 1: 66}),
    "redrawbox_mkfluid": ('<setmkfluid mk="0"/>' + _box("0 -1 0", "0.5 2 1")
                          + '<setmkbound mk="2"/><redrawbox mkfluid="0"><point x="0" y="-1" '
                          'z="0"/><size x="1" y="2" z="0.5"/></redrawbox>', {"c0": 10},
                          {12: 20, 1: 46}),
    "redrawnear": ('<setmkbound mk="0"/>' + _box("0 -1 0", "1 2 1", "bottom")
                   + '<setmkfluid mk="0"/>' + _box("0 -1 0.1", "1 2 0.5")
                   + '<setmkbound mk="3"/><redrawnear times="2" targettp="fluid" bordertp="bound"'
                   ' bordermk="0"/>', {}, {10: 11, 13: 11, 1: 55}),
    # round shapes: centre and axis ends on their nearest nodes, the surface radius rounded to
    # whole dp, the surface layer |d - R| < 0.6 dp
    "sphere_face": ('<setdrawmode mode="face"/><setmkfluid mk="0"/>' + SPHERE, B3, {1: 374}),
    "cylinder_face": ('<setdrawmode mode="face"/><setmkbound mk="0"/><drawcylinder '
                      'radius="0.5">' + CYL + "</drawcylinder>", {**B3, "c0": 10}, {10: 518}),
    "cylinder_mask1": ('<setmkbound mk="0"/><drawcylinder radius="0.5" mask="1">' + CYL
                       + "</drawcylinder>", {**B3, "c0": 10}, {10: 457}),
    "rotateline": ('<setmkfluid mk="0"/><rotateline ang="30"><point x="0.5" y="0" z="0.5"/>'
                   '<point x="0.5" y="1" z="0.5"/></rotateline>' + _box("0 -1 0", "1 2 1"), {},
                   {1: 133}),
    "drawline": ('<setmkbound mk="0"/><drawline><point x="0" y="0" z="0"/><point x="1" y="0" '
                 'z="0.37"/></drawline>', {"c0": 10}, {10: 15}),
    "sphere_off_node_face": ('<setdrawmode mode="face"/><setmkfluid mk="0"/>' + SPHERE_OFF, B3,
                             {1: 374}),
    "sphere_off_node_solid": ('<setdrawmode mode="solid"/><setmkfluid mk="0"/>' + SPHERE_OFF, B3,
                              {1: 437}),
    "cylinder_off_node_face": ('<setdrawmode mode="face"/><setmkfluid mk="0"/><drawcylinder '
                               'radius="0.37"><point x="0.53" y="0.02" z="0.47"/><point x="0.53" '
                               'y="0.77" z="0.47"/></drawcylinder>', B3, {1: 362}),
    # faces of a turned box: corners on their nearest nodes, nodes within 0.6 dp of the faces
    "rotated_box_faces": ('<setmkbound mk="0"/><rotate ang="40" x="0" y="0" z="1"/>'
                          + _box("0 0 0", "1 0.3 0.2", "left|right|front|back"),
                          {**B3, "c0": 10}, {10: 87}),
    "rotated_box_full": ('<setmkfluid mk="0"/><rotate ang="40" x="0" y="0" z="1"/>'
                         + _box("0 0 0", "1 0.3 0.2"), B3, {1: 135}),
    # prisms: the faces as turned box faces; the inside only when the top lies along the
    # base's normal (right-handed point order), solid mode strictly inside
    "prism_solid_mode": ('<setdrawmode mode="solid"/><setmkfluid mk="0"/><drawprism>' + PRISM
                         + "</drawprism>", B3, {1: 324}),
    "prism_sloped_faces": ('<setmkbound mk="0"/><drawprism>' + _prism(BEACH[::-1], 0.5)
                           + "</drawprism>", {**B3, "c0": 10}, {10: 456}),
    "prism_left_handed": ('<setmkbound mk="0"/><drawprism>' + _prism(BEACH, 0.5) + "</drawprism>",
                          {**B3, "c0": 10}, {10: 344}),
    # drawbeach: the drawprism from y = 0 to the points' y, same face numbers
    "beach3d": ('<setmkbound mk="0"/><drawbeach>' + _pts(BEACH, 0.5) + "</drawbeach>",
                {**B3, "c0": 10}, {10: 344}),
    "beach3d_mask": ('<setmkbound mk="0"/><drawbeach mask="1|2">' + _pts(BEACH, 0.5)
                     + "</drawbeach>", {**B3, "c0": 10}, {10: 288}),
    "beach2d": ('<setmkbound mk="0"/><drawbeach>' + _pts(BEACH, 0.5) + "</drawbeach>",
                {"c0": 10}, {10: 76}),
    "beach2d_mask1": ('<setmkbound mk="0"/><drawbeach mask="1">' + _pts(BEACH, 0.5)
                      + "</drawbeach>", {"c0": 10}, {10: 48}),
    # a concave profile 0.01 thick at dp 0.1: only its outline's nodes
    "beach2d_thin": ('<setmkbound mk="0"/><drawbeach>' + _pts(THIN, 0.4) + "</drawbeach>",
                     {"c0": 10}, {10: 12}),
    # setmknextbound/fluid: the current mk of that kind +1 (true) or -1 (false); after another
    # kind mk 0 of that kind. Three 4 x 4 boxes at x 0, 0.5, 1
    "mknext": ('<setmkbound mk="3"/><setmknextbound next="true"/>' + _sq(0) + '<setmkfluid mk="0"/>'
               + _sq(0.5) + _sq(1), {"c0": 10}, {14: 16, 1: 32}),
    "mknext_false": ('<setmkbound mk="3"/><setmknextbound next="false"/>' + _sq(0) + _sq(0.5),
                     {"c0": 10}, {12: 32}),
    "mknext_after_fluid": ('<setmkbound mk="2"/>' + _sq(0) + '<setmkfluid mk="0"/>' + _sq(0.5)
                           + '<setmknextbound next="true"/>' + _sq(1), {"c0": 10},
                           {12: 16, 1: 16, 10: 16}),
    "mknextfluid": ('<setmkfluid mk="2"/><setmknextfluid next="true"/>' + _sq(0), {}, {4: 16}),
    # setmknextauto: each line segment, each box face (bottom, top, front, back, right, left)
    # takes the next mk; points and fills keep it
    "mkauto_lines": ('<setmkbound mk="0"/><setmknextauto auto="true"/>' + _line(0)
                     + '<setmkbound mk="7"/>' + _line(1) + _line(2), {"c0": 10},
                     {10: 6, 17: 6, 18: 6}),
    "mkauto_drawlines": ('<setmkbound mk="0"/><setmknextauto auto="true"/><drawlines>'
                         '<point x="0" y="0" z="0"/><point x="0.5" y="0" z="0"/><point x="0.5" '
                         'y="0" z="0.5"/></drawlines><drawpoint x="1" y="0" z="1"/>', {"c0": 10},
                         {10: 5, 11: 6, 12: 1}),
    "mkauto_fill": ('<setmkbound mk="0"/><setmknextauto auto="true"/>'
                    + _box("0 -1 0", "0.3 2 0.3", "bottom|left|right") + '<setmkfluid mk="0"/>'
                    '<fillbox x="0.1" y="0" z="0.1"><modefill>void</modefill><point x="0" y="-1" '
                    'z="0"/><size x="0.3" y="2" z="0.3"/></fillbox>'
                    + _box("0 -1 0", "0.3 2 0.3", "top"), {"c0": 10},
                    {10: 2, 11: 3, 12: 3, 1: 8}),
    "mkauto_box3d": ('<setmkbound mk="0"/><setmknextauto auto="true"/>'
                     + _box("0 0 0", "0.5 0.5 0.5", "all"), {**B3, "c0": 10},
                     {10: 16, 11: 16, 12: 24, 13: 24, 14: 36, 15: 36}),
    # setboxlimitmode: a fillbox fills its inner nodes (inner, the default) or all of them,
    # the nodes nearest its corners included (full): tank 0..1, fill box top 0.46 -> row 0.5;
    # x 0.1..0.9 (9) times z 0.1..0.4 (4) or 0.1..0.5 (5)
    "boxlimit_inner": ('<setboxlimitmode mode="inner"/>' + TANK_OPEN + FILL46, {"c0": 10},
                       {10: 31, 1: 36}),
    "boxlimit_full": ('<setboxlimitmode mode="full"/>' + TANK_OPEN + FILL46, {"c0": 10},
                      {10: 31, 1: 45}),
    "boxlimit_full3d": ('<setboxlimitmode mode="full"/><setmkbound mk="0"/>'
                        + _box("0 0 0", "0.5 0.5 0.5", "bottom|left|right|front|back")
                        + '<setmkfluid mk="0"/><fillbox x="0.2" y="0.2" z="0.2"><modefill>void'
                        '</modefill><point x="0" y="0" z="0"/><size x="0.5" y="0.5" z="0.3"/>'
                        "</fillbox>", {**B3, "c0": 10}, {10: 136, 1: 48}),
    # setfrdrawmode: a 2-D cylinder as rings off the lattice (the lattice within 0.75 dp of them
    # cleared; a box drawn later takes the ring particles within 0.75 dp of its nodes)
    "freedraw_full": (FLUID_ALL + _free_cyl(1.3, 0.5, 0.5, "full") + BOX_AFTER, {"c0": 10},
                      {1: 545, 10: 422, 11: 621}),
    "freedraw_face": (FLUID_ALL + _free_cyl(1.27, 0.53, 0.48, "face") + BOX_AFTER, {"c0": 10},
                      {1: 895, 10: 59, 11: 621}),
    "freedraw_solid": (FLUID_ALL + _free_cyl(0.5, 0.5, 0.5, "solid") + BOX_AFTER, {"c0": 10},
                       {1: 929, 10: 48, 11: 621}),
    # drawextrude: the sides of the outline swept (closed: with the closing side), never
    # filled; drawpolygon: a face (2-D: its area on the plane)
    "extrude_open": ('<setmkbound mk="0"/><drawextrude closed="false"><extrude x="0" y="0.5" '
                     'z="0"/>' + _pts(PROFILE, 0) + "</drawextrude>", {**B3, "c0": 10},
                     {10: 174}),
    "extrude_closed_oblique": ('<setmkbound mk="0"/><drawextrude closed="true"><extrude '
                               'x="0.13" y="0.47" z="0.05"/>' + _pts(PROFILE, 0)
                               + "</drawextrude>", {**B3, "c0": 10}, {10: 272}),
    "extrude2d": ('<setmkbound mk="0"/><drawextrude closed="false"><extrude x="0" y="1" z="0"/>'
                  + _pts(PROFILE, 0) + "</drawextrude>", {"c0": 10}, {10: 29}),
    "polygon3d": ('<setmkbound mk="0"/><drawpolygon><point x="0" y="0" z="0"/><point x="1" '
                  'y="0.3" z="0.1"/><point x="0.2" y="0.9" z="0.6"/></drawpolygon>',
                  {**B3, "c0": 10}, {10: 87}),
    "polygon2d": ('<setmkbound mk="0"/><drawpolygon>' + _pts([(0, 0), (1, 0.1), (0.2, 0.6)], 0)
                  + "</drawpolygon>", {"c0": 10}, {10: 45}),
    "lattice2": ('<setmkfluid mk="0"/>' + _box("0 0 0", "1 1 1"),
                 {**B3, "constants": '<lattice bound="1" fluid="2" />'}, {1: 1331}),
}


def _counts(tmp_path, cmds, kw):
    res = generate(load_case(write_case(tmp_path, cmds, **kw)))
    return {b.mk: b.count for b in res.blocks}


@pytest.mark.parametrize("name", sorted(CASES))
def test_drawing_matches_gencase(tmp_path, name):
    cmds, kw, expected = CASES[name]
    assert _counts(tmp_path, cmds, kw) == expected


def test_fill_reaching_the_domain_limits_warns(tmp_path):
    # an open tank filled from a point: the fill leaks into the whole drawing box
    cmds = ('<setmkbound mk="0"/>' + _box("0 -1 0", "1 2 1", "bottom|left|right")
            + '<setmkfluid mk="0"/><fillpoint x="0.5" y="0" z="0.5"><modefill>void</modefill>'
            "</fillpoint>")
    res = generate(load_case(write_case(tmp_path, cmds)))
    assert any("reached the drawing box limits" in w for w in res.case.warnings)


def _write_stl(path, binary=True):
    """A closed cube 0.02..0.52 (12 triangles) and a ramp z = 0.3 x over 1 x 1."""
    import meshio
    import numpy as np

    v = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 1], [1, 0, 1], [1, 1, 1],
                  [0, 1, 1]], float) * 0.5 + 0.02
    f = np.array([[0, 2, 1], [0, 3, 2], [4, 5, 6], [4, 6, 7], [0, 1, 5], [0, 5, 4], [1, 2, 6],
                  [1, 6, 5], [2, 3, 7], [2, 7, 6], [3, 0, 4], [3, 4, 7]])
    meshio.write(path / "cube.stl", meshio.Mesh(v, [("triangle", f)]), binary=binary)
    ramp = np.array([[0, 0, 0], [1, 0, 0.3], [1, 1, 0.3], [0, 1, 0]], float)
    meshio.write(path / "ramp.stl", meshio.Mesh(ramp, [("triangle", np.array([[0, 1, 2],
                                                                                [0, 2, 3]]))]),
                 binary=binary)


@pytest.mark.parametrize("binary", [True, False])
@pytest.mark.parametrize("cmds,expected", [
    ('<setmkbound mk="0"/><drawfilestl file="cube.stl"/>', {10: 152}),  # the 6^3 shell
    ('<setmkbound mk="0"/><drawfilestl file="cube.stl"><drawmove x="0.3" y="0" z="0.1"/>'
     '<drawscale x="2" y="1" z="1"/></drawfilestl>', {10: 252}),
    ('<setmkbound mk="0"/><drawfilestl file="ramp.stl"/>', {10: 154}),  # 11 x 14: sloped
    ('<setmkbound mk="0"/><drawfilestl file="cube.stl"/><setmkfluid mk="0"/><fillpoint '
     'x="0.25" y="0.25" z="0.25"><modefill>void</modefill></fillpoint>', {10: 152, 1: 64}),
    # scale, then turn (counter-clockwise about y, x, z), then move, whatever the order written;
    # turned triangles: corners snapped, the nodes within 0.6 dp of the plane and of the face
    ('<setmkbound mk="0"/><drawfilestl file="cube.stl"><drawscale x="2" y="1" z="1"/>'
     '<drawmove x="0.3" y="0" z="0.1"/></drawfilestl>', {10: 252}),
    ('<setmkbound mk="0"/><drawfilestl file="cube.stl"><drawmove x="0.3" y="0" z="0.1"/>'
     '<drawrotate angx="0" angy="0" angz="30"/></drawfilestl>', {10: 168}),
    ('<setmkbound mk="0"/><drawfilestl file="cube.stl"><drawrotate angx="30" angy="20" '
     'angz="10"/></drawfilestl>', {10: 191}),
    ('<setmkbound mk="0"/><drawfilestl file="cube.stl"><drawscale x="1.3" y="0.8" z="1"/>'
     '<drawrotate angx="-17" angy="41" angz="63"/><drawmove x="0.2" y="0.1" z="0.3"/>'
     '</drawfilestl>', {10: 199}),
    ('<setmkbound mk="0"/><drawfilestl file="ramp.stl"><drawrotate angx="20" angy="0" angz="0"/>'
     '<drawmove x="0.3" y="0.2" z="0.1"/></drawfilestl>', {10: 109}),
])
def test_drawfilestl_matches_gencase(tmp_path, binary, cmds, expected):
    # GenCase v5.0.229 count (on the binary STL files; ASCII STL is read the same way here)
    _write_stl(tmp_path, binary)
    assert _counts(tmp_path, cmds, {**B3, "c0": 10}) == expected


def test_drawfilestl_stays_in_the_case_folder(tmp_path):
    from xmlcase import CaseError

    for name in ("../x.stl", "/etc/passwd", "missing.stl"):
        with pytest.raises(CaseError, match="drawfilestl"):
            load_case(write_case(tmp_path, f'<setmkbound mk="0"/><drawfilestl file="{name}"/>',
                                 **B3, c0=10))


def test_initials_rotateaxis_turns_clockwise(tmp_path):
    # <initials><rotateaxis angle="90"> about +y through the origin: the row x 0..0.1, z 0..0.3
    # of a 2 x 4 box lands on x -0.1..0, z 0..0.3 (+x goes to +z, GenCase v5.0.229's positions)
    import numpy as np

    ini = ('<initials><rotateaxis mkfluid="0" angle="90" anglesunits="degrees"><axisp1 x="0" '
           'y="0" z="0"/><axisp2 x="0" y="1" z="0"/></rotateaxis></initials>')
    cmds = '<setmkfluid mk="0"/>' + _box("0 -1 0", "0.3 2 0.1")
    res = generate(load_case(write_case(tmp_path, cmds, casedef_extra=ini)))
    got = sorted(map(tuple, np.round(res.pset.pos[:, [0, 2]], 9)))
    assert got == sorted((x, z) for x in (-0.1, 0.0) for z in (0.0, 0.1, 0.2, 0.3))
