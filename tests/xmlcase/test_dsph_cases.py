"""gencase on public DualSPHysics case files, unchanged (issue 15).

The files and their sources are listed in ``tests/data/dsph-cases/SOURCES.md``. Every one must be
accepted; the particle counts per MK are compared with GenCase's (``GenCase v5.0.229 count``:
the GenCase binary of DualSPHysics commit 1dfd0cd run on the same file), and every one
matches.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from lxml import etree

from xmlcase import load_case
from xmlcase.gencase import generate
from xmlcase.particleset import ParticleType
from xmlcase.writer import resolved_tree

CASES = Path(__file__).parents[1] / "data" / "dsph-cases"

#: GenCase v5.0.229 count per global MK (the ``List of Points`` of its log)
GENCASE = {
    "dsph_dam-break_Def.xml": {11: 3261, 1: 1728},
    "dsph_float_example_Def.xml": {11: 3261, 12: 125, 1: 5928},
    "flexstruc_CaseDambreak2D_FSI_DBC_Def.xml": {11: 6651, 12: 2250, 13: 300, 1: 19800},
    "flexstruc_CaseDambreak2D_FSI_mDBC_Def.xml": {11: 6651, 12: 2250, 13: 300, 1: 19800},
    "flexstruc_CaseRollingTankDeep_Def.xml": {11: 13303, 12: 600, 1: 69345},
    "flexstruc_CaseRollingTankHanging_Def.xml": {11: 13303, 12: 1460, 1: 35259},
    "flexstruc_CaseTurekHronCSM3_Def.xml": {11: 294, 12: 405},
    "flexstruc_CaseTurekHronFSI2_DBC_Def.xml": {11: 10250, 12: 1131, 13: 1449, 1: 160228,
                                                2: 163, 3: 163},
    "flexstruc_CaseTurekHronFSI2_mDBC_Def.xml": {11: 10250, 12: 1131, 13: 1449, 1: 160228,
                                                 2: 163, 3: 163},
    "v42_CaseDambreakVal2D_Def.xml": {11: 1001, 1: 20000},
    "v42_CaseDambreak_Def.xml": {11: 39993, 12: 2383, 21: 810, 1: 128310},
    "v44_CaseDambreak_Def.xml": {11: 39993, 12: 2383, 21: 810, 1: 128310},
    "v50_CaseDambreakVal2D_Def.xml": {10: 1001, 1: 20000},
    "v50_CaseDambreak_Def.xml": {10: 39993, 11: 2383, 20: 810, 1: 128310},
    "v50_CaseOpenFtMove_Def.xml": {10: 151, 11: 44, 12: 36, 13: 66, 14: 36, 1: 7368},
    "v50_RedrawComplexPeriodic_Def.xml": {1: 6492, 2: 32618, 3: 511, 4: 2376, 5: 917, 6: 381,
                                          7: 220, 8: 3285},
    "v50_RedrawComplex_Def.xml": {9: 33268, 1: 511, 2: 2376, 3: 917, 4: 381, 5: 220, 6: 3285},
    "v50_RedrawSimple_Def.xml": {9: 40, 10: 157, 11: 355, 1: 2264},
    "v50_RotatedBox_Def.xml": {4: 12630, 5: 16261, 6: 960, 7: 832, 1: 99000},
    "v52_flexstruc_CaseDambreak2D_FSI_Def.xml": {12: 3566, 14: 3080, 11: 1250, 13: 250,
                                                 1: 19800},
    "v53_CaseWetDambreak2DNN_Def.xml": {21: 1955, 22: 630, 23: 630, 1: 17890, 2: 2450,
                                        3: 1196},
    "v54_CaseDambreakVal2D_Def.xml": {10: 1001, 1: 20000},
    "v54_CaseDambreak_Def.xml": {10: 39993, 11: 2383, 20: 810, 1: 128310},
}
#: the one file too big for the suite at its own dp: run at -dp:0.03 (accepted, not counted)
COARSE = {"flexstruc_CaseDambreak3D_FSI_Def.xml": 0.03}

ALL = sorted(p.name for p in CASES.glob("*_Def.xml"))


def test_collection_is_complete():
    assert len(ALL) >= 20
    assert set(ALL) == set(GENCASE) | set(COARSE)
    sources = (CASES / "SOURCES.md").read_text()
    for name in ALL:
        assert f"| {name} |" in sources, name


@pytest.mark.parametrize("name", ALL)
def test_gencase_accepts_the_file(name):
    res = generate(load_case(CASES / name, dp=COARSE.get(name)))
    assert res.pset.n > 0
    tree = resolved_tree(res.case, res.blocks)
    # blocks that place no particles reach the resolved XML unchanged
    src = etree.parse(str(CASES / name), etree.XMLParser(remove_comments=True)).getroot() \
        if name != "v53_CaseWetDambreak2DNN_Def.xml" else None
    if src is not None:
        for tag in ("motion", "floatings", "normals", "properties"):
            a, b = src.find(f"casedef/{tag}"), tree.find(f"casedef/{tag}")
            assert (a is None) == (b is None), tag
            if a is not None:
                assert [e.tag for e in a.iter()] == [e.tag for e in b.iter()], tag
                assert [dict(e.attrib) for e in a.iter()] == [dict(e.attrib) for e in b.iter()]


@pytest.mark.parametrize("name", sorted(GENCASE))
def test_counts_per_mk_match_gencase(name):
    res = generate(load_case(CASES / name))
    assert {b.mk: b.count for b in res.blocks} == GENCASE[name]


def test_dambreak_3d_positions_follow_pointmin():
    # DualSPHysics' examples/main/01_DamBreak: GenCase v5.0.229 count 171,496; particle limits
    # x 0.001..1.599, y 0.001..0.6725, z 0.001..0.4515 (its log): the lattice is pointmin + k dp
    res = generate(load_case(CASES / "v54_CaseDambreak_Def.xml"))
    pos = res.pset.pos
    assert res.pset.n == 171_496
    np.testing.assert_allclose(pos.min(axis=0), [0.001, 0.001, 0.001], atol=1e-12)
    np.testing.assert_allclose(pos.max(axis=0), [1.599, 0.6725, 0.4515], atol=1e-12)
    obstacle = pos[res.pset.mk == 20]  # the obstacle's left face: 15 x 54 nodes
    np.testing.assert_allclose([obstacle[:, 1].min(), obstacle[:, 1].max()], [0.239, 0.358],
                               atol=1e-12)
    np.testing.assert_allclose([obstacle[:, 2].min(), obstacle[:, 2].max()], [0.001, 0.4515],
                               atol=1e-12)


def test_moving_and_floating_boundaries_get_their_types():
    # CaseOpenFtMove: mkbound 1 is moved by <motion> (mk 11), mkbound 2-4 float (mk 12-14);
    # GenCase v5.0.229 count: fixed 151, moving 44, floating 138, fluid 7368, in that order
    res = generate(load_case(CASES / "v50_CaseOpenFtMove_Def.xml"))
    assert [(b.kind, b.mk, b.count) for b in res.blocks] == [
        ("fixed", 10, 151), ("moving", 11, 44), ("floating", 12, 36), ("floating", 13, 66),
        ("floating", 14, 36), ("fluid", 1, 7368)]
    pt = res.pset.ptype
    assert np.count_nonzero(pt == ParticleType.MOVING) == 44
    assert np.all(pt[151:195] == ParticleType.MOVING)
    assert np.all(pt[195:333] == ParticleType.FLOATING)
    parts = resolved_tree(res.case, res.blocks).find("execution/particles")
    moving = parts.find("moving")
    assert moving.get("mkbound") == "1" and moving.get("refmotion") == "0"
    assert parts.get("nb") == "333" and parts.get("nbf") == "151"
    back = load_case(CASES / "v50_CaseOpenFtMove_Def.xml")
    assert back.moving_mkbounds == {1} and back.floating_mkbounds == {2, 3, 4}


def test_rotated_box_example_turns_its_boxes_as_gencase():
    # DualSPHysics' examples/others/RotatedBox: mkbound 2 drawn after rotateline ang=40, mkbound 3
    # drawn upright and turned by <initials><rotateaxis angle="-40">; particle limits of
    # GenCase v5.0.229's output (dp 0.005)
    res = generate(load_case(CASES / "v50_RotatedBox_Def.xml"))
    pos, mk = res.pset.pos, res.pset.mk
    drawn, turned = pos[mk == 6], pos[mk == 7]
    np.testing.assert_allclose(drawn.min(axis=0), [0.385, 0.03, 0.005], atol=1e-9)
    np.testing.assert_allclose(drawn.max(axis=0), [0.555, 0.225, 0.04], atol=1e-9)
    np.testing.assert_allclose(turned.min(axis=0), [0.3825, 0.2746, 0.005], atol=1e-4)
    np.testing.assert_allclose(turned.max(axis=0), [0.5558, 0.4676, 0.04], atol=1e-4)
