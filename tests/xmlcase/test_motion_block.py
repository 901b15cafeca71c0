"""``<motion>`` in gencase: reading (xmlcase.motion), errors, moving particles (ptype 2), the
resolved file and the motion data files beside it.

Vocabulary and rules: DualSPHysics' ``doc/xml_format/GenCase_CaseTemplate.xml`` and
``JMotion::ReadXml`` (5.4): movement ids unique within an object, ``next`` and ``begin mov``
naming movements of the same object, ``axisp1 != axisp2``, ``anglesunits`` degrees or
radians, one object per ``ref``; GenCase orders particles fixed, moving, fluid and lists moving
blocks as ``<moving mkbound mk begin count refmotion>``.
"""

import math

import numpy as np
import pytest
from xmlcase_helpers import box, write_case

from xmlcase import load_case
from xmlcase.cli import main as gencase_main
from xmlcase.errors import CaseError
from xmlcase.particleset import ParticleType, read_particleset

DRAW = "\n".join([
    '<setmkfluid mk="0" />', box("0 -1 0", "1 2 0.5"),
    '<setmkbound mk="0" />', box("-0.2 -1 -0.2", "1.4 2 1.2", "bottom | left | right"),
    '<setmkbound mk="3" />', box("1.5 -1 0", "0.3 2 0.3"),
])

PISTON = """<motion><objreal ref="3"><begin mov="1" start="0" />
  <mvrectsinu id="1" duration="10" anglesunits="degrees"><freq x="1" y="0" z="0" />
  <ampl x="0.1" y="0" z="0" /><phase x="90" y="0" z="0" /></mvrectsinu>
</objreal></motion>"""


def _case(tmp_path, motion, **kw):
    return write_case(tmp_path, DRAW, pmin="-0.4 0 -0.4", pmax="2 0 1.2", casedef_extra=motion,
                      **kw)


def test_moved_mkbound_becomes_moving_particles(tmp_path):
    path = _case(tmp_path, PISTON)
    out = tmp_path / "out"
    assert gencase_main([str(path), str(out)]) == 0
    pset = read_particleset(out / "T.particles.npz")
    moving = pset.ptype == ParticleType.MOVING
    # the 0.3 x 0.3 box at dp 0.1: 4 x 4 nodes, all of mkbound 3 (global mk 3 + 9 + 1)
    assert moving.sum() == 16 and set(pset.mk[moving].tolist()) == {13}
    assert set(pset.ptype[pset.mk == 10].tolist()) == {ParticleType.FIXED}
    # GenCase's order: fixed, then moving, then fluid
    nfixed = int((pset.ptype == ParticleType.FIXED).sum())
    assert moving[nfixed:nfixed + 16].all()
    case = load_case(out / "T.xml")
    kinds = [(b.kind, b.mk, b.count) for b in case.particles]
    assert kinds[1] == ("moving", 13, 16) and kinds[0][0] == "fixed"
    assert 'refmotion="0"' in (out / "T.xml").read_text()
    mv = case.motion.objects[0].movements[0]
    assert mv.kind == "mvrectsinu" and mv.phase == pytest.approx((math.pi / 2, 0, 0))
    assert case.motion.refs == (3,)


def test_case_without_motion_has_no_moving_particles(tmp_path):
    path = _case(tmp_path, "")
    out = tmp_path / "out"
    assert gencase_main([str(path), str(out)]) == 0
    assert not (read_particleset(out / "T.particles.npz").ptype == ParticleType.MOVING).any()
    assert load_case(out / "T.xml").motion is None


def test_motion_file_is_copied_beside_the_resolved_case(tmp_path):
    (tmp_path / "paddle.txt").write_text("0 0\n1 0.1\n2 0\n")
    motion = PISTON.replace(
        """<mvrectsinu id="1" duration="10" anglesunits="degrees"><freq x="1" y="0" z="0" />
  <ampl x="0.1" y="0" z="0" /><phase x="90" y="0" z="0" /></mvrectsinu>""",
        '<mvfile id="1" duration="10"><file name="paddle.txt" fields="2" fieldtime="0" '
        'fieldx="1" /></mvfile>')
    out = tmp_path / "out"
    assert gencase_main([str(_case(tmp_path, motion)), str(out)]) == 0
    assert (out / "paddle.txt").read_text() == "0 0\n1 0.1\n2 0\n"
    mv = load_case(out / "T.xml").motion.objects[0].movements[0]
    assert mv.kind == "mvrectfile" and mv.times == (0.0, 1.0, 2.0)
    np.testing.assert_array_equal(mv.values, [[0, 0, 0], [0.1, 0, 0], [0, 0, 0]])


def test_idle_objreal_warns(tmp_path):
    out = tmp_path / "out"
    assert gencase_main([str(_case(tmp_path, PISTON.replace('ref="3"', 'ref="7"'))),
                         str(out)]) == 0
    assert "moves mkbound [7], which has no particles" in (out / "T.out").read_text()


BAD = [
    ("next_missing", ('duration="10"', 'duration="10" next="4"'), "next=4 names no movement"),
    ("begin_missing", ('mov="1"', 'mov="2"'), "mov=2 names no movement"),
    ("unknown_movement", ("mvrectsinu", "mvrectsine"),
     "unknown element inside <objreal>; expected one of begin, mvcir"),
    ("not_implemented", ("mvrectsinu", "mvpathfile"), "not implemented"),
    ("angle_units", ('anglesunits="degrees"', 'anglesunits="grads"'), "anglesunits='grads'"),
    ("missing_duration", ('duration="10"', ""), "missing required attribute 'duration'"),
    ("missing_ampl", ('<ampl x="0.1" y="0" z="0" />', ""), "missing required element <ampl>"),
    ("bad_number", ('x="0.1"', 'x="abc"'), "is not a number"),
    ("duplicate_ref", ("</objreal></motion>",
                       '</objreal><objreal ref="3"><begin mov="1" start="0"/><wait id="1" '
                       'duration="1"/></objreal></motion>'), "ref=3 is given to two objects"),
    ("zero_time_cycle", ('duration="10"', 'duration="-1" next="1"'), "takes no time"),
]


@pytest.mark.parametrize("name, change, expect", BAD, ids=[b[0] for b in BAD])
def test_bad_motion_gives_one_line_error(tmp_path, capsys, name, change, expect):
    motion = PISTON.replace(*change)
    rc = gencase_main([str(_case(tmp_path, motion)), str(tmp_path / "out")])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and "\n" not in err and "Traceback" not in err
    assert expect in err and "T_Def.xml:" in err
    if name == "unknown_movement":
        assert err.endswith("did you mean 'mvrectsinu'?")


def test_bad_axis_and_files(tmp_path):
    rot = """<motion><objreal ref="3"><begin mov="1" start="0" />
      <mvrot id="1" duration="1"><vel ang="10"/><axisp1 x="0" y="0" z="0"/>
      <axisp2 x="0" y="0" z="0"/></mvrot></objreal></motion>"""
    with pytest.raises(CaseError, match=r"T_Def.xml:\d+: <axisp2>: the rotation axis"):
        load_case(_case(tmp_path, rot))
    fmov = """<motion><objreal ref="3"><begin mov="1" start="0" />
      <mvrectfile id="1" duration="1"><file name="{name}" fields="2" fieldtime="0"
      fieldx="{fx}"/></mvrectfile></objreal></motion>"""
    # a missing data file: GenCase reads none, so gencase warns and goes on (a collected case
    # opens without its data files); the solver refuses the movement (solver.config)
    case = load_case(_case(tmp_path, fmov.format(name="nope.txt", fx=1)))
    assert any("nope.txt not found" in w for w in case.warnings)
    (tmp_path / "one.txt").write_text("# t x\n0 1\n")
    with pytest.raises(CaseError, match="1 data rows; expected data for at least two times"):
        load_case(_case(tmp_path, fmov.format(name="one.txt", fx=1)))
    (tmp_path / "text.txt").write_text("0 1\n1 x\n")
    with pytest.raises(CaseError, match=r"text.txt:2: '1 x' is not a row of numbers"):
        load_case(_case(tmp_path, fmov.format(name="text.txt", fx=1)))
    (tmp_path / "back.txt").write_text("0 1\n1 2\n0.5 3\n")
    with pytest.raises(CaseError, match="times are not in increasing order"):
        load_case(_case(tmp_path, fmov.format(name="back.txt", fx=1)))
    with pytest.raises(CaseError, match="fieldx=2 is not below fields=2"):
        load_case(_case(tmp_path, fmov.format(name="back.txt", fx=2)))


def test_data_file_separators(tmp_path):
    from xmlcase.motion import read_datafile

    for text in ("0;1;2\n1;3;4\n", "0,1,2\n1,3,4\n", "# c\n0\t1  2\n\n  1 3 4 \n"):
        (tmp_path / "d.txt").write_text(text)
        assert read_datafile(tmp_path / "d.txt", 3) == [(0.0, 1.0, 2.0), (1.0, 3.0, 4.0)]


def test_sphrun_refuses_floatings_naming_the_block(tmp_path):
    from types import SimpleNamespace

    from lxml import etree

    from solver.config import ConfigError, _refuse_blocks

    root = etree.fromstring("<case><casedef>\n<floatings><floating mkbound='1'/></floatings>"
                            "</casedef></case>")
    case = SimpleNamespace(root=root, source=tmp_path / "F.xml")
    with pytest.raises(ConfigError, match=r"F.xml:2: <floatings> \(floating bodies\) is not "
                                          "implemented in the solver"):
        _refuse_blocks(case)
    root.find("casedef/floatings").set("active", "false")
    _refuse_blocks(case)


def test_motion_file_outside_the_case_folder_gets_an_absolute_name(tmp_path):
    (tmp_path / "shared").mkdir()
    (tmp_path / "shared" / "paddle.txt").write_text("0 0\n1 0.1\n")
    (tmp_path / "case").mkdir()
    motion = PISTON.replace(
        """<mvrectsinu id="1" duration="10" anglesunits="degrees"><freq x="1" y="0" z="0" />
  <ampl x="0.1" y="0" z="0" /><phase x="90" y="0" z="0" /></mvrectsinu>""",
        '<mvfile id="1" duration="10"><file name="../shared/paddle.txt" fields="2" '
        'fieldtime="0" fieldx="1" /></mvfile>')
    out = tmp_path / "out" / "deeper"
    assert gencase_main([str(_case(tmp_path / "case", motion)), str(out)]) == 0
    assert not (tmp_path / "out" / "shared").exists()  # nothing written outside out/
    text = (out / "T.xml").read_text()
    assert f'name="{(tmp_path / "shared" / "paddle.txt").resolve()}"' in text
    assert load_case(out / "T.xml").motion.objects[0].movements[0].times == (0.0, 1.0)
