"""Prescribed motion (solver.motion): every movement type against its closed-form trajectory,
chains, nesting, files, the run loop (moving square), restart and feature pruning.

The expected trajectories are written here from the definitions in DualSPHysics' XML guide
(``doc/xml_format/GenCase_CaseTemplate.xml``; ``JMotionObj::ProcesTime`` of DualSPHysics 5.4):
rectilinear ``x0 + v t`` and ``x0 + v t + a t^2 / 2``, rotation by ``w t`` (and
``w t + alpha t^2 / 2``) clockwise seen from ``axisp2``, circular motion of the point ``ref``
carried by the whole object without turning, sinusoids ``A (sin(2 pi f t + phi) - sin phi)``,
positions from a file interpolated linearly. Angles are given in degrees unless stated.
"""

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from lxml import etree
from motion_cases import SQUARE_MOTION, write_square

from solver.motion import object_motions, step_displacement
from xmlcase.motion import parse_motion
from xmlcase.xmlread import Reader

DEG = math.pi / 180.0


def motion_of(xml: str, folder: Path | None = None):
    """``{ref: ObjectMotion}`` of a ``<motion>`` block given as text."""
    src = (folder or Path(".")) / "Case_Def.xml"
    el = etree.fromstring(f"<motion>{xml}</motion>")
    return object_motions(parse_motion(Reader(src), el))


def moved(om, p0, t):
    """Where the point ``p0`` (at t = 0) is at time ``t``."""
    return (om.transform(t) @ np.append(p0, 1.0))[:3]


def test_mvrect_starts_at_begin_and_stops_at_the_end():
    om = motion_of("""<objreal ref="3"><begin mov="1" start="0.5"/>
        <mvrect id="1" duration="2"><vel x="1" y="-2" z="0.5"/></mvrect></objreal>""")[3]
    p0 = np.array([0.1, 0.2, 0.3])
    v = np.array([1.0, -2.0, 0.5])
    for t, tau in ((0.0, 0.0), (0.5, 0.0), (1.25, 0.75), (2.5, 2.0), (7.0, 2.0)):
        np.testing.assert_allclose(moved(om, p0, t), p0 + v * tau, rtol=0, atol=1e-14)


def test_mvrectace_with_and_without_velini():
    # 1: from velini (1, 0, 0) accelerating at (0.5, 0, -1); 2: no velini -> continues from
    # the velocity 1 ended with, (1 + 0.5 * 2, 0, -2)
    om = motion_of("""<objreal ref="0"><begin mov="1" start="0"/>
        <mvrectace id="1" duration="2" next="2"><velini x="1" y="0" z="0"/>
            <ace x="0.5" y="0" z="-1"/></mvrectace>
        <mvrectace id="2" duration="1"><ace x="-2" y="0" z="0"/></mvrectace>
        </objreal>""")[0]
    p0 = np.zeros(3)
    np.testing.assert_allclose(moved(om, p0, 1.5),
                               [1.5 + 0.25 * 1.5**2, 0, -0.5 * 1.5**2], atol=1e-14)
    x2, z2 = 2.0 + 0.25 * 4.0, -2.0
    tau = 0.6
    np.testing.assert_allclose(moved(om, p0, 2.0 + tau),
                               [x2 + 2.0 * tau - tau**2, 0, z2 - 2.0 * tau], atol=1e-14)


def _clockwise_about_z(p, centre, angle):
    """``p`` turned by ``angle`` clockwise seen from +z, about the vertical through centre."""
    d = p - centre
    c, s = math.cos(angle), math.sin(angle)
    return centre + np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1], d[2]])


@pytest.mark.parametrize("units, factor", [("degrees", DEG), ("radians", 1.0)])
def test_mvrot_turns_clockwise_seen_from_axisp2(units, factor):
    om = motion_of(f"""<objreal ref="1"><begin mov="1" start="0"/>
        <mvrot id="1" duration="10" anglesunits="{units}"><vel ang="30"/>
        <axisp1 x="1" y="1" z="0"/><axisp2 x="1" y="1" z="5"/></mvrot></objreal>""")[1]
    p0 = np.array([2.0, 1.0, 0.4])
    for t in (0.3, 1.0, 4.2):
        np.testing.assert_allclose(moved(om, p0, t),
                                   _clockwise_about_z(p0, np.array([1, 1, 0.0]),
                                                      30 * factor * t), atol=1e-13)
    # a quarter turn at 90 deg/s: (1, 0) from the axis goes to (0, -1) (JMatrix4::MatrixRot)
    q = motion_of("""<objreal ref="1"><begin mov="1" start="0"/><mvrot id="1" duration="2">
        <vel ang="90"/><axisp1 x="0" y="0" z="0"/><axisp2 x="0" y="0" z="1"/></mvrot>
        </objreal>""")[1]
    np.testing.assert_allclose(moved(q, np.array([1.0, 0, 0]), 1.0), [0, -1, 0], atol=1e-15)


def test_mvrotace_continues_the_angular_velocity():
    om = motion_of("""<objreal ref="1"><begin mov="1" start="0"/>
        <mvrot id="1" duration="1" next="2"><vel ang="20"/>
            <axisp1 x="0" y="0" z="0"/><axisp2 x="0" y="0" z="1"/></mvrot>
        <mvrotace id="2" duration="2"><ace ang="10"/>
            <axisp1 x="0" y="0" z="0"/><axisp2 x="0" y="0" z="1"/></mvrotace></objreal>""")[1]
    p0 = np.array([0.5, 0.0, 0.0])
    tau = 1.5
    ang = (20.0 + 20.0 * tau + 0.5 * 10.0 * tau**2) * DEG
    np.testing.assert_allclose(moved(om, p0, 1.0 + tau), _clockwise_about_z(p0, np.zeros(3), ang),
                               atol=1e-14)


@pytest.mark.parametrize("kind", ["mvcir", "mvcirace", "mvcirsinu"])
def test_circular_motions_translate_with_the_ref_point(kind):
    spec = {"mvcir": '<vel ang="45"/>',
            "mvcirace": '<ace ang="30"/><velini ang="10"/>',
            "mvcirsinu": '<freq v="0.5"/><ampl v="60"/><phase v="20"/>'}[kind]
    om = motion_of(f"""<objreal ref="2"><begin mov="1" start="0"/>
        <{kind} id="1" duration="4">{spec}<ref x="2" y="0" z="0"/>
        <axisp1 x="1" y="0" z="0"/><axisp2 x="1" y="0" z="1"/></{kind}></objreal>""")[2]
    t = 1.7
    ang = {"mvcir": 45 * t, "mvcirace": 10 * t + 15 * t * t,
           "mvcirsinu": 60 * (math.sin(2 * math.pi * 0.5 * t + 20 * DEG) - math.sin(20 * DEG))
           }[kind] * DEG
    ref = np.array([2.0, 0, 0])
    shift = _clockwise_about_z(ref, np.array([1.0, 0, 0]), ang) - ref
    for p0 in (np.array([5.0, 3.0, 1.0]), np.array([-1.0, 0.2, 0.0])):
        np.testing.assert_allclose(moved(om, p0, t), p0 + shift, atol=1e-14)


def test_mvrectsinu_per_axis_and_phase_continued():
    om = motion_of("""<objreal ref="4"><begin mov="1" start="0.2"/>
        <mvrectsinu id="1" duration="1.25" next="2"><freq x="0.8" y="0" z="2"/>
            <ampl x="0.1" y="0" z="0.02"/><phase x="90" y="0" z="0"/></mvrectsinu>
        <mvrectsinu id="2" duration="3"><freq x="0.8" y="0" z="2"/>
            <ampl x="0.1" y="0" z="0.02"/></mvrectsinu></objreal>""")[4]

    def x_of(t):  # the same sinusoid throughout: the second movement continues the phase
        tau = t - 0.2
        return np.array([0.1 * (math.sin(2 * math.pi * 0.8 * tau + math.pi / 2) - 1.0), 0,
                         0.02 * math.sin(2 * math.pi * 2 * tau)])

    for t in (0.2, 0.7, 1.45, 2.3, 4.0):
        np.testing.assert_allclose(moved(om, np.zeros(3), t), x_of(t), atol=1e-14)


def test_mvrotsinu_angle():
    om = motion_of("""<objreal ref="5"><begin mov="1" start="0"/>
        <mvrotsinu id="1" duration="9" anglesunits="radians"><freq v="0.25"/><ampl v="0.3"/>
        <phase v="0.5"/><axisp1 x="0" y="0" z="0"/><axisp2 x="0" y="0" z="1"/></mvrotsinu>
        </objreal>""")[5]
    p0 = np.array([0.3, -0.2, 0.1])
    t = 2.2
    ang = 0.3 * (math.sin(2 * math.pi * 0.25 * t + 0.5) - math.sin(0.5))
    np.testing.assert_allclose(moved(om, p0, t), _clockwise_about_z(p0, np.zeros(3), ang),
                               atol=1e-15)


def test_wait_cycle_finish_and_instantaneous():
    om = motion_of("""<objreal ref="6"><begin mov="1" start="0" finish="10.3"/>
        <wait id="1" duration="0.5" next="2"/>
        <mvrect id="2" duration="0.5" next="3"><vel x="1" y="0" z="0"/></mvrect>
        <mvrect id="3" duration="-1" next="1"><vel x="-0.5" y="0" z="0"/></mvrect>
        </objreal>""")[6]
    # each 1 s cycle: wait 0.5, move +0.5, jump back by 0.5 at once: back at x = 0
    for t, x in ((0.25, 0.0), (0.75, 0.25), (0.999, 0.499), (1.2, 0.0), (10.25, 0.0),
                 (10.6, 0.0), (10.4, 0.0)):
        np.testing.assert_allclose(moved(om, np.zeros(3), t)[0], x, atol=1e-12)
    # finish at 10.3 inside the moving part of cycle 11: stopped at x = 0.3 - 0.5 + 0.5
    om2 = motion_of("""<objreal ref="6"><begin mov="1" start="0" finish="10.8"/>
        <wait id="1" duration="0.5" next="2"/>
        <mvrect id="2" duration="0.5" next="3"><vel x="1" y="0" z="0"/></mvrect>
        <mvrect id="3" duration="-1" next="1"><vel x="-0.5" y="0" z="0"/></mvrect>
        </objreal>""")[6]
    np.testing.assert_allclose(moved(om2, np.zeros(3), 20.0)[0], 0.3, atol=1e-12)


def test_nested_objects_carry_axes_with_the_parent():
    # the parent translates at (0.2, 0, 0); the child turns about an axis that moves with it
    om = motion_of("""<obj><begin mov="1" start="0"/>
        <mvrect id="1" duration="5"><vel x="0.2" y="0" z="0"/></mvrect>
        <objreal ref="7"><begin mov="1" start="1"/>
          <mvrot id="1" duration="5"><vel ang="40"/>
          <axisp1 x="1" y="0" z="0"/><axisp2 x="1" y="0" z="1"/></mvrot></objreal>
        </obj>""")[7]
    p0 = np.array([1.5, 0.0, 0.0])
    t = 3.0
    expect = _clockwise_about_z(p0, np.array([1.0, 0, 0]), 40 * DEG * (t - 1)) + [0.2 * t, 0, 0]
    np.testing.assert_allclose(moved(om, p0, t), expect, atol=1e-14)


def test_motion_from_files(tmp_path):
    (tmp_path / "pos.csv").write_text("# t; x; z\n0.5;1.0;0\n1.5;1.4;0.2\n2.5;1.4;-0.2\n")
    (tmp_path / "ang.dat").write_text("0 0\n1 90\n3 0\n")
    oms = motion_of("""<objreal ref="8"><begin mov="1" start="1"/>
        <mvrectfile id="1" duration="10"><file name="pos.csv" fields="3" fieldtime="0"
            fieldx="1" fieldz="2"/></mvrectfile></objreal>
        <objreal ref="9"><begin mov="1" start="0"/>
        <mvrotfile id="1" duration="10"><file name="ang.dat"/>
            <axisp1 x="0" y="0" z="0"/><axisp2 x="0" y="0" z="1"/></mvrotfile></objreal>""",
                    tmp_path)
    # file time = 0.5 + (t - start); displacement from the first row; held after the last
    for t, d in ((1.0, [0, 0, 0]), (1.5, [0.2, 0, 0.1]), (2.0, [0.4, 0, 0.2]),
                 (2.5, [0.4, 0, 0.0]), (3.0, [0.4, 0, -0.2]), (9.0, [0.4, 0, -0.2])):
        np.testing.assert_allclose(moved(oms[8], np.zeros(3), t), d, atol=1e-14)
    p0 = np.array([1.0, 0, 0])
    for t, a in ((0.5, 45.0), (2.0, 45.0), (5.0, 0.0)):
        np.testing.assert_allclose(moved(oms[9], p0, t),
                                   _clockwise_about_z(p0, np.zeros(3), a * DEG), atol=1e-14)


def test_step_displacement_is_the_motion_over_the_step():
    om = motion_of("""<objreal ref="1"><begin mov="1" start="0"/><mvrot id="1" duration="5">
        <vel ang="25"/><axisp1 x="0" y="0" z="0"/><axisp2 x="0" y="0" z="1"/></mvrot>
        </objreal>""")[1]
    p = moved(om, np.array([1.0, 0.5, 0]), 0.8)
    d = step_displacement(om, 0.8, 0.01)
    np.testing.assert_allclose((d @ np.append(p, 1))[:3], moved(om, np.array([1.0, 0.5, 0]),
                                                                0.81), atol=1e-15)


# -- the run loop -----------------------------------------------------------------------------

def _gencase(def_xml: Path, out: Path) -> Path:
    from xmlcase.cli import main as gencase_main

    assert gencase_main([str(def_xml), str(out)]) == 0
    return out


def _square_x(t):
    """x displacement of the moving square of SQUARE_MOTION (0.5 m/s to and fro, 0.2 s each,
    from t = 0.02)."""
    tau = max(t - 0.02, 0.0) % 0.4
    return 0.5 * tau if tau <= 0.2 else 0.5 * (0.4 - tau)


@pytest.mark.parametrize("step", [1, 2])
def test_moving_square_follows_its_trajectory(tmp_path, step):
    from solver.run import run_case
    from solver.snapshot import list_snapshots, read_snapshot

    out = _gencase(write_square(tmp_path, step=step, tmax=0.3, tout=0.03), tmp_path / "out")
    s = run_case(out, progress=None, stream=None)
    assert s["status"] == "finished" and s["features"]["motion"] is True
    snaps = [read_snapshot(p) for p in list_snapshots(out / "data")]
    first = snaps[0]
    sel0 = first.ptype == 2
    assert sel0.sum() == 110 and set(first.mk[sel0].tolist()) == {11}
    ref = first.pos[sel0][np.argsort(first.idp[sel0])]
    fixed0 = first.pos[first.ptype == 0][np.argsort(first.idp[first.ptype == 0])]
    for snap in snaps[1:]:
        sel = snap.ptype == 2
        order = np.argsort(snap.idp[sel])
        pos = snap.pos[sel][order]
        np.testing.assert_allclose(pos[:, 0] - ref[:, 0], _square_x(snap.time), rtol=0,
                                   atol=1e-12)
        np.testing.assert_array_equal(pos[:, 2], ref[:, 2])
        # the wall velocity is the displacement of the last step over its dt: +-0.5 m/s
        # inside a leg of the motion
        tau = (snap.time - 0.02) % 0.4
        if 0.01 < tau < 0.19 or 0.21 < tau < 0.39:
            np.testing.assert_allclose(snap.vel[sel][:, 0], 0.5 if tau < 0.2 else -0.5,
                                       rtol=1e-6)
        # fixed walls stay where they are, and no fluid particle gets inside the square
        fx = snap.pos[snap.ptype == 0][np.argsort(snap.idp[snap.ptype == 0])]
        np.testing.assert_array_equal(fx, fixed0)
        fl = snap.pos[snap.ptype == 1]
        x0 = pos[:, 0].min() + 0.01
        x1 = pos[:, 0].max() - 0.01
        inside = (fl[:, 0] > x0) & (fl[:, 0] < x1) & (fl[:, 2] > pos[:, 2].min() + 0.01) \
            & (fl[:, 2] < pos[:, 2].max() - 0.01)
        assert not inside.any()
    # the square pushes the water: after the first leg (to the right) the fluid carries
    # x momentum in the direction of the motion
    mid = min(snaps, key=lambda s: abs(s.time - 0.2))
    fl = mid.ptype == 1
    assert float((mid.mass[fl] * mid.vel[fl, 0]).sum()) > 0.0


def test_moving_wall_velocity_enters_the_pair_terms():
    # the pair kernel treats a ptype-2 particle as any boundary and uses its velocity:
    # a moving wall neighbour gives the fluid particle exactly the rates a ptype-0 wall with
    # that velocity gives, and other rates than a wall at rest
    from test_terms import rates

    from solver.features import Features

    f = Features(dim=2)
    pos = [[0.0, 0, 0.0], [0.015, 0, 0.005]]
    rho = [1000.5, 1000.0]
    moving = rates(f, pos, [[0, 0, 0], [-0.3, 0, 0.1]], rho, [1, 2])
    as_fixed = rates(f, pos, [[0, 0, 0], [-0.3, 0, 0.1]], rho, [1, 0])
    at_rest = rates(f, pos, [[0, 0, 0], [0, 0, 0]], rho, [1, 2])
    for a, b in zip(moving, as_fixed, strict=True):
        np.testing.assert_array_equal(a, b)
    assert abs(moving[1][0] - at_rest[1][0]) > 1e-3 * abs(moving[1][0])


def test_restart_continues_the_motion(tmp_path):
    from solver.run import run_case
    from solver.snapshot import list_snapshots, read_snapshot

    full = _gencase(write_square(tmp_path / "a", step=1, tmax=0.08, tout=0.02), tmp_path / "fa")
    half = _gencase(write_square(tmp_path / "b", step=1, tmax=0.08, tout=0.02), tmp_path / "fb")
    run_case(full, progress=None, stream=None)
    run_case(half, overrides={"time_max": 0.04}, progress=None, stream=None)
    run_case(half, restart=2, progress=None, stream=None)
    a = read_snapshot(list_snapshots(full / "data")[-1])
    b = read_snapshot(list_snapshots(half / "data")[-1])
    assert a.step == b.step and a.time == b.time
    for key in ("pos", "vel", "rho", "idp"):
        np.testing.assert_array_equal(getattr(a, key), getattr(b, key))


def test_case_without_motion_does_not_import_motion(tmp_path):
    code = (
        "import sys; from solver.run import run_case\n"
        "run_case(sys.argv[1], max_steps=3, progress=None, stream=None)\n"
        "print('solver.motion' in sys.modules)\n"
    )
    render = [sys.executable, "-m", "templates.cli", "render", "stilltank", "-o",
              str(tmp_path / "r"), "--set", "dp=0.05"]
    subprocess.run(render, check=True, capture_output=True)
    xml = next((tmp_path / "r").glob("*_Def.xml"))
    subprocess.run([sys.executable, "-m", "xmlcase.cli", str(xml), str(tmp_path / "out")],
                   check=True, capture_output=True)
    res = subprocess.run([sys.executable, "-c", code, str(tmp_path / "out")],
                         capture_output=True, text=True, check=True)
    assert res.stdout.strip().splitlines()[-1] == "False"
    # and the moving square does import it
    _gencase(write_square(tmp_path / "sq"), tmp_path / "sqout")
    res = subprocess.run([sys.executable, "-c", code, str(tmp_path / "sqout")],
                         capture_output=True, text=True, check=True)
    assert res.stdout.strip().splitlines()[-1] == "True"


def test_moving_boundary_leaving_the_domain_stops_the_run(tmp_path):
    from solver.run import DivergenceError, run_case

    # straight up at 5 m/s: out through the top of the domain (the walls' top) in 0.05 s
    fast = SQUARE_MOTION.replace('x="0.5" y="0" z="0"', 'x="0" y="0" z="5"').replace(
        'duration="0.2"', 'duration="5"')
    out = _gencase(write_square(tmp_path, fast, tmax=0.2), tmp_path / "out")
    with pytest.raises(DivergenceError, match="moving boundary mk 11 left the simulation"):
        run_case(out, progress=None, stream=None)
