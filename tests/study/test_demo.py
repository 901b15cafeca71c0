"""``stepsph demo``: option errors, a failing stage, and a tiny real run of the UQ chute.

The real run (dp 0.025 m, 0.1 s) only checks that every stage runs and the report is written;
at that resolution and time the water has not reached the steps, so no hydraulics is asserted
(the report's checks are tested on analytic profiles in test_demo_report.py).
"""

from __future__ import annotations

import sys
from pathlib import Path

import pandas as pd
import pytest

from templates.cli import main
from templates.study.demo import DemoError, _established_window, demo_params, run_demo

FAKE = Path(__file__).with_name("fake_stage.py")


def test_demo_params_and_bad_parameter():
    p = demo_params(0.02, 3.0, ["coefsound=15"])
    assert p["dp"] == "0.02" and p["time_max"] == "3" and p["coefsound"] == "15"
    with pytest.raises(DemoError, match="parameter 'dp'"):
        demo_params(0.05, 3.0)  # a step 0.10 m high is lower than 3 dp
    with pytest.raises(DemoError, match="not KEY=VALUE"):
        demo_params(0.02, 3.0, ["coefsound"])


@pytest.mark.parametrize("argv, needle", [
    (["--set", "nosuch=1"], "no parameter 'nosuch'"),
    (["--threads", "0"], "--threads 0"),
    (["--tmax", "-1"], "must be > 0"),
    (["--dp", "abc"], "invalid float value"),
])
def test_demo_cli_bad_input_exit_2(tmp_path, capsys, argv, needle):
    try:
        rc = main(["demo", "-o", str(tmp_path / "d"), *argv])
    except SystemExit as exc:  # argparse's own errors exit 2 too
        rc = exc.code
    assert rc == 2
    err = capsys.readouterr().err
    assert needle in err
    assert "Traceback" not in err
    assert not (tmp_path / "d" / "out").exists()


def _tables(tmp_path, q2, t_start):
    t = [0.1 * i for i in range(len(q2))]
    prefix = tmp_path / "M"
    pd.DataFrame({"Part": range(len(t)), "Time [s]": t, "q2": q2}).to_csv(
        f"{prefix}_Spillway.csv", sep=";", index=False)
    pd.DataFrame({"t_start [s]": [t_start], "t_end [s]": [t[-1]], "quantity": ["q2"],
                  "mean": [0.0], "std": [0.0], "n": [3]}).to_csv(
        f"{prefix}_SpillwaySummary.csv", sep=";", index=False)
    return prefix


def test_established_window_waits_for_the_flow(tmp_path):
    # q2 still zero is "steady" for the detection; the window must start at the arrival
    q = 0.058
    notes = []
    w = _established_window(_tables(tmp_path, [0.0] * 10 + [q] * 20, 0.0), q, 3.0, notes)
    assert w[0] == pytest.approx(1.0) and w[1] == pytest.approx(2.9, abs=1e-5)
    assert "reached the chute foot" in notes[0]
    notes = []
    w = _established_window(_tables(tmp_path, [0.0] * 30, 0.0), q, 3.0, notes)
    assert w[0] == pytest.approx(0.6 * 3.0)  # the last 40 % of the run
    assert "NOT established" in notes[0]
    notes = []  # detected window already after the arrival: kept
    assert _established_window(_tables(tmp_path, [0.0] * 5 + [q] * 25, 1.5), q, 3.0,
                               notes) is None
    assert notes == []


def test_demo_failed_stage_names_stage_and_log(tmp_path, monkeypatch):
    monkeypatch.setenv("FAKE_STAGE_LOG", str(tmp_path / "calls.log"))
    monkeypatch.setenv("FAKE_STAGE_FAIL", "sphrun")
    cmds = {s: [sys.executable, str(FAKE), s] for s in ("render", "gencase", "sphrun",
                                                        "measuretool")}
    lines = []
    with pytest.raises(DemoError) as exc:
        run_demo(tmp_path / "d", dp=0.02, tmax=1.0, threads=1, commands=cmds, say=lines.append,
                 progress_every=0.05)
    msg = str(exc.value)
    assert msg.startswith("sphrun exited with status 2")
    assert "something named went wrong" in msg
    assert str(tmp_path / "d" / "logs" / "sphrun.log") in msg
    assert any(line.startswith("[3/5] sphrun") for line in lines)
    assert not (tmp_path / "d" / "report").exists()


@pytest.mark.long  # 44 s on a 2-core machine at load 2.5: run by .ci/run's second step
def test_demo_tiny_real_run(tmp_path):
    # the solver runs inlet/outlet zones (issue 4): a failing stage is a failure, not a skip
    lines = []
    report = run_demo(tmp_path / "d", dp=0.025, tmax=0.1, threads=1, sets=["time_out=0.02"],
                      say=lines.append, timeout_s=600)
    assert report == tmp_path / "d" / "report" / "REPORT.md"
    text = report.read_text()
    assert "dp | 0.025 m" in text
    assert "Regime: nappe/transition" in text
    steps = pd.read_csv(report.with_name("steps.csv"), sep=";")
    assert list(steps["step"]) == [3, 4, 5, 6, 7, 8]
    for name in ("snapshot.png", "steps.png", "series.png", "UQChute_Spillway.csv"):
        assert (report.parent / name).stat().st_size > 0, name
    assert any("report" in line for line in lines)
    for stage in ("render", "gencase", "sphrun", "measuretool"):
        assert (tmp_path / "d" / "logs" / f"{stage}.log").is_file(), stage


@pytest.mark.parametrize("busy, threads, expect", [
    ((5.0, 2), None, "1 thread(s)"),   # cores busy: one thread by default
    (None, None, "2 thread(s)"),        # idle: two
    ((5.0, 2), 2, "2 thread(s)"),       # an explicit choice is kept, with a warning
])
def test_demo_default_threads(tmp_path, monkeypatch, busy, threads, expect):
    import templates.study.demo as demo

    monkeypatch.setattr(demo, "_busy_cores", lambda: busy)
    monkeypatch.setattr(demo, "_cores", lambda: 2)
    monkeypatch.setenv("FAKE_STAGE_LOG", str(tmp_path / "calls.log"))
    monkeypatch.setenv("FAKE_STAGE_FAIL", "render")
    cmds = {s: [sys.executable, str(FAKE), s] for s in ("render", "gencase", "sphrun",
                                                        "measuretool")}
    lines = []
    with pytest.raises(DemoError, match="^render exited"):
        run_demo(tmp_path / "d", threads=threads, commands=cmds, say=lines.append)
    assert expect in lines[0]
    assert any("5.0 other runnable processes" in line for line in lines) == (busy is not None)


@pytest.mark.parametrize("tmax, window_start, expect", [
    (5.0, 3.0, ["-steady:3:5.05"]),   # the measured window of the default case: fixed
    (1.0, 3.0, []),                   # too short for it: the detection (no -steady first)
    (5.0, None, []),                  # --window-start auto: the detection
])
def test_demo_window_start(tmp_path, monkeypatch, tmax, window_start, expect):
    import json

    log = tmp_path / "calls.log"
    monkeypatch.setenv("FAKE_STAGE_LOG", str(log))
    cmds = {s: [sys.executable, str(FAKE), s] for s in ("render", "gencase", "sphrun",
                                                        "measuretool")}
    with pytest.raises(DemoError):  # the fake measuretool writes no tables for the report
        run_demo(tmp_path / "d", dp=0.02, tmax=tmax, threads=1, commands=cmds,
                 say=lambda line: None, window_start=window_start, progress_every=0.05)
    calls = [json.loads(line) for line in log.read_text().splitlines()]
    first = next(c for c in calls if c[0] == "measuretool")
    assert [a for a in first if a.startswith("-steady")] == expect


def test_demo_window_start_option():
    from templates.study.demo import DEFAULT_WINDOW_START, build_parser

    p = build_parser()
    assert p.parse_args([]).window_start == DEFAULT_WINDOW_START
    assert p.parse_args(["--window-start", "auto"]).window_start is None
    assert p.parse_args(["--window-start", "2.5"]).window_start == 2.5
    with pytest.raises(SystemExit):
        p.parse_args(["--window-start", "-1"])
