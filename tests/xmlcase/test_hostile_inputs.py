"""Malformed and hostile case files: one clear error naming file/line/element, exit 2, no
traceback (issue 2 acceptance: at least 30 cases)."""

from __future__ import annotations

from pathlib import Path

import pytest

from xmlcase import CaseError, load_case
from xmlcase.cli import main
from xmlcase.gencase import generate

BASE = (Path(__file__).parent / "data" / "Minimal2D_Def.xml").read_text()


def sub(old: str, new: str):
    def f(text: str) -> str:
        assert old in text, old
        return text.replace(old, new, 1)
    return f


XXE = """<?xml version="1.0"?>
<!DOCTYPE case [<!ENTITY xxe SYSTEM "file:///etc/passwd">]>
<case><casedef>&xxe;</casedef></case>"""
LAUGHS = """<?xml version="1.0"?>
<!DOCTYPE lolz [<!ENTITY lol "lol"><!ENTITY lol2 "&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;">
<!ENTITY lol3 "&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;">]>
<case>&lol3;</case>"""
PARAM = '<parameter key="Visco" value="0.01" />'
BOX = '<size x="0.5" y="2" z="0.6" />'

# id, transform of the base text (or a full text), substrings the message must contain
CASES = [
    ("truncated", lambda t: t[: len(t) // 2], ["malformed XML"]),
    ("empty", lambda t: "", ["empty"]),
    ("binary", lambda t: "\x00\x01\x02garbage", ["malformed XML"]),
    ("not_xml", lambda t: "just some text", ["malformed XML"]),
    ("wrong_root", lambda t: t.replace("<case>", "<cases>").replace("</case>", "</cases>"),
     ["root element", "<case>"]),
    ("no_casedef", lambda t: t.replace("<casedef>", "<casedef_x>").replace(
        "</casedef>", "</casedef_x>"), ["casedef"]),
    ("no_execution", sub("<execution>", "<_execution>"), ["execution"]),
    ("xxe", lambda t: XXE, ["DOCTYPE", "not allowed"]),
    ("billion_laughs", lambda t: LAUGHS, ["DOCTYPE", "not allowed"]),
    ("dtd_public", lambda t: t.replace("<case>", '<!DOCTYPE case PUBLIC "x" '
                                       '"http://example.com/x.dtd">\n<case>'), ["DOCTYPE"]),
    ("unknown_key", sub('key="TimeMax"', 'key="TimeMaxx"'), ["TimeMaxx", "TimeMax'?"]),
    ("wrong_type", sub(PARAM, '<parameter key="Visco" value="abc" />'), ["Visco", "number"]),
    ("missing_required", sub('<parameter key="TimeMax" value="1.0" />', ""), ["TimeMax"]),
    ("negative_dp", sub('dp="0.01"', 'dp="-0.01"'), ["dp", "> 0", ":17:", "<definition>"]),
    ("zero_dp", sub('dp="0.01"', 'dp="0"'), ["dp"]),
    ("text_dp", sub('dp="0.01"', 'dp="small"'), ["dp", "not a number"]),
    ("empty_domain", sub('<pointmax x="1.7"', '<pointmax x="-1.7"'), ["empty domain"]),
    ("misspelled_command", lambda t: t.replace("<drawbox>", "<drawbx>", 1).replace(
        "</drawbox>", "</drawbx>", 1), ["drawbx", "'drawbox'?"]),
    ("refused_command", sub("<setdrawmode mode=\"full\" />",
                            '<drawwave depth="1"><point x="0" y="0" z="0"/></drawwave>'),
     ["drawwave", "not supported"]),
    ("bad_boxfill", sub("bottom | left | right", "botom | left | right"),
     ["botom", "'bottom'?"]),
    ("bad_drawmode", sub('mode="full"', 'mode="ful"'), ["ful", "'full'?"]),
    ("step_out_of_range", sub('key="StepAlgorithm" value="2"', 'key="StepAlgorithm" value="3"'),
     ["StepAlgorithm", "1 (verlet)"]),
    ("kernel_text", sub('key="Kernel" value="2"', 'key="Kernel" value="wendland"'),
     ["Kernel"]),
    ("duplicate_key", sub(PARAM, PARAM + PARAM), ["more than once"]),
    ("timeout_gt_timemax", sub('key="TimeOut" value="0.02"', 'key="TimeOut" value="5"'),
     ["TimeOut"]),
    ("mk_out_of_range", sub('<setmkfluid mk="0" />', '<setmkfluid mk="20" />'),
     ["mkfluid=20", "fluidcount"]),
    ("infinite_size", sub(BOX, '<size x="inf" y="2" z="0.6" />'), ["not finite"]),
    ("box_no_point", sub('<point x="0" y="-1" z="0" /><size x="0.5"', '<size x="0.5"'),
     ["point"]),
    ("box_size_and_end", sub(BOX, BOX + '<endpoint x="1" y="1" z="1" />'),
     ["exactly one of"]),
    ("coefh_and_hdp", sub('<coefh value="1.0" />', '<coefh value="1.0" /><hdp value="1.5" />'),
     ["coefh and hdp"]),
    ("unknown_constant", sub('<rhop0 value="1000" />', '<rhopo value="1000" />'),
     ["rhopo", "'rhop0'?"]),
    ("unknown_attribute", sub('<gravity x="0" y="0" z="-9.81" />',
                              '<gravity x="0" y="0" z="-9.81" w="1" />'), ["'w'"]),
    ("undefined_variable", sub(BOX, '<size x="#Wdth" y="2" z="0.6" />'), ["Wdth"]),
    ("code_injection", sub(BOX, "<size x=\"__import__('os').getcwd()\" y=\"2\" z=\"0.6\" />"),
     ["not a number"]),
    ("seed_outside", sub('<setmkbound mk="0" />', '<fillpoint x="9" y="0" z="9">'
                         '<modefill>void</modefill></fillpoint><setmkbound mk="0" />'),
     ["seed", "outside"]),
    ("draw_before_setmk", sub('<setmkfluid mk="0" />', ""), ["before any setmk"]),
    ("unknown_runlist", sub('<setdrawmode mode="full" />', '<runlist name="nope" />'),
     ["nope"]),
    ("rhopout_inverted", sub(PARAM, PARAM + '<parameter key="RhopOutMin" value="1400" />'),
     ["RhopOutMin"]),
    ("lattice_out_of_range", sub('<rhop0 value="1000" />',
                                 '<rhop0 value="1000" /><lattice bound="3" fluid="1" />'),
     ["bound='3'", "out of range"]),
    ("floating_without_mkbound", sub("<geometry>", "<floatings><floating /></floatings>"
                                     "<geometry>"), ["<floating>", "mkbound"]),
    ("precision_bad", sub(PARAM, PARAM + '<parameter key="Precision" value="16" />'),
     ["Precision", "32 or 64"]),
    ("densitydt_bad", sub('key="DensityDT" value="2"', 'key="DensityDT" value="5"'),
     ["DensityDT"]),
    ("negative_hswl", sub('<hswl value="0" auto="true" />', '<hswl value="-1" auto="false" />'),
     ["hswl", ">= 0"]),
    ("modefill_unknown", sub('<setmkbound mk="0" />', '<fillpoint x="0.2" y="0" z="0.2">'
                             '<modefill>voids</modefill></fillpoint><setmkbound mk="0" />'),
     ["voids", "'void'?"]),
    ("shape_outside_domain", lambda t: t.replace('<point x="0" y="-1" z="0" />',
                                                 '<point x="50" y="-1" z="50" />'),
     ["drawbox lies outside the drawing box", "along x, z", ":24:"]),
    ("shape_off_2d_plane", sub('<point x="0" y="-1" z="0" />', '<point x="0" y="1" z="0" />'),
     ["along y", "2-D case draws only on the plane"]),
    ("no_particles", lambda t: t.replace('<setmkbound mk="0" />', "<setmkvoid />").replace(
        "bottom | left | right", "solid"), ["no particles"]),
    ("lattice_too_big", sub('dp="0.01"', 'dp="0.00001"'), ["lattice nodes"]),
    ("unknown_casedef_child", sub("<geometry>", "<geometri /><geometry>"),
     ["geometri", "'geometry'?"]),
    ("bad_bool", sub(PARAM, PARAM + '<parameter key="DtAllParticles" value="maybe" />'),
     ["boolean"]),
    ("nan_value", sub(PARAM, '<parameter key="Visco" value="nan" />'), ["finite"]),
    ("deep_nesting", sub("<geometry>", "<geometry>" + "<a>" * 5000 + "</a>" * 5000),
     ["malformed XML"]),
    ("overflow_expression", sub(BOX, '<size x="#10^300*10^300" y="2" z="0.6" />'),
     ["not finite"]),
    ("deep_expression", sub(BOX, '<size x="#' + "(" * 240 + "1" + ")" * 240 +
                            '" y="2" z="0.6" />'), ["not a number"]),
    ("bad_boxlimitmode", sub('<setdrawmode mode="full" />',
                             '<setboxlimitmode mode="ful" />'), ["ful", "'full'?"]),
    ("mknext_below_zero", sub('<setdrawmode mode="full" />', '<setmkbound mk="0" />'
                              '<setmknextbound next="false" />'), ["below mkbound 0"]),
    ("beach_two_points", sub('<setdrawmode mode="full" />', '<drawbeach><point x="0" y="1" '
                             'z="0"/><point x="1" y="1" z="0"/></drawbeach>'),
     ["drawbeach", "at least 3"]),
    ("runlist_bomb", lambda t: t.replace(
        '<setdrawmode mode="full" />', '<runlist name="a" times="10000" />').replace(
        "</mainlist>", '</mainlist><list name="a"><runlist name="b" times="10000" /></list>'
        '<list name="b"><setdrawmode mode="full" /></list>'), ["more than"]),
]


@pytest.mark.parametrize("name,mutate,expect", CASES, ids=[c[0] for c in CASES])
def test_hostile_case_gives_clear_error(tmp_path, capsys, name, mutate, expect):
    path = tmp_path / f"{name}_Def.xml"
    path.write_bytes(mutate(BASE).encode("utf-8", "surrogateescape"))
    rc = main([str(path), str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert rc == 2, err
    assert "Traceback" not in err
    assert err.startswith("gencase: error: ")
    assert err.count("\n") == 1, err  # one message
    assert str(path) in err
    for piece in expect:
        assert piece in err, (piece, err)
    assert not (tmp_path / "out" / f"{name}.particles.npz").exists()


def test_oversized_file_is_refused(tmp_path, capsys):
    path = tmp_path / "Big_Def.xml"
    with open(path, "wb") as fh:
        fh.write(BASE.encode())
        fh.write(b"<!--" + b"x" * (17 * 1024 * 1024) + b"-->")
    assert main([str(path), str(tmp_path / "o")]) == 2
    assert "byte limit" in capsys.readouterr().err


@pytest.mark.parametrize("argv,expect", [
    (["only_one_arg"], "usage"),
    (["a.xml", "out", "-foo:1"], "unknown option -foo:1"),
    (["a.xml", "out", "-dp:abc"], "-dp:abc is not a number"),
    (["a.xml", "out", "-save:+vtkeverything"], "vtkeverything"),
    (["a.xml", "out", "-evars:1x=2"], "NAME=value"),
    (["missing_Def.xml", "out"], "case file not found"),
])
def test_bad_command_lines(tmp_path, capsys, argv, expect):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert expect in err and "Traceback" not in err


def test_case_error_fields(tmp_path):
    path = tmp_path / "E_Def.xml"
    path.write_text(BASE.replace('key="TimeMax"', 'key="TimeMaxx"'))
    with pytest.raises(CaseError) as info:
        load_case(path)
    e = info.value
    assert e.file == str(path) and e.line is not None and e.element == 'parameter key="TimeMaxx"'
    assert e.suggestion == "TimeMax" and e.expected


def test_generate_errors_are_case_errors(tmp_path):
    path = tmp_path / "G_Def.xml"
    path.write_text(BASE.replace('<setmkfluid mk="0" />', '<setmkfluid mk="30" />'))
    with pytest.raises(CaseError, match="mkfluid=30"):
        generate(load_case(path))
