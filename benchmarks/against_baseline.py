"""Speed against a baseline commit, alternated on the same machine in the same minutes.

This host's speed drifts by up to 2x within minutes (README, "Measured figures"), so an
absolute particle-steps/s figure says as much about the minute it was taken in as about the
code. This script checks the baseline commit out in a temporary git worktree, then runs one
benchmark of ``benchmarks/`` alternately from the baseline and from this checkout, ``--rounds``
times, and prints each pair's particle-steps/s, their ratio and the median ratio. Both sides
run with the same interpreter and installed dependencies; ``PYTHONPATH`` points each at its
own tree (a path entry is searched before the editable install's finder), and each tree keeps
its own Numba disk cache (the first baseline run compiles; compile time is not in the
figure).

The default baseline, ``abfb139``, is the main on which issue 13 was measured and filed
(2-D dam break 1.39 M particle-steps/s on 1 thread and 2.6 M on 2, 3-D 0.57 M on 2), so the
issue's targets (3.3 M, 5.5 M, 1.2 M) are ratios of 2.37, 2.12 and 2.11 over it, whatever
the host's speed in the minute of the measurement:

    .venv/bin/python benchmarks/against_baseline.py --rounds 3 -- bench_dambreak2d.py \\
        --tmax 0.03 --threads 1
    .venv/bin/python benchmarks/against_baseline.py --rounds 3 -- bench_dambreak3d.py --threads 2

Run it on a quiet machine (``uptime`` below 0.5 first); the load average is printed with
every run.
"""

from __future__ import annotations

import argparse
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SPEED = re.compile(r"particle-steps\s+([0-9.]+)\s*M/s")


def run_bench(tree: Path, bench: str, args: list[str]) -> tuple[float | None, str]:
    """Run ``benchmarks/BENCH ARGS`` from ``tree``; its M particle-steps/s and its output."""
    env = dict(os.environ, PYTHONPATH=str(tree))
    res = subprocess.run([sys.executable, str(tree / "benchmarks" / bench), *args], cwd=tree,
                         env=env, capture_output=True, text=True)
    out = res.stdout + res.stderr
    m = SPEED.search(out)
    return (float(m.group(1)) if m else None), out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                 usage="%(prog)s [--baseline REV] [--rounds N] -- BENCH [ARGS]")
    ap.add_argument("--baseline", default="abfb139",
                    help="commit to compare with (default: the main issue 13 was filed on)")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("bench", help="a script of benchmarks/, e.g. bench_dambreak2d.py")
    ap.add_argument("args", nargs=argparse.REMAINDER, help="its arguments")
    opts = ap.parse_args(argv)
    if not (ROOT / "benchmarks" / opts.bench).is_file():
        ap.error(f"no benchmark benchmarks/{opts.bench}")
    args = [a for a in opts.args if a != "--"]
    with tempfile.TemporaryDirectory(prefix="stepsph_baseline_") as tmp:
        base = Path(tmp) / "tree"
        res = subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", "-q",
                              str(base), opts.baseline], capture_output=True, text=True)
        if res.returncode != 0:
            print(f"against_baseline: cannot check out {opts.baseline}: "
                  f"{res.stderr.strip()}", file=sys.stderr)
            return 2
        try:
            if not (base / "benchmarks" / opts.bench).is_file():
                print(f"against_baseline: {opts.baseline} has no benchmarks/{opts.bench}",
                      file=sys.stderr)
                return 2
            ratios = []
            for r in range(1, opts.rounds + 1):
                pair = {}
                for side, tree in (("baseline", base), ("this", ROOT)):
                    load = os.getloadavg()[0]
                    speed, out = run_bench(tree, opts.bench, args)
                    if speed is None:
                        print(out[-2000:], file=sys.stderr)
                        print(f"against_baseline: no particle-steps figure from the {side} "
                              "run", file=sys.stderr)
                        return 1
                    pair[side] = speed
                    print(f"{time.strftime('%H:%M:%S')}  load {load:4.2f}  round {r}  "
                          f"{side:8s} {speed:6.3f} M particle-steps/s", flush=True)
                ratios.append(pair["this"] / pair["baseline"])
                print(f"round {r}: this / baseline = {ratios[-1]:.2f}", flush=True)
            print(f"median ratio over {len(ratios)} rounds: {statistics.median(ratios):.2f} "
                  f"(each: {', '.join(f'{x:.2f}' for x in ratios)})")
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force",
                            str(base)], capture_output=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
