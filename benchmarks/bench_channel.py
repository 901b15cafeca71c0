"""2-D channel with an inlet imposing q and an outlet: steady discharge over many flow-throughs.

Issue 4 acceptance (long version; ``tests/solver/test_inflow_channel.py`` is the CI-sized one):
the ``channel`` template (inlet: q over the depth, hydrostatic density; outlet at the end),
run for ``--flowthroughs`` flow-through times ``T = length / (q / depth)``. Prints the
unit discharge through the mid-channel section (slab average, ``solver.inflow.slab_discharge``)
and the fluid particle count per output, their means and spreads over the second half of the
run against the imposed q, the per-zone balance, particle-steps/s, compile time and memory.

    .venv/bin/python benchmarks/bench_channel.py                         # dp 0.01, 20 T
    .venv/bin/python benchmarks/bench_channel.py --flowthroughs 3 --dp 0.02
    .venv/bin/python benchmarks/bench_channel.py --extrapolated-outlet
    .venv/bin/python benchmarks/bench_channel.py --two-phase --dp 0.02 --length 0.4

``--two-phase`` runs the template's air-water variant (issue 8: a lid at twice the depth, air
in the voids, an air inlet above the water inlet and an air outlet above the water outlet) and
also prints the water and air particle counts.

The template's default outlet imposes the hydrostatic density of the channel depth
(``imposerhop`` mode 1, fixed ``zsurf`` = depth; ``outlet=hydrostatic``) rather than an
extrapolated density and computed zsurf (``outlet=extrapolated``): the flow is subcritical
(Froude 0.5 at the defaults), so its depth is set by the downstream end (Chow 1959,
*Open-channel hydraulics*, ch. 9), and with an extrapolated density nothing sets it (measured:
the channel keeps filling).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

BIN = Path(sys.executable).parent


def prepare(folder: Path, dp: float, length: float, depth: float, q: float,
            extrapolated_outlet: bool = False, two_phase: bool = False) -> Path:
    """Render and gencase the channel; return the gencase output folder."""
    render = [str(BIN / "stepsph"), "render", "channel", "-o", str(folder / "def")]
    outlet = "extrapolated" if extrapolated_outlet else "hydrostatic"
    for key, value in (("dp", dp), ("length", length), ("depth", depth), ("q", q),
                       ("outlet", outlet), ("two_phase", str(two_phase).lower())):
        render += ["--set", f"{key}={value}"]
    subprocess.run(render, check=True, capture_output=True)
    (xml,) = (folder / "def").glob("*_Def.xml")
    out = folder / "out"
    subprocess.run([str(BIN / "gencase"), str(xml), str(out)], check=True, capture_output=True)
    return out


def series(out: Path, x0: float, half_width: float
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Times, mid-section unit discharge (water), water and air particle counts of every
    snapshot (air 0 in a single-phase run)."""
    from solver.inflow import slab_discharge
    from solver.snapshot import list_snapshots, read_snapshot

    t, qs, nf, na = [], [], [], []
    for path in list_snapshots(out / "data"):
        s = read_snapshot(path)
        t.append(s.time)
        qs.append(slab_discharge(s, x0, half_width)[0])
        fluid = s.ptype == 1
        air = fluid & (s.phase == 1) if s.phase is not None else np.zeros_like(fluid)
        nf.append(int(np.count_nonzero(fluid & ~air)))
        na.append(int(np.count_nonzero(air)))
    return np.array(t), np.array(qs), np.array(nf), np.array(na)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--dp", type=float, default=0.01)
    p.add_argument("--length", type=float, default=1.0)
    p.add_argument("--depth", type=float, default=0.1)
    p.add_argument("--q", type=float, default=0.05)
    p.add_argument("--flowthroughs", type=float, default=20.0)
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--extrapolated-outlet", action="store_true",
                   help="outlet with extrapolated density and computed zsurf "
                        "(template outlet=extrapolated)")
    p.add_argument("--two-phase", action="store_true",
                   help="the air-water variant (template two_phase=true)")
    p.add_argument("--keep", type=Path, default=None, help="run in this folder and keep it")
    args = p.parse_args()
    period = args.length / (args.q / args.depth)
    tmax = args.flowthroughs * period
    with tempfile.TemporaryDirectory() as tmp:
        folder = args.keep or Path(tmp)
        out = prepare(folder, args.dp, args.length, args.depth, args.q, args.extrapolated_outlet,
                      args.two_phase)
        t0 = time.perf_counter()
        cmd = [str(BIN / "sphrun"), str(out), "--tmax", repr(tmax), "--tout",
               repr(period / 4), "--threads", str(args.threads), "--overwrite"]
        rc = subprocess.run(cmd).returncode
        wall = time.perf_counter() - t0
        summary = json.loads((out / "run.json").read_text())
        t, qs, nf, na = series(out, 0.5 * args.length, 0.25 * args.length)
    half = t >= 0.5 * t[-1]
    q_mean = float(qs[half].mean())
    n_mean = float(nf[half].mean())
    for ti, qi, ni, ai in zip(t, qs, nf, na, strict=True):
        print(f"t={ti:8.3f} s  q_mid={qi:.5f} m^2/s  water={ni}" + (f"  air={ai}" * args.two_phase))
    print(f"status {summary['status']} (exit {rc}) {summary.get('message', '')}")
    print(f"flow-through T = {period:.3g} s, ran {t[-1] / period:.2f} T, {summary['steps']} steps")
    print(f"second half: q_mid mean {q_mean:.5f} m^2/s = {(q_mean / args.q - 1) * 100:+.2f} % of "
          f"imposed {args.q:g}; water particles {n_mean:.0f}, range "
          f"{(nf[half].min() / n_mean - 1) * 100:+.2f} % .. "
          f"{(nf[half].max() / n_mean - 1) * 100:+.2f} %")
    if args.two_phase:
        print(f"air particles: {na[0]} at the start, {na[half].mean():.0f} on average over the "
              f"second half (range {na[half].min()} .. {na[half].max()})")
    print(f"zones: {json.dumps(summary.get('inout', {}))}")
    print(f"excluded {summary['particles_out']}; {summary['particle_steps_per_s'] / 1e6:.3f} M "
          f"particle-steps/s on {summary['threads']} thread(s); compile/cache "
          f"{summary['compile_s']:.2f} s; peak RSS "
          f"{summary['peak_rss_bytes_per_particle']:.0f} B/particle; wall {wall:.1f} s")
    return rc


if __name__ == "__main__":
    sys.exit(main())
