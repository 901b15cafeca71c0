"""Issue 4 acceptance: a broad-crested weir fed by an inlet passes critical flow over its crest.

Over a broad-crested weir the flow becomes critical near the downstream end of the crest:
depth dc = (q^2/g)^(1/3) (validation-data.md 3.1; Henderson 1966, Open channel flow, 2.3),
falling further to about 0.7 dc at the brink itself (Rouse 1936), so the depth is taken one
dc upstream of the crest end. The case is ``steppedspillway`` with N = 1 (one drop of 0.5 m
below the crest) at dp 0.02 (dc = 5.6 dp), single phase. About 3 min on one thread, hence slow.
"""

import subprocess
import sys

import numpy as np
import pytest

Q = 0.1188
G = 9.81
DC = (Q * Q / G) ** (1.0 / 3.0)
DP = 0.02
X_CREST_START, X_CREST_END, Z_CREST = 0.8, 1.4, 0.5  # template geometry (weir_length 0.6)


def _depth_at(snap, x0):
    sel = (snap.ptype == 1) & (np.abs(snap.pos[:, 0] - x0) < 1.5 * DP) \
        & (snap.pos[:, 2] > Z_CREST)
    return float(snap.pos[sel, 2].max() + 0.5 * DP - Z_CREST)


@pytest.mark.slow
def test_crest_end_depth_is_critical(tmp_path):
    from solver.run import run_case
    from solver.snapshot import list_snapshots, read_snapshot

    render = [sys.executable, "-m", "templates.cli", "render", "steppedspillway", "-o",
              str(tmp_path / "def")]
    for s in ("N=1", f"dp={DP}", "chute_height=0.5", "two_phase=false", f"q={Q}"):
        render += ["--set", s]
    subprocess.run(render, check=True, capture_output=True)
    (xml,) = (tmp_path / "def").glob("*_Def.xml")
    out = tmp_path / "out"
    subprocess.run([sys.executable, "-m", "xmlcase.cli", str(xml), str(out)], check=True,
                   capture_output=True)
    summary = run_case(out, overrides={"time_max": 4.0, "time_out": 0.1}, progress=None,
                       stream=None)
    assert summary["status"] == "finished"
    snaps = [read_snapshot(p) for p in list_snapshots(out / "data")]
    late = [s for s in snaps if s.time >= 3.0 - 1e-9]
    depth = np.mean([_depth_at(s, X_CREST_END - DC) for s in late])
    assert abs(depth / DC - 1) < 0.05, depth / DC  # the README's claim: within 5 % of dc
    # subcritical on the upstream part of the crest, supercritical at the brink
    assert np.mean([_depth_at(s, X_CREST_START + 0.1) for s in late]) > DC
    assert np.mean([_depth_at(s, X_CREST_END - 0.5 * DP) for s in late]) < DC
