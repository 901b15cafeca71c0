"""Options act or are refused; a stale sweep lock is taken over; a missing extra is named;
stage logs stream; a sweep counts only a ``finished`` sphrun as a result."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from postproc.cli import main as measuretool
from templates.study.cli import main_sweep
from templates.study.engine import folder_lock
from templates.study.runners import RunnerError, pipeline_runner
from templates.study.store import StoreError
from xmlcase.cli import main as gencase

HERE = Path(__file__).parent
sys.path.insert(0, str(HERE.parent / "postproc"))
from pp_synthetic import lattice, make_snapshot, write_series  # noqa: E402

FAKE = HERE.parent / "study" / "fake_stage.py"


def one_error(capsys) -> str:
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and ": error: " in lines[0] and "Traceback" not in err, err
    return lines[0]


@pytest.fixture(scope="module")
def case_xml(tmp_path_factory):
    root = tmp_path_factory.mktemp("opts")
    subprocess.run([str(Path(sys.executable).parent / "stepsph"), "render", "stilltank", "-o",
                    str(root), "--set", "dp=0.05"], check=True, capture_output=True)
    (xml,) = root.glob("*_Def.xml")
    return xml


def test_gencase_threads_and_createdirs_act_or_are_refused(case_xml, tmp_path, capsys):
    assert gencase([str(case_xml), str(tmp_path / "a"), "-threads:4", "-save:-all"]) == 2
    assert "-threads:4" in one_error(capsys)
    assert not (tmp_path / "a").exists()
    assert gencase([str(case_xml), str(tmp_path / "b" / "c"), "-createdirs:0"]) == 2
    assert "-createdirs:0" in one_error(capsys)
    assert gencase([str(case_xml), str(tmp_path / "d"), "-createdirs:yes"]) == 2
    assert "expected 0 or 1" in one_error(capsys)
    assert gencase([str(case_xml), str(tmp_path / "e"), "-threads:1", "-createdirs:0",
                    "-save:-all"]) == 0
    assert any((tmp_path / "e").glob("*.particles.npz"))


@pytest.fixture
def synthetic_run(tmp_path):
    pos = lattice(0.02, (0.0, 0.0, 0.0), (0.4, 0.0, 0.2))
    pos[:, 1] = 0.0
    write_series(tmp_path / "run", [make_snapshot(pos, 0.02, 2, time=t, part=k)
                                      for k, t in enumerate((0.0, 0.1))])
    spill = tmp_path / "spill.json"
    spill.write_text(json.dumps({"edges": [[0.0, 0.2], [0.4, 0.0]]}) + "\n")
    return tmp_path / "run", spill


@pytest.mark.parametrize("opt", ["-kclimit:0.3", "-kcorr:linear", "-kcdummy:0",
                                 "-onlytype:+bound"])
def test_measuretool_refuses_options_that_spillway_ignores(synthetic_run, capsys, opt):
    run, spill = synthetic_run
    assert measuretool([str(run), "-spillway", str(spill), opt, "-quiet"]) == 2
    msg = one_error(capsys)
    assert opt.split(":")[0] in msg and "-spillway" in msg


def test_measuretool_ctrl_c_is_one_line(synthetic_run, capsys, monkeypatch):
    import postproc.cli as cli

    def interrupted(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(cli, "measure_points", interrupted)
    run, _ = synthetic_run
    assert measuretool([str(run), "-pointsdef:pt=0.1:0:0.1", "-quiet"]) == 130
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "interrupted" in err and "Traceback" not in err


@pytest.mark.parametrize("extra", [["--workers", "2"], ["--allowed-failures", "1"]])
def test_sweep_refuses_options_a_running_scheduler_ignores(tmp_path, capsys, extra):
    assert main_sweep([str(tmp_path / "s"), "--runner", "synthetic", "--N", "30",
                       "--alpha", "21.8", "--q", "0.1", "--scheduler", "tcp://127.0.0.1:9",
                       *extra]) == 2
    assert extra[0] in one_error(capsys)
    assert not (tmp_path / "s" / "sweep.json").exists()


def test_sweep_without_the_study_extra_names_it(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "dask", None)  # import dask -> ImportError
    monkeypatch.setitem(sys.modules, "distributed", None)
    assert main_sweep([str(tmp_path / "s"), "--runner", "synthetic", "--N", "30",
                       "--alpha", "21.8", "--q", "0.1", "--no-progress"]) == 2
    assert "pip install 'stepsph[study]'" in one_error(capsys)


def test_stale_lock_of_a_reused_pid_is_taken_over_with_a_message(tmp_path):
    lock = tmp_path / "sweep.lock"
    host = socket.gethostname()
    said = []
    # the lock of a client killed an hour ago whose pid now belongs to a younger process
    # (the lock format of earlier versions: host and pid only)
    young = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(30)"])
    try:
        lock.write_text(f"{host} {young.pid}\n")
        old = time.time() - 3600
        os.utime(lock, (old, old))
        with folder_lock(tmp_path, say=said.append):
            assert lock.read_text().split()[:2] == [host, str(os.getpid())]
        assert said and f"pid {young.pid}" in said[0] and "no longer running" in said[0]
        # a live lock holder (this very process, started before its lock) is respected
        lock.write_text(f"{host} {os.getpid()}\n")
        with pytest.raises(StoreError, match="another sweep"), folder_lock(tmp_path):
            pass
    finally:
        young.kill()
        young.wait()


def _fake_params(tmp_path, **extra):
    cmds = {s: [sys.executable, str(FAKE), s] for s in ("render", "gencase", "sphrun",
                                                        "measuretool")}
    return {"run_id": "r", "N": 40, "alpha": 26.57, "q": 0.1653, "template": "chute",
            "commands": cmds, **extra}


def test_pipeline_counts_only_a_finished_sphrun(tmp_path, monkeypatch):
    monkeypatch.setenv("FAKE_STAGE_LOG", str(tmp_path / "calls.jsonl"))
    monkeypatch.setenv("FAKE_STAGE_STATUS", "stopped")  # e.g. --max-steps in sphrun_args
    with pytest.raises(RunnerError, match="status 'stopped', not 'finished'"):
        pipeline_runner(_fake_params(tmp_path), tmp_path / "run")


def test_stage_log_streams_to_disk_before_a_timeout(tmp_path, monkeypatch):
    monkeypatch.setenv("FAKE_STAGE_LOG", str(tmp_path / "calls.jsonl"))
    monkeypatch.setenv("FAKE_STAGE_SLEEP", "sphrun")
    with pytest.raises(RunnerError, match=r"sphrun: no result after 3 s") as exc:
        pipeline_runner(_fake_params(tmp_path, timeout_s=3), tmp_path / "run")
    log = tmp_path / "run" / "logs" / "sphrun.log"
    assert str(log) in str(exc.value)
    assert "a line the log shows as it comes" in log.read_text()


def test_sphrun_buffer_without_zone_is_one_line(tmp_path, capsys):
    """A particle set whose inlet buffer particle has no zone (solver.inflow.attach's check)
    is bad input naming the file, not a ValueError traceback."""
    import dataclasses

    from conftest import render_and_generate

    from solver.cli import main as sphrun
    from xmlcase.particleset import NO_ZONE, read_particleset, write_particleset

    _, case = render_and_generate(tmp_path, "channel", 0.02, length=0.4)
    (path,) = case.glob("*.particles.npz")
    pset = read_particleset(path)
    zone = pset.zone.copy()
    zone[int(np.flatnonzero(pset.ptype == 3)[0])] = NO_ZONE
    write_particleset(path, dataclasses.replace(pset, zone=zone))
    assert sphrun([str(case), "--quiet", "--max-steps", "1"]) == 2
    msg = one_error(capsys)
    assert path.name in msg and "no valid zone index" in msg
