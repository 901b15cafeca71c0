"""How gencase reads what GenCase reads (issue 15): XML GenCase's parser accepts, ignored
attributes, lenient parameters, expressions, blocks that place no particles.

Counts marked "GenCase v5.0.229 count" come from the GenCase binary of DualSPHysics commit
1dfd0cd run on the same case.
"""

from __future__ import annotations

import pytest
from xmlcase_helpers import box, case_xml, write_case

from xmlcase import CaseError, load_case
from xmlcase.cli import main
from xmlcase.commands import ShapeOut
from xmlcase.gencase import generate
from xmlcase.particleset import ParticleType
from xmlcase.writer import resolved_tree
from xmlcase.xmlread import evaluate

FLUID = '<setmkfluid mk="0" />' + box("0 -1 0", "0.5 2 0.5")  # 6 x 6 nodes at dp 0.1


def _write(tmp_path, text: str, name: str = "R_Def.xml"):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


# -- XML that GenCase's parser reads -----------------------------------------------------------

def test_comment_before_xml_declaration(tmp_path):
    # the header DesignSPHysics writes
    text = "<!-- Case name: test -->\n" + case_xml(FLUID)
    case = load_case(_write(tmp_path, text))
    assert generate(case).pset.n == 36
    assert any("declaration" in w for w in case.warnings)


def test_raw_less_than_and_ampersand_in_attribute_and_double_hyphen_comment(tmp_path):
    text = case_xml(FLUID.replace('<setmkfluid mk="0" />',
                                  '<!---Phase 1 -- water--><setmkfluid mk="0" '
                                  'comment="if ang<2 || ang>90 & more" />'))
    case = load_case(_write(tmp_path, text))
    assert generate(case).pset.n == 36
    assert "<" not in str(case.root.attrib)


def test_stray_text_between_elements(tmp_path):
    text = case_xml("some words here " + FLUID + " more words")
    assert generate(load_case(_write(tmp_path, text))).pset.n == 36


def test_repairs_never_admit_a_doctype(tmp_path):
    text = ('<!-- c -->\n<?xml version="1.0"?>\n<!DOCTYPE case [<!ENTITY x SYSTEM '
            '"file:///etc/passwd">]>\n' + case_xml(FLUID).split("\n", 1)[1])
    with pytest.raises(CaseError, match="DOCTYPE"):
        load_case(_write(tmp_path, text))


def test_still_malformed_reports_the_original_error(tmp_path):
    text = case_xml(FLUID).replace("</casedef>", "")
    with pytest.raises(CaseError, match="malformed XML"):
        load_case(_write(tmp_path, text))


# -- attributes and commands GenCase ignores ----------------------------------------------------

def test_shapeout_empty_file_names_the_case(tmp_path):
    cmds = FLUID + '<shapeout file="" reset="true" />' + box("1 -1 0", "0.2 2 0.2")
    path = write_case(tmp_path, cmds)
    case = load_case(path)
    assert any(isinstance(c, ShapeOut) and c.file == "" for c in case.commands)
    out = tmp_path / "out"
    assert main([str(path), str(out)]) == 0
    assert (out / "T_Actual.vtk").is_file()


def test_ignored_attributes(tmp_path):
    cmds = ('<setmkfluid mk="0" name="water" objname="Fluid" cmt="x" />'
            '<drawbox objname="box1" normallayers="2"><boxfill>solid</boxfill>'
            '<point x="0" y="-1" z="0" /><size x="0.5" y="2" z="0.5" /></drawbox>'
            '<setmkbound mk="0" name="walls" />'
            + box("-0.2 -1 -0.2", "0.9 2 0.9", "bottom | left | right")
            + '<setmkfluid mk="1" /><fillbox x="0.1" y="0" z="0.6" mkbound="0">'
            '<modefill>void</modefill><point x="-0.1" y="-1" z="0.5" />'
            '<size x="0.7" y="2" z="0.3" /></fillbox>')
    res = generate(load_case(write_case(tmp_path, cmds)))
    # GenCase v5.0.229 count; the fillbox takes its inner nodes, x 0..0.5 and z 0.6..0.7
    assert {b.mk: b.count for b in res.blocks} == {10: 28, 1: 36, 2: 12}


# -- parameters ---------------------------------------------------------------------------------

def test_unknown_parameter_key_warns_with_the_nearest_name(tmp_path):
    params = ('<parameter key="BoundaryMethod" value="1" /><parameter key="FlowType" '
              'value="1" /><parameter key="Shiftng" value="0" />')
    case = load_case(write_case(tmp_path, FLUID, params=params))
    text = "\n".join(case.warnings)
    assert "'BoundaryMethod' is ignored" in text
    assert "FlowType" not in text  # read: DualSPHysics' liquid-gas key (xmlcase.phases)
    assert "'Shiftng' is ignored (did you mean 'Shifting'?)" in text


def test_lenient_parameter_values(tmp_path):
    params = ('<parameter key="StepAlgorithm" value="2" /><parameter key="VerletSteps" '
              'value="0" /><parameter key="DtAllParticles" value="0.0" />'
              '<parameter key="NoPenetration" value="1.0" /><parameter key="ShiftCoef" '
              'value="" />')
    case = load_case(write_case(tmp_path, FLUID, params=params))
    p = case.parameters
    assert p.verlet_steps == 0 and p.dt_all_particles is False and p.no_penetration is True
    assert p.shift_coef == -2.0  # value="" leaves the default
    assert any('value=""' in w for w in case.warnings)


def test_missing_visco_is_refused_as_dualsphysics_does(tmp_path):
    # JSph::LoadConfigParameters reads Visco without a default
    text = case_xml(FLUID).replace('<parameter key="Visco" value="0.01" />', "")
    with pytest.raises(CaseError, match="Visco"):
        load_case(_write(tmp_path, text))


# -- expressions ------------------------------------------------------------------------------

@pytest.mark.parametrize("expr,value", [
    ("#Dp*2", 0.2), ("Gravity_z", -9.81), ("PosMin_x", -1.0), ("PosMax_z", 3.0),
    ("Rhop0", 1000.0), ("Data2D", 1.0), ("int(2.7)", 2.0), ("int(-2.7)", -2.0),
    ("roundposx(0.123)", 0.1), ("roundposz(0.16)", 0.2), ("eval(1, 2, 3)", 2.0),
    ("eval(0, 2, 3)", 3.0), ("tandg(45)", 1.0), ("sindg(30)", 0.5), ("atandg(1)", 45.0),
    ("true", 1.0), ("false", 0.0), ("1<2 && 3>2", 1.0), ("!(1>2)", 1.0),
])
def test_gencase_expressions(tmp_path, expr, value):
    cmds = f'<newvarcte v="{expr}" />' + FLUID
    case = load_case(write_case(tmp_path, cmds))
    assert case.variables["v"] == pytest.approx(value, abs=1e-12)


def test_unknown_function_names_itself_and_lists_the_supported():
    with pytest.raises(ValueError) as info:
        evaluate("frobnicate(2)", {})
    msg = str(info.value)
    assert "unknown function 'frobnicate'" in msg and "tandg" in msg and "roundposx" in msg
    assert "Call(" not in msg and "Name(" not in msg  # no AST dump


def test_gravity_zero_warns_about_c0(tmp_path):
    text = case_xml(FLUID).replace('<gravity x="0" y="0" z="-9.81" />',
                                   '<gravity x="0" y="0" z="0" />')
    res = generate(load_case(_write(tmp_path, text)))
    assert any("gravity is 0" in w for w in res.case.warnings)


# -- blocks that place no particles ----------------------------------------------------------

MOTION = """<motion><objreal ref="3"><begin mov="1" start="0" /><mvrect id="1" duration="1">
  <vel x="1" y="0" z="0" /></mvrect></objreal></motion>"""


def test_motion_block_kept_and_its_boundaries_move(tmp_path):
    cmds = FLUID + '<setmkbound mk="3" />' + box("0.8 -1 0", "0.2 2 0.5")
    case = load_case(write_case(tmp_path, cmds, casedef_extra=MOTION))
    assert case.moving_mkbounds == {3} and "motion" in case.passthrough
    res = generate(case)
    moving = res.pset.ptype == ParticleType.MOVING
    assert moving.sum() == 3 * 6 and set(res.pset.mk[moving]) == {3 + 9 + 1}
    tree = resolved_tree(res.case, res.blocks)
    assert tree.find("casedef/motion/objreal").get("ref") == "3"
    assert tree.find("execution/particles/moving").get("mkbound") == "3"


@pytest.mark.parametrize("block", [
    '<floatings><floating mkbound="3"><massbody value="1" /></floating></floatings>',
    '<normals><geometryfile file="x.vtk" /></normals>',
    '<properties><links><link mkbound="3" property="steel" /></links></properties>',
])
def test_blocks_without_particles_pass_unchanged(tmp_path, block):
    cmds = FLUID + '<setmkbound mk="3" />' + box("0.8 -1 0", "0.2 2 0.5")
    res = generate(load_case(write_case(tmp_path, cmds, casedef_extra=block)))
    tag = block[1:block.index(">")].split()[0]
    assert resolved_tree(res.case, res.blocks).find(f"casedef/{tag}") is not None


def test_initials_other_than_velocity_pass_unchanged(tmp_path):
    initials = ('<initials><velocity mkfluid="0" x="1" y="0" z="0" />'
                '<moverandom mkfluid="0" max="0.1" /></initials>')
    case = load_case(write_case(tmp_path, FLUID, casedef_extra=initials))
    assert "initials/moverandom" in case.passthrough and len(case.initials) == 1
    res = generate(case)
    assert resolved_tree(res.case, res.blocks).find("casedef/initials/moverandom") is not None


def test_inout_by_particles_passes_unchanged(tmp_path):
    zone = ('<special><inout><inoutzone><layers value="2" /><zone2d><particles mkfluid="0" '
            'direction="right" /></zone2d><imposevelocity mode="0"><velocity v="1" />'
            '</imposevelocity></inoutzone></inout></special>')
    case = load_case(write_case(tmp_path, FLUID, execution_extra=zone))
    assert case.inout is None and "inout" in case.passthrough
    res = generate(case)
    assert resolved_tree(res.case, res.blocks).find(
        "execution/special/inout/inoutzone/zone2d/particles") is not None
