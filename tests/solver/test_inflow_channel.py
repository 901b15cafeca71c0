"""Issue 4 acceptance, CI size: a 2-D channel fed by an inlet reaches the imposed discharge.

Continuity: in steady flow the unit discharge through every section equals the imposed
q = v depth of the inlet, and the number of fluid particles stays constant. The channel
template's default outlet imposes the hydrostatic density of the channel depth (the
flow is subcritical, so its depth is set downstream; Chow 1959, Open-channel hydraulics,
ch. 9); see ``benchmarks/bench_channel.py`` for the 20 flow-through run.
"""

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
from bench_channel import prepare, series  # noqa: E402

Q = 0.05
DEPTH = 0.1
LENGTH = 0.5


@pytest.mark.long  # 63 s on a 2-core machine at load 2.5: run by .ci/run's second step
def test_channel_reaches_the_imposed_discharge(tmp_path):
    from solver.run import run_case

    out = prepare(tmp_path, dp=0.01, length=LENGTH, depth=DEPTH, q=Q)
    period = LENGTH / (Q / DEPTH)  # 1 s flow-through
    summary = run_case(out, overrides={"time_max": 8 * period, "time_out": period / 4},
                       progress=None, stream=None)
    assert summary["status"] == "finished"
    t, qs, nf, _ = series(out, 0.5 * LENGTH, 0.25 * LENGTH)
    steady = t >= 5 * period - 1e-9  # the start-up surge has passed by about 4 T
    assert steady.sum() >= 8
    q_mean = qs[steady].mean()
    assert abs(q_mean / Q - 1) < 0.02, (q_mean, qs[steady])
    n_mean = nf[steady].mean()
    assert np.all(np.abs(nf[steady] / n_mean - 1) < 0.03), nf[steady]
    # the inlet delivered q the whole time: entered particles x area per particle
    zones = summary["inout"]["zones"]
    delivered = zones[0]["entered"] * 0.01 ** 2 / summary["time_simulated"]
    assert abs(delivered / Q - 1) < 0.01
