"""The demo report's checks against the numbers of validation-data.md section 3 (no solver run).

The stand-in measurements are analytic profiles: a power law V = V90 (y/Y90)^(1/N) under a
uniform air concentration, scaled so that they carry the imposed discharge, the profile for
which validation-data.md 3.4 derives (Y90/dc)(V90/Vc) = (N + 1)/(N (1 - Cmean)).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest

import templates
from postproc.hydraulics import critical_depth, critical_velocity
from templates.study.report import (
    continuity_product,
    energy_bound,
    flow_criteria,
    flow_regime,
    mean_profiles,
    profile_shape,
    step_table,
    write_demo_report,
)

Q22 = 0.058  # m^2/s, run Q22 (method.md section 2)
STEP_H, STEP_L = 0.10, 0.25


def test_critical_flow_q22():
    # validation-data.md 3.1: dc = 0.0700 m, Vc = 0.829 m/s, dc/h = 0.700
    assert critical_depth(Q22) == pytest.approx(0.0700, abs=5e-5)
    assert critical_velocity(Q22) == pytest.approx(0.829, abs=5e-4)


def test_energy_bound_q22():
    # validation-data.md 3.4: at most 3.40 at step 3 and 5.09 at step 8 for run Q22
    dc = critical_depth(Q22)
    assert energy_bound(3, STEP_H, dc) == pytest.approx(3.40, abs=0.005)
    assert energy_bound(8, STEP_H, dc) == pytest.approx(5.09, abs=0.005)


def test_flow_regime_q22_is_nappe_transition():
    # validation-data.md 3.2: Q22 (dc/h = 0.70) is nappe/transition flow by both criteria
    r = flow_regime(Q22, STEP_H, STEP_L)
    assert r.dc_over_h == pytest.approx(0.700, abs=5e-4)
    assert r.ohtsu_limit == pytest.approx(7 / 6 * 0.4 ** (1 / 6))
    assert not r.rajaratnam_skimming and not r.ohtsu_skimming
    assert r.verdict == "nappe/transition"


def test_flow_regime_skimming_and_disagreement():
    g = 9.81
    q_dc = lambda dc: math.sqrt(g * dc**3)  # noqa: E731  (inverse of dc = (q^2/g)^(1/3))
    big = flow_regime(q_dc(1.2 * STEP_H), STEP_H, STEP_L)
    assert big.verdict == "skimming"
    # dc/h = 0.9 > 0.8 (Rajaratnam) but h/dc = 1.11 > 1.0015 (Ohtsu): the criteria disagree
    mid = flow_regime(q_dc(0.9 * STEP_H), STEP_H, STEP_L)
    assert mid.rajaratnam_skimming and not mid.ohtsu_skimming
    assert mid.verdict == "criteria disagree"


def _power_law_profile(y, y90, n, c_mean, q):
    """C = c_mean below Y90, 0.9 at Y90 rising to 1 over 0.1 Y90; V90 chosen to carry q."""
    v90 = q * (n + 1) / (n * (1 - c_mean) * y90)
    c = np.where(y < y90, c_mean, np.minimum(1.0, 0.9 + (y - y90) / y90))
    v = v90 * (y / y90) ** (1.0 / n)
    return c, v, v90


def test_profile_shape_recovers_power_law_and_continuity():
    y90, n, c_mean = 0.05, 6.0, 0.15
    y = np.linspace(0.0, 0.1, 2001)
    c, v, v90 = _power_law_profile(y, y90, n, c_mean, Q22)
    cm, nn, q90 = profile_shape(y, c, v, y90, v90)
    assert nn == pytest.approx(n, rel=1e-6)
    assert cm == pytest.approx(c_mean, abs=1e-3)
    assert q90 == pytest.approx(Q22, rel=2e-3)
    # validation-data.md 3.4: (Y90/dc)(V90/Vc) = (N+1)/(N(1-Cmean)) for this profile
    dc, vc = critical_depth(Q22), critical_velocity(Q22)
    assert (y90 / dc) * (v90 / vc) == pytest.approx(continuity_product(n, c_mean), rel=1e-9)
    assert continuity_product(n, c_mean) > 1


def _stand_in(tmp_path, y90s, ns, c_means, window=(1.0, 2.0), dy=0.0005):
    """measuretool-shaped CSVs for the ten UQ step edges (Y90_k, V90_k for k = 0..9).

    The jump of C at Y90 costs the trapezoidal Cmean about (0.9 - C) dy/(2 Y90): 0.5 % of
    (N+1)/(N(1-Cmean)) at dy = 0.5 mm, Y90 = 40 mm.
    """
    times = np.arange(0.0, 2.01, 0.1)
    y = np.round(np.arange(0.0, 0.28, dy), 6)
    table, prof = [], []
    for part, t in enumerate(times):
        row = {"Part": part, "Time [s]": t, "q1": Q22 * min(1.0, t), "q2": Q22 * min(1.0, t)}
        for k in range(10):
            c, v, v90 = _power_law_profile(y, y90s[k], ns[k], c_means[k], Q22)
            row[f"Y90_{k}"], row[f"V90_{k}"] = y90s[k], v90
            prof.append(pd.DataFrame({"Part": part, "Time [s]": t, "step": k, "y [m]": y,
                                      "C [-]": c, "V [m/s]": v}))
        table.append(row)
    table = pd.DataFrame(table)
    sel = (table["Time [s]"] >= window[0]) & (table["Time [s]"] <= window[1])
    rows = []
    for col in table.columns[2:]:
        x = table.loc[sel, col]
        rows.append({"quantity": col, "mean": x.mean(), "std": x.std(), "n": int(sel.sum())})
    summary = pd.DataFrame(rows)
    summary.insert(0, "t_end [s]", window[1])
    summary.insert(0, "t_start [s]", window[0])
    prefix = tmp_path / "measure" / "UQChute"
    prefix.parent.mkdir()
    table.to_csv(f"{prefix}_Spillway.csv", sep=";", index=False)
    summary.to_csv(f"{prefix}_SpillwaySummary.csv", sep=";", index=False)
    pd.concat(prof).to_csv(f"{prefix}_SpillwayProfiles.csv", sep=";", index=False)
    return prefix, summary, pd.concat(prof)


def test_step_table_checks(tmp_path):
    dc = critical_depth(Q22)
    y90s = [0.04] * 10
    ns = [6.0] * 10
    cm = [0.1] * 10
    _, summary, prof = _stand_in(tmp_path, y90s, ns, cm)
    means = mean_profiles(prof, (1.0, 2.0))
    tab = step_table(summary, means, Q22, STEP_H)
    assert list(tab["step"]) == [3, 4, 5, 6, 7, 8]
    assert tab["Y90/dc"].to_numpy() == pytest.approx(0.04 / dc)
    assert tab["N"].to_numpy() == pytest.approx(6.0, rel=1e-3)
    assert tab["(Y90/dc)(V90/Vc)"].to_numpy() == pytest.approx(
        tab["(N+1)/(N(1-Cmean))"].to_numpy(), rel=0.01)
    assert tab["q90/q"].to_numpy() == pytest.approx(1.0, abs=0.01)
    assert tab["continuity ok"].all()
    # V90/Vc = (N+1)/(N(1-C)) * dc/Y90 = 1.2963 * 1.75 = 2.27: below the bound on every step
    assert tab["energy ok"].all()
    assert tab["energy bound"].iloc[0] == pytest.approx(3.40, abs=0.005)


def test_step_table_flags_violations(tmp_path):
    # a thin fast layer: V90/Vc = 1.2963 * dc/Y90 = 9.1 at Y90 = 0.01 m breaks the energy
    # bound (3.40 .. 5.09); a too thin and slow one breaks continuity (product < 1)
    y90s = [0.01] * 10
    _, summary, prof = _stand_in(tmp_path, y90s, [6.0] * 10, [0.1] * 10)
    v90 = Q22 * 7.0 / (6.0 * 0.9 * 0.01)  # the stand-in's V90 (_power_law_profile)
    prof.loc[prof["step"] == 4, "V [m/s]"] *= 0.5 / v90  # step 5: slow, V90 0.5 m/s
    tab = step_table(summary, mean_profiles(prof, (1.0, 2.0)), Q22, STEP_H)
    assert not tab.set_index("step").loc[3, "energy ok"]
    assert not tab.set_index("step").loc[5, "continuity ok"]
    assert tab.set_index("step").loc[5, "energy ok"]


def test_write_demo_report_stand_in(tmp_path):
    templates.write_all("ucchute", tmp_path / "case", dp=0.02)
    spill_path = next((tmp_path / "case").glob("*Spillway*.json"))
    spill = json.loads(spill_path.read_text())
    assert spill["q"] == Q22
    prefix, _, _ = _stand_in(tmp_path, [0.03 + 0.002 * k for k in range(10)], [5.0] * 10,
                             [0.2] * 10)
    rep = write_demo_report(tmp_path / "report", spill_path, prefix, None,
                            timings={"sphrun_s": 12.5}, settings={"dp": 0.02, "threads": 2},
                            command="stepsph demo --dp 0.02")
    text = rep.read_text()
    for needle in ("dp | 0.02 m", "nappe/transition", "13.08 %", "7.06 %",
                   "does not give the UQ measured", "(N+1)/(N(1-Cmean))",
                   "averaging window | 1 to 2 s", "Continuity check passed on 6 of 6",
                   "energy bound on 6 of 6", "(100 % of the imposed q)",
                   "q2/q = 1.000 (interpolated, mean of the snapshots: 1.000) | **yes**",
                   "(dV12/dt)/q = n/a | not measured",
                   "smallest Y90/dp = 1.7 (mean of the snapshots' Y90: 1.7) | **NO**",
                   "time-mean air concentration over the averaging window",
                   "The run resolves an established flow: **no**"):
        assert needle in text, needle
    steps = pd.read_csv(tmp_path / "report" / "steps.csv", sep=";")
    assert list(steps["step"]) == [3, 4, 5, 6, 7, 8]
    assert steps["Y90 [m]"].to_numpy() == pytest.approx([0.034, 0.036, 0.038, 0.040, 0.042,
                                                         0.044])
    # steady stand-in profiles: the time-mean profile and the snapshots agree, without spread
    assert steps["Y90 snapshots [m]"].to_numpy() == pytest.approx(steps["Y90 [m]"].to_numpy())
    assert steps["Y90 sem [m]"].to_numpy() == pytest.approx(0.0, abs=1e-12)
    for name in ("profiles.png", "steps.png", "series.png", "UQChute_SpillwaySummary.csv"):
        assert (tmp_path / "report" / name).stat().st_size > 0, name


def test_step_table_takes_the_time_mean_profiles_y90(tmp_path):
    """Y90 of the time-mean C (a probe's, Chanson & Toombes 2002), not the snapshots' mean.

    Every other snapshot of step 3 carries its layer detached as a jet (the same 0.04 m of
    water lifted by 0.02 m, air under it): that snapshot's own Y90 is at the bed, while the
    time-mean C reaches 0.9 at the jet's top, 0.06 m. The criterion of 8 dp (dp 0.004) holds:
    the smallest profile Y90 is 10 dp (the other steps' 0.04 m), the snapshots' mean is 5 dp.
    """
    _, summary, prof = _stand_in(tmp_path, [0.04] * 10, [6.0] * 10, [0.0] * 10)
    y = prof["y [m]"].to_numpy()
    odd = (prof["step"] == 2) & (prof["Part"] % 2 == 1)
    prof.loc[odd, "C [-]"] = np.where((y[odd] >= 0.02) & (y[odd] < 0.06), 0.0, 1.0)
    window = (1.0, 2.0)
    # the summary as measuretool would write it: the snapshots' Y90 of step 3 averages 0.02 m
    summary.loc[summary["quantity"] == "Y90_2", "mean"] = 0.02
    tab = step_table(summary, mean_profiles(prof, window), Q22, STEP_H, profiles=prof,
                     window=window).set_index("step")
    assert 0.0595 <= tab.loc[3, "Y90 [m]"] <= 0.0605
    assert tab.loc[3, "Y90 snapshots [m]"] == pytest.approx(0.02)
    c = flow_criteria(pd.DataFrame({"quantity": ["q2", "dV12/dt"], "mean": [Q22, 0.0]}),
                      tab.reset_index(), Q22, 0.004)
    assert c.y90_ok and c.min_y90_dp == pytest.approx(10.0)
    assert c.min_y90_snapshots_dp == pytest.approx(5.0)


@pytest.mark.parametrize("q2, rate, y90, ok", [
    (0.91 * Q22, 0.049 * Q22, 0.08, (True, True, True)),      # all within
    (0.89 * Q22, 0.0, 0.08, (False, True, True)),             # q2 10 % short: 11 % off
    (Q22, -0.06 * Q22, 0.08, (True, False, True)),            # draining at 6 % of q
    (Q22, 0.0, 0.079, (True, True, False)),                   # Y90 7.9 dp at dp 0.01
])
def test_flow_criteria_limits(q2, rate, y90, ok):
    """Issue 16's criteria: q2 within 10 % of q, storage below 5 % of q, Y90 >= 8 dp."""
    summary = pd.DataFrame({"quantity": ["q2", "dV12/dt"], "mean": [q2, rate]})
    steps = pd.DataFrame({"step": [3, 4], "Y90 [m]": [y90, 0.1]})
    c = flow_criteria(summary, steps, Q22, 0.01)
    assert (c.q2_ok, c.storage_ok, c.y90_ok) == ok
    assert c.all_ok == all(ok)
    assert c.min_y90_dp == pytest.approx(y90 / 0.01)
