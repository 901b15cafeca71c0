"""The pipeline runner's result: the spillway summary's means, deviations, standard errors,
the storage rate, and the solver's cost from run.json (templates.study.runners)."""

from __future__ import annotations

import json

import pandas as pd
import pytest

from templates.study.runners import RunnerError, read_spillway_summary, solver_cost


def write_summary(path, with_sem=True):
    rows = [{"t_start [s]": 3.0, "t_end [s]": 5.0, "quantity": "eta", "mean": 88.0, "std": 4.0,
             "n": 41, "sem": 0.4, "batches": 8, "normalised": None},
            {"t_start [s]": 3.0, "t_end [s]": 5.0, "quantity": "q2", "mean": 0.11, "std": 0.01,
             "n": 41, "sem": 0.002, "batches": 8, "normalised": None},
            {"t_start [s]": 3.0, "t_end [s]": 5.0, "quantity": "dV12/dt", "mean": 0.001,
             "std": 0.0, "n": 41, "sem": None, "batches": 0, "normalised": 0.01}]
    df = pd.DataFrame(rows)
    if not with_sem:
        df = df.drop(columns=["sem", "batches"])
    df.to_csv(path, sep=";", index=False)


def test_summary_with_standard_errors(tmp_path):
    write_summary(tmp_path / "S.csv")
    out = read_spillway_summary(tmp_path / "S.csv")
    assert out["eta"] == 88.0 and out["eta_std"] == 4.0 and out["eta_sem"] == 0.4
    assert out["q2_sem"] == pytest.approx(0.002)
    assert out["dV12_dt_over_q"] == pytest.approx(0.01)
    assert out["t_start"] == 3.0 and out["t_end"] == 5.0


def test_older_summary_without_standard_errors(tmp_path):
    write_summary(tmp_path / "S.csv", with_sem=False)
    out = read_spillway_summary(tmp_path / "S.csv")
    assert "eta_sem" not in out and out["eta_std"] == 4.0


def test_summary_without_eta_is_an_error(tmp_path):
    pd.DataFrame({"quantity": ["q2"], "mean": [0.1], "std": [0.0]}).to_csv(
        tmp_path / "S.csv", sep=";", index=False)
    with pytest.raises(RunnerError, match="no eta"):
        read_spillway_summary(tmp_path / "S.csv")


def test_solver_cost(tmp_path):
    (tmp_path / "run.json").write_text(json.dumps(
        {"status": "finished", "steps": 1200, "cpu_s": 12.5, "particles": 3000,
         "features": {"a": 1}}))
    assert solver_cost(tmp_path) == {"solver_steps": 1200, "solver_cpu_s": 12.5,
                                     "solver_particles": 3000}
    assert solver_cost(tmp_path / "missing") == {}
