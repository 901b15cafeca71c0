"""Shared driver of the solver benchmarks: render a template, gencase it, run sphrun's loop.

Prints particle-steps per second, steps, wall time (stepping only), compile time and peak
memory per particle, and writes them as JSON next to the run.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

BIN = Path(sys.executable).parent


def _baseline_rss(load_kernel: bool = False) -> int:
    """Peak RSS of a fresh process that imports the solver (bytes).

    With ``load_kernel`` the process also runs one small solver kernel (from Numba's disk
    cache, once a run has filled it): Numba's first call, whatever the kernel, imports its
    typing and lowering registries (about 220 modules) and starts LLVM's JIT, and that is
    most of the memory a run holds before its first particle.
    """
    code = "import resource, solver.run, solver.assemble"
    if load_kernel:
        code += ("; import numpy as np; from solver.integrators import scan_flags; "
                 "scan_flags(4, np.zeros(4, dtype=np.uint8))")
    code += "; print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024)"
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    return int(res.stdout.strip().splitlines()[-1])


BASELINE_RSS = 0
RUNTIME_RSS = 0


def file_backed_rss() -> tuple[int, int]:
    """``(all, libllvmlite's)`` resident file-backed pages of this process (bytes).

    Mapped library code and data: shared with every process that maps the same files, and
    clean, so the kernel can drop them under memory pressure; LLVM (libllvmlite, which Numba
    loads on import) is most of it. A process maps more of them as it goes and, unless memory
    runs short, never fewer, so the peak RSS less those resident before a run bounds the
    run's private memory at its largest from above.
    """
    total = 0
    llvm = 0
    path = "[anon]"
    with open("/proc/self/smaps") as fh:
        for line in fh:
            head = line.split(maxsplit=6)
            if "-" in head[0] and len(head) >= 5 and ":" in head[3]:  # a mapping's header
                path = head[5].strip() if len(head) > 5 else "[anon]"
            elif head[0] == "Rss:" and path.startswith("/"):
                kib = int(head[1]) * 1024
                total += kib
                if "libllvmlite" in path:
                    llvm += kib
    return total, llvm


def prepare(template: str, dp: float, workdir: Path, extra: list[str]) -> Path:
    """Render ``template`` at ``dp`` and build it with gencase; return the gencase folder."""
    out = workdir / "out"
    if (out / "run.json").exists() or any(out.glob("*.particles.npz")):
        return out
    sets = ["--set", f"dp={dp}"]
    for kv in extra:
        sets += ["--set", kv]
    subprocess.run([str(BIN / "stepsph"), "render", template, "-o", str(workdir / "def"), *sets],
                   check=True)
    (xml,) = (workdir / "def").glob("*_Def.xml")
    subprocess.run([str(BIN / "gencase"), str(xml), str(out)], check=True)
    return out


def main(template: str, default_dp: float, default_tmax: float, argv=None,
         after=None) -> dict:
    p = argparse.ArgumentParser(description=f"stepsph solver benchmark: {template}")
    p.add_argument("--dp", type=float, default=default_dp)
    p.add_argument("--tmax", type=float, default=default_tmax, help="simulated time [s]")
    p.add_argument("--tout", type=float, default=None, help="output interval [s]")
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--set", action="append", default=[], help="template parameter k=v")
    p.add_argument("--workdir", default=None)
    p.add_argument("--profile", type=int, default=30, metavar="STEPS",
                   help="then time the step's stages over STEPS steps (0: skip)")
    args = p.parse_args(argv)
    os.environ.setdefault("NUMBA_NUM_THREADS", str(max(args.threads, 1)))
    from solver.run import run_case

    global BASELINE_RSS, RUNTIME_RSS
    BASELINE_RSS = _baseline_rss()
    RUNTIME_RSS = _baseline_rss(load_kernel=True)

    workdir = Path(args.workdir or tempfile.mkdtemp(prefix=f"stepsph_{template}_"))
    workdir.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    out = prepare(template, args.dp, workdir, args.set)
    t_gen = time.perf_counter() - t0
    tout = args.tout or args.tmax
    file_before, llvm_before = file_backed_rss()
    s = run_case(out, overrides={"time_max": args.tmax, "time_out": tout},
                 threads=args.threads, progress=sys.stderr, stream=None, overwrite=True)
    print(f"case            {template} dp={args.dp} ({s['particles']:,} particles, "
          f"features {s['features']})")
    print(f"threads         {s['threads']}")
    print(f"simulated       {s['time_simulated']:.4f} s in {s['steps']:,} steps")
    print(f"wall (stepping) {s['wall_s']:.2f} s")
    print(f"compile/load    {s['compile_s']:.2f} s   (gencase {t_gen:.2f} s)")
    print(f"particle-steps  {s['particle_steps_per_s'] / 1e6:.3f} M/s")
    print(f"peak RSS        {s['peak_rss_bytes'] / 2**20:.0f} MiB = "
          f"{s['peak_rss_bytes_per_particle']:.0f} B/particle "
          f"(state arrays {s['state_bytes_per_particle']:.0f} B/particle; above the "
          f"{BASELINE_RSS / 2**20:.0f} MiB of a process that has only imported the solver: "
          f"{max(s['peak_rss_bytes'] - BASELINE_RSS, 0) / s['particles']:.0f} B/particle)")
    print(f"  above runtime {max(s['peak_rss_bytes'] - RUNTIME_RSS, 0) / s['particles']:.0f} "
          f"B/particle (the peak less the {RUNTIME_RSS / 2**20:.0f} MiB of a process that has "
          f"imported the solver and run one cached kernel: Numba's registries and LLVM's JIT)")
    private = max(s["peak_rss_bytes"] - file_before, 0)
    print(f"  private       at most {private / 2**20:.0f} MiB = "
          f"{private / s['particles']:.0f} B/particle (the peak less the "
          f"{file_before / 2**20:.0f} MiB of shared library pages resident before the run, "
          f"libllvmlite {llvm_before / 2**20:.0f} MiB of them)")
    if args.profile > 0:
        from stage_profile import report

        report(out, args.profile)
    if after is not None:
        after(out, s)
    print(f"outputs in      {out}")
    (workdir / "bench.json").write_text(json.dumps(s, indent=2))
    return s
