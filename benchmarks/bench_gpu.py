"""GPU benchmark of the CUDA backend (``sphrun --gpu``, issue 14): one prepared command.

Rows (each: particle-steps/s, steps, wall of the stepping, compile time, device memory per
particle):

* the 2-D validation dam break (template ``dambreak2d``, DualSPHysics' validation settings as
  in ``benchmarks/bench_dambreak2d.py``: Wendland, Verlet, alpha 0.02, Fourtakas DDT 0.1,
  CFL 0.2) at dp 0.01 (21,001 particles) and scaled to 249,913, 1,027,450 and 4,096,940
  particles (dp 0.00285, 0.0014, 0.0007);
* the 3-D dam break (template ``dambreak3d``) at dp 0.0043 (1,100,843 particles);
* the UQ chute (template ``ucchute``, inlet and outlet zones) at dp 0.005;

then the 2-D dam-break surge front (``solver.diagnostics.front_series``) of a GPU run against
a CPU run of the same case, which must agree within 1 %.

    .venv/bin/pip install -e ".[gpu]"                      # numba-cuda on a GPU machine
    .venv/bin/python benchmarks/bench_gpu.py               # a few minutes on one H100
    .venv/bin/python benchmarks/bench_gpu.py --simulator   # tiny, no GPU: end-to-end check

Without a GPU (and without ``--simulator``) it stops with a message and exit status 2.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

#: (label, template, dp, steps, template settings) of the full benchmark
ROWS = [
    ("dam break 2-D  21k", "dambreak2d", 0.01, 500, []),  # 21,001 particles
    ("dam break 2-D 250k", "dambreak2d", 0.00285, 400, []),  # 249,913
    ("dam break 2-D   1M", "dambreak2d", 0.0014, 200, []),  # 1,027,450
    ("dam break 2-D   4M", "dambreak2d", 0.0007, 60, []),  # 4,096,940
    ("dam break 3-D 1.1M", "dambreak3d", 0.0043, 100, []),  # 1,100,843
    ("UQ chute dp 0.005", "ucchute", 0.005, 500, []),  # 8,815 at the start (2-D, zones)
]
#: the same rows at simulator size (a few hundred particles, a few steps)
SIM_ROWS = [
    ("dam break 2-D (sim)", "dambreak2d", 0.1, 3, []),
    ("dam break 3-D (sim)", "dambreak3d", 0.15, 2, []),
    ("UQ chute (sim)", "ucchute", 0.03, 2, []),
]
#: front check: dp, TimeMax, TimeOut (full; simulator)
FRONT = (0.01, 0.4, 0.02)
SIM_FRONT = (0.1, 0.01, 0.002)


def _run(out: Path, device: str, tmax: float, tout: float, steps: int | None) -> dict:
    from solver.run import run_case

    return run_case(out, overrides={"time_max": tmax, "time_out": tout}, progress=None,
                    stream=None, max_steps=steps, device=device)


def speed_row(label: str, template: str, dp: float, steps: int, sets: list[str],
              work: Path) -> dict:
    """One benchmark row on the GPU (or the reason it is skipped)."""
    from solver_bench import prepare

    from solver.cuda_stepper import GpuError

    t0 = time.perf_counter()
    out = prepare(template, dp, work / f"{template}_{dp:g}", sets)
    t_gen = time.perf_counter() - t0
    try:
        s = _run(out, "gpu", 1e9, 1e9, steps)
    except GpuError as exc:
        print(f"{label:20s}  skipped: {exc}", flush=True)
        return {"label": label, "skipped": str(exc)}
    print(f"{label:20s}  {s['particles']:>10,d}  {s['particle_steps_per_s']:>12.4g}  "
          f"{s['steps']:>6d}  {s['wall_s']:>8.2f}  {s['compile_s']:>8.2f}  "
          f"{s['device_bytes_per_particle']:>7.0f}   (gencase {t_gen:.1f} s)", flush=True)
    return {"label": label, "dp": dp, **s}


def front_check(dp: float, tmax: float, tout: float, work: Path) -> bool:
    """GPU and CPU surge fronts of the 2-D dam break at every output; True within 1 %."""
    import numpy as np
    from solver_bench import prepare

    from solver.diagnostics import front_series

    src = prepare("dambreak2d", dp, work / f"front_{dp:g}", [])
    fronts = {}
    for device in ("gpu", "cpu"):
        out = work / f"front_{device}"
        out.mkdir(exist_ok=True)
        for p in src.iterdir():
            if p.is_file():
                (out / p.name).write_bytes(p.read_bytes())
        s = _run(out, device, tmax, tout, None)
        fronts[device] = front_series(out / "data")
        print(f"front run on {s['device']}: {s['steps']} steps to t = {s['time_simulated']:.4f}"
              f" s in {s['wall_s']:.1f} s", flush=True)
    (tg, xg), (tc, xc) = fronts["gpu"], fronts["cpu"]
    n = min(len(tg), len(tc))
    rel = np.abs(xg[:n] / xc[:n] - 1.0)
    for t, a, b, r in zip(tg[:n], xg[:n], xc[:n], rel, strict=True):
        print(f"front t={t:.4f}  gpu {a:.4f} m  cpu {b:.4f} m  ({r * 100:.3f} %)")
    ok = bool(np.all(rel <= 0.01))
    print(f"surge front GPU vs CPU: max {rel.max() * 100:.3f} % -> "
          f"{'within' if ok else 'NOT within'} 1 %")
    return ok


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--simulator", action="store_true",
                   help="tiny cases under Numba's CUDA simulator (no GPU needed; no speed)")
    p.add_argument("--workdir", default=None)
    p.add_argument("--no-front", action="store_true", help="skip the GPU-CPU front check")
    args = p.parse_args(argv)
    if args.simulator:
        os.environ["NUMBA_ENABLE_CUDASIM"] = "1"  # before numba is imported
    from numba import cuda

    if not cuda.is_available():
        print("bench_gpu: no CUDA GPU found (numba.cuda.is_available() is False): install "
              "the GPU extra (pip install \".[gpu]\") on a machine with an NVIDIA driver, or "
              "run with --simulator for the tiny end-to-end check", file=sys.stderr)
        return 2
    from solver.cuda_stepper import device_name

    work = Path(args.workdir or tempfile.mkdtemp(prefix="stepsph_gpu_"))
    work.mkdir(parents=True, exist_ok=True)
    print(f"device          {device_name()}"
          + ("  (simulator: no speed is measured)" if args.simulator else ""))
    print(f"{'case':20s}  {'particles':>10s}  {'p-steps/s':>12s}  {'steps':>6s}  "
          f"{'wall s':>8s}  {'compile':>8s}  {'B/part':>7s}")
    rows = [speed_row(*row, work) for row in (SIM_ROWS if args.simulator else ROWS)]
    ok = True
    if not args.no_front:
        ok = front_check(*(SIM_FRONT if args.simulator else FRONT), work)
    (work / "bench_gpu.json").write_text(json.dumps(rows, indent=2, default=str) + "\n")
    print(f"results in      {work / 'bench_gpu.json'}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
