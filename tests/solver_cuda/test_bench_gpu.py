"""benchmarks/bench_gpu.py's simulator path (``--simulator``): the benchmark's rows run end to
end on tiny versions of its cases under Numba's CUDA simulator, so the command prepared for a
GPU machine (docs/gpu.md) is known to work up to the speed it measures."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[2] / "benchmarks" / "bench_gpu.py"


@pytest.mark.long  # 51 s on a 2-core machine at load 2.5: run by .ci/run's second step
def test_bench_gpu_simulator_rows_and_front_check(tmp_path):
    env = {**os.environ, "NUMBA_ENABLE_CUDASIM": "1"}
    out = subprocess.run([sys.executable, str(BENCH), "--simulator", "--workdir", str(tmp_path)],
                         capture_output=True, text=True, env=env, timeout=900)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "cuda-simulator" in out.stdout and "within 1 %" in out.stdout
    rows = json.loads((tmp_path / "bench_gpu.json").read_text())
    assert [r["label"] for r in rows] == ["dam break 2-D (sim)", "dam break 3-D (sim)",
                                         "UQ chute (sim)"]
    for r in rows:
        assert "skipped" not in r, r
        assert r["device"] == "cuda-simulator" and r["steps"] > 0
        for key in ("particle_steps_per_s", "wall_s", "compile_s", "device_bytes_per_particle"):
            assert r[key] > 0, (r["label"], key)
    chute = rows[2]
    assert chute["inout"]["zones"][0]["zone"] == 0  # the chute ran with its zones
