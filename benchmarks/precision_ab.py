"""Float32 against float64 in one process: whole steps of both, alternated round by round.

This host's speed drifts by up to 2x within minutes (README, "Measured figures"), which is more
than float32 gains, so two benchmark runs one after the other do not tell the two apart. This
script builds the same case twice in one process, once with ``Precision`` 64 and once with 32,
steps both past their start, then times ``--steps`` steps of each in turn for ``--rounds``
rounds and prints the ms per step of each round, the ratios float64 / float32 (above 1:
float32 faster), their median and the rounds float32 was ahead in.

    python benchmarks/precision_ab.py --threads 2                # 2-D dam break, dp 0.01
    python benchmarks/precision_ab.py --threads 1 --dp 0.0014    # 1 M particles

Run it on a quiet machine (``uptime`` below 0.5 first).
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from solver_bench import prepare  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--template", default="dambreak2d")
    ap.add_argument("--dp", type=float, default=0.01)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--rounds", type=int, default=10)
    ap.add_argument("--steps", type=int, default=40, help="steps of each precision a round")
    ap.add_argument("--warmup", type=int, default=100, help="steps before the first round")
    ap.add_argument("--workdir", default=None)
    args = ap.parse_args()
    os.environ.setdefault("NUMBA_NUM_THREADS", str(args.threads))
    import numba

    from solver.assemble import make_stepper
    from solver.config import config_from_case
    from solver.run import find_case
    from solver.state import make_state
    from xmlcase.case import load_case
    from xmlcase.particleset import read_particleset

    numba.set_num_threads(args.threads)
    workdir = Path(args.workdir or tempfile.mkdtemp(prefix=f"stepsph_{args.template}_"))
    out = prepare(args.template, args.dp, workdir, [])
    xml, pset = find_case(out)
    ps = read_particleset(pset)
    base = config_from_case(load_case(xml), ps.pos)
    runs = {}
    for bits in (64, 32):
        cfg = dataclasses.replace(base, features=dataclasses.replace(base.features,
                                                                     precision=bits))
        st = make_state(cfg, ps.pos, ps.vel, ps.rho, ps.mass, ps.ptype, ps.mk, ps.idp,
                        phase=ps.phase)
        stepper = make_stepper(st)
        for _ in range(args.warmup):  # compiles (or loads) the kernels, leaves the start
            stepper.step(st)
        runs[bits] = (st, stepper)
    print(f"case {args.template} dp={args.dp} ({ps.pos.shape[0]:,} particles), "
          f"{args.threads} thread(s), {args.steps} steps of each a round")
    ms = {64: [], 32: []}
    for r in range(args.rounds):
        for bits, (st, stepper) in runs.items():
            t0 = time.perf_counter()
            for _ in range(args.steps):
                stepper.step(st)
            ms[bits].append((time.perf_counter() - t0) / args.steps * 1e3)
        print(f"round {r + 1}: float64 {ms[64][-1]:.3f} ms/step, float32 {ms[32][-1]:.3f}: "
              f"float64 / float32 = {ms[64][-1] / ms[32][-1]:.3f}")
    ratios = [a / b for a, b in zip(ms[64], ms[32], strict=True)]
    ahead = sum(x > 1.0 for x in ratios)
    print(f"median float64 / float32 over {args.rounds} rounds: {statistics.median(ratios):.3f}"
          f" (float32 ahead in {ahead} of {args.rounds}); median ms/step float64 "
          f"{statistics.median(ms[64]):.3f}, float32 {statistics.median(ms[32]):.3f}")


if __name__ == "__main__":
    main()
