"""Whether a grid resolves N: n_effect, optimum_spread and the eta_sem column (postproc.optimum).

The inputs are constructed so the right answer is known: a parabola eta(N) with its vertex
inside the range, sampled with standard errors far below or far above its curvature.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from postproc.optimum import analyse_optimum, check_table, n_effect, optimum_spread

N = np.array([5.0, 8.0, 12.0, 16.0])


def parabola(n, vertex=10.0, top=90.0, c=0.05):
    return top - c * (np.asarray(n) - vertex) ** 2


def test_n_effect_resolved_and_not():
    eta = parabola(N)  # 87.55, 89.8, 89.8, 88.2
    small = n_effect(N, eta, np.full(4, 0.05))
    assert small["N_effect"] == pytest.approx(eta.max() - eta.min())
    assert small["optimum_resolved"]
    assert small["effect_over_se"] == pytest.approx((eta.max() - eta.min()) / math.hypot(.05, .05))
    large = n_effect(N, eta, np.full(4, 1.0))
    assert not large["optimum_resolved"]
    # a maximum at an end is never an interior optimum, however small the errors
    mono = n_effect(N, 80.0 + N, np.full(4, 1e-3))
    assert not mono["optimum_resolved"] and mono["effect_over_se"] > 100
    missing = n_effect(N, eta, np.array([0.1, np.nan, 0.1, 0.1]))
    assert math.isnan(missing["effect_over_se"]) and not missing["optimum_resolved"]


def test_optimum_spread_narrow_with_small_errors_wide_with_large():
    n = np.array([4.0, 7.0, 10.0, 13.0, 16.0])
    eta = parabola(n)
    lo, hi = optimum_spread(n, eta, np.full(5, 0.01))
    assert lo < 10.0 < hi and hi - lo < 1.5
    lo2, hi2 = optimum_spread(n, eta, np.full(5, 3.0))
    assert hi2 - lo2 > 8.0  # the data no longer locate the optimum
    assert optimum_spread(n, eta, np.full(5, 0.01)) == (lo, hi)  # fixed seed: reproducible
    assert all(math.isnan(v) for v in optimum_spread(n, eta, np.full(5, np.nan)))


def test_table_with_and_without_sem():
    rows = []
    for q, a in [(0.1, 20.0), (0.2, 40.0)]:
        for n in N:
            rows.append({"q": q, "alpha": a, "N": n, "eta": float(parabola(n)), "eta_sem": 0.05})
    tab = pd.DataFrame(rows)
    res = analyse_optimum(tab)
    assert res.summary.n_resolved == 2
    assert res.combos["optimum_resolved"].all()
    assert any("standard errors" in note for note in res.summary.notes)
    res2 = analyse_optimum(tab.drop(columns="eta_sem"))
    assert res2.summary.n_resolved is None
    assert res2.combos["N_opt"].tolist() == pytest.approx(res.combos["N_opt"].tolist())


def test_repeated_points_combine_their_errors():
    tab = pd.DataFrame({"q": [0.1] * 4, "alpha": [20.0] * 4, "N": [5, 8, 8, 12],
                        "eta": [80.0, 82.0, 84.0, 81.0], "eta_sem": [0.3, 0.4, 0.2, 0.3]})
    clean, notes = check_table(tab)
    row = clean[clean["N"] == 8].iloc[0]
    assert row["eta"] == pytest.approx(83.0)
    assert row["eta_sem"] == pytest.approx(math.sqrt((0.16 + 0.04) / 2 / 2))
    assert any("averaged" in n for n in notes)
