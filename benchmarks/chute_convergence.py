"""What accuracy costs for the main job: the UQ chute Q22 against resolution (issue 16).

Runs ``stepsph demo`` (render ``ucchute``, gencase, sphrun, measuretool -spillway, report; the
demo's defaults: step cavities prefilled, coefsound 10, averaging window from
``--window-start`` to the end) for each row of :func:`rows` and appends one line per run to
``--csv`` (a row already there is skipped, so an interrupted study resumes where it stopped):

* single phase at dp 0.03, 0.02, 0.014, 0.01, 0.007, 0.005 m;
* single phase with the artificial viscosity's kinematic viscosity nu = alpha h c0 / 8 held at
  its dp 0.01 value (alpha = 0.02 x 0.01 / dp) at dp 0.014 and 0.007 (``single_fixed_nu``):
  whether the thinning with refinement is the numerical viscosity falling with h;
* two-phase (``--set two_phase=true``: the air with its own sound speed, 343 m/s, ten times
  the water's c0 here, so about ten times the steps) at dp 0.03, 0.02 and 0.014, the finest
  that fit a 2-core machine's session, beside the single-phase rows at the same dp.

Per row: Y90/dc and V90/Vc on steps 3-8 (each step's window mean of the snapshots' values,
then their mean over the six steps; ``y90p_dc``, ``v90p_vc``, ``min_y90p_dp``: the same of the
time-mean profile, the measured definition, for rows made since it is in the report), q1/q
and q2/q (window means; ``q2p_q`` the discharge counted by particle through section 2-2), the
storage rate (dV12/dt)/q, eta (window mean) and its standard error (batch means), the
smallest Y90/dp, the splash (the share of the clear-water depth int (1 - C) dy of the
time-mean profile that lies above the snapshots' mean Y90, mean over steps 3-8), particles at
start and end, steps, wall and CPU seconds (all stages), threads and the load.

    python benchmarks/chute_convergence.py --csv docs/chute-convergence.csv [--only 0.02,0.01]
    python benchmarks/chute_convergence.py --csv docs/chute-convergence.csv --report \\
        --png docs/chute-convergence.png

``--report`` prints the Markdown table of docs/accuracy-cost.md and, where the three finest
single-phase rows of a quantity change monotonically, its observed order of convergence
p = ln((f3 - f2)/(f2 - f1)) / ln(r) (r the dp ratio; Roache 1998, the grid-convergence
index's order estimate, valid for a constant ratio).
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

BIN = Path(sys.executable).parent
Q22 = 0.058  # m^2/s (method.md section 2)
STEPS = (3, 4, 5, 6, 7, 8)
TMAX = 5.0
WINDOW_START = 3.0
VISCO = 0.02  # the templates' artificial viscosity alpha
NU_DP = 0.01  # dp whose alpha h c0 the single_fixed_nu rows keep

FIELDS = ["label", "dp", "two_phase", "visco", "tmax", "window", "particles", "particles_end",
          "steps",
          "wall_s", "sphrun_wall_s", "sphrun_cpu_s", "cpu_s", "threads", "y90_dc", "v90_vc",
          "q1_q", "q2_q", "storage_q", "eta", "eta_sem", "min_y90_dp", "splash", "load_before",
          "load_after", "date", "y90p_dc", "v90p_vc", "min_y90p_dp", "q2p_q"]


def rows() -> list[dict]:
    """The study's runs, cheapest first."""
    out = [dict(label="single", dp=dp, two_phase=False)
           for dp in (0.03, 0.02, 0.014, 0.01, 0.007, 0.005)]
    out += [dict(label="two_phase", dp=dp, two_phase=True) for dp in (0.03, 0.02, 0.014)]
    # the artificial viscosity acts as a kinematic viscosity nu = alpha h c0 / 8 (2-D), which
    # falls with h at a fixed alpha: these rows hold nu at its dp 0.01 value instead
    out += [dict(label="single_fixed_nu", dp=dp, two_phase=False,
                 visco=round(VISCO * NU_DP / dp, 6)) for dp in (0.014, 0.007)]
    return sorted(out, key=lambda r: (-r["dp"], r["two_phase"]))


def key(r: dict) -> tuple[str, str]:
    return (r["label"], f"{float(r['dp']):g}")


def run_one(r: dict, workdir: Path, threads: int) -> dict:
    """One demo run; the figures of its report and run.json."""
    load0 = os.getloadavg()[0]
    out = workdir / "demo"
    cmd = [str(BIN / "stepsph"), "demo", "-o", str(out), "--dp", f"{r['dp']:g}", "--tmax",
           f"{TMAX:g}", "--threads", str(threads), "--window-start", f"{WINDOW_START:g}"]
    if r["two_phase"]:
        cmd += ["--set", "two_phase=true"]
    if r.get("visco") is not None:
        cmd += ["--set", f"visco={r['visco']:g}"]
    t0 = time.perf_counter()
    c0 = os.times()
    subprocess.run(cmd, check=True, stdout=sys.stderr)
    c1 = os.times()
    wall = time.perf_counter() - t0
    cpu = c1.children_user + c1.children_system - c0.children_user - c0.children_system
    return row_from_demo(out, r, wall, cpu, threads, load0)


def row_from_demo(out: Path, r: dict, wall: float, cpu: float, threads: int,
                  load0: float) -> dict:
    """The row of a finished demo folder ``out`` (its report, run.json and tables)."""
    import numpy as np
    import pandas as pd

    run = json.loads((out / "out" / "run.json").read_text(encoding="utf-8"))
    rep = out / "report"
    steps = pd.read_csv(rep / "steps.csv", sep=";")
    # y90_dc, v90_vc, min_y90_dp and the splash: the snapshots' mean Y90 and V90, as in every
    # row of docs/chute-convergence.csv; y90p_dc, v90p_vc, min_y90p_dp: those of the time-mean
    # profile (the measured definition, the report's Y90 since 2026-12-21), where the report
    # has both
    both = "Y90 snapshots [m]" in steps
    y90s = steps["Y90 snapshots [m]" if both else "Y90 [m]"]
    summ = pd.read_csv(next(rep.glob("*_SpillwaySummary.csv")), sep=";").set_index("quantity")
    prof = pd.read_csv(next(rep.glob("*_SpillwayProfiles.csv")), sep=";")
    t_start = float(summ["t_start [s]"].iloc[0])
    t_end = float(summ["t_end [s]"].iloc[0])
    win = prof[(prof["Time [s]"] >= t_start - 1e-9) & (prof["Time [s]"] <= t_end + 1e-9)]
    splash = []
    for s, y90 in zip(steps["step"], y90s, strict=True):
        p = win[win["step"] == s - 1].groupby("y [m]")["C [-]"].mean()
        y, water = p.index.to_numpy(), 1.0 - p.to_numpy().clip(0.0, 1.0)
        total = float(np.trapezoid(water, y))
        above = float(np.trapezoid(np.where(y >= y90, water, 0.0), y))
        splash.append(above / total if total > 0 else math.nan)

    def mean(name: str) -> float:
        return float(summ.loc[name, "mean"]) if name in summ.index else math.nan

    row = {"label": r["label"], "dp": r["dp"], "two_phase": r["two_phase"],
           "visco": r.get("visco", VISCO), "tmax": TMAX,
           "window": f"{t_start:.3g}-{t_end:.3g}", "particles": run.get("particles"),
           "particles_end": run.get("particles_end"), "steps": run.get("steps"),
           "wall_s": round(wall, 1), "sphrun_wall_s": round(run.get("wall_s", math.nan), 1),
           "sphrun_cpu_s": round(run.get("cpu_s", math.nan), 1), "cpu_s": round(cpu, 1),
           "threads": threads,
           "y90_dc": float(steps["Y90/dc snapshots" if both else "Y90/dc"].mean()),
           "v90_vc": float(steps["V90/Vc snapshots" if both else "V90/Vc"].mean()),
           "q1_q": mean("q1") / Q22, "q2_q": mean("q2") / Q22,
           "storage_q": mean("dV12/dt") / Q22, "eta": mean("eta"),
           "eta_sem": (float(summ.loc["eta", "sem"]) if "sem" in summ.columns
                       and "eta" in summ.index else math.nan),
           "min_y90_dp": float(y90s.min()) / r["dp"],
           "y90p_dc": float(steps["Y90/dc"].mean()) if both else math.nan,
           "v90p_vc": float(steps["V90/Vc"].mean()) if both else math.nan,
           "min_y90p_dp": float(steps["Y90 [m]"].min()) / r["dp"] if both else math.nan,
           "q2p_q": mean("q2p") / Q22,
           "splash": float(np.mean(splash)),
           "load_before": round(load0, 2), "load_after": round(os.getloadavg()[0], 2),
           "date": time.strftime("%Y-%m-%d")}
    return row


def read_rows(path: Path) -> list[dict]:
    if not path.is_file():
        return []
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def study(csv_path: Path, only: set[float] | None, threads: int, two_phase: bool | None,
          label: str | None = None) -> None:
    done = {key(r) for r in read_rows(csv_path)}
    for r in rows():
        if label and r["label"] != label:
            continue
        if only and not any(abs(r["dp"] - d) < 1e-12 for d in only):
            continue
        if two_phase is not None and r["two_phase"] != two_phase:
            continue
        if key(r) in done:
            continue
        print(f"== {r['label']} dp={r['dp']:g}", flush=True)
        with tempfile.TemporaryDirectory(prefix="stepsph_chute_") as tmp:
            row = run_one(r, Path(tmp), threads)
        append_row(csv_path, row)
        print("   " + ", ".join(f"{k}={row[k]}" for k in FIELDS), flush=True)


def append_row(csv_path: Path, row: dict) -> None:
    old = read_rows(csv_path)
    if old and list(old[0]) != FIELDS:
        # a CSV from before columns were added: rewrite it with the current header
        with open(csv_path, "w", newline="") as fh:
            w = csv.DictWriter(fh, FIELDS)
            w.writeheader()
            for r in old:
                w.writerow({k: r.get(k, "") for k in FIELDS})
    new = not csv_path.is_file()
    with open(csv_path, "a", newline="") as fh:
        w = csv.DictWriter(fh, FIELDS)
        if new:
            w.writeheader()
        w.writerow(row)


def observed_order(dps: list[float], f: list[float]) -> float:
    """p = ln((f3 - f2)/(f2 - f1)) / ln(r) from the three finest (coarse to fine) values."""
    (d1, d2, d3), (f1, f2, f3) = dps[-3:], f[-3:]
    r21, r32 = d1 / d2, d2 / d3
    e21, e32 = f2 - f1, f3 - f2
    if e21 == 0 or e32 == 0 or (e21 > 0) != (e32 > 0) or abs(r21 - r32) > 0.05 * r21:
        return math.nan  # oscillating, converged to round-off, or not a constant ratio
    return math.log(e21 / e32) / math.log(r21)


def report(csv_path: Path, png: Path | None) -> None:
    rs = read_rows(csv_path)
    for r in rs:
        for k in FIELDS:
            if k not in ("label", "window", "two_phase", "date"):
                if k == "visco" and r.get(k) in ("", None):
                    r[k] = VISCO  # rows from before the column: the template's default
                    continue
                r[k] = float(r[k]) if r.get(k) not in ("", None) else math.nan
    rs.sort(key=lambda r: (r["label"], -r["dp"]))
    print("| run | dp (m) | particles start/end | steps | sphrun wall (s) | sphrun CPU (s) | "
          "all stages CPU (s) | threads | Y90/dc | V90/Vc | q2/q | storage/q | eta (%, +- SE) | "
          "min Y90/dp | splash | Y90/dc, profile | V90/Vc, profile | min Y90/dp, profile | "
          "q2/q counted |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rs:
        name = r["label"] + (f" (alpha {r['visco']:g})" if r["label"] == "single_fixed_nu"
                             else "")
        print(f"| {name} | {r['dp']:g} | {r['particles']:,.0f} / "
              f"{r['particles_end']:,.0f} | {r['steps']:,.0f} | {r['sphrun_wall_s']:.0f} | "
              f"{r['sphrun_cpu_s']:.0f} | {r['cpu_s']:.0f} | {r['threads']:.0f} | "
              f"{r['y90_dc']:.3f} | {r['v90_vc']:.3f} | {r['q2_q']:.3f} | "
              f"{r['storage_q']:+.3f} | {r['eta']:.1f}"
              + (f" +- {r['eta_sem']:.1f}" if math.isfinite(r["eta_sem"]) else "") + " | "
              f"{r['min_y90_dp']:.1f} | {r['splash']:.3f} | {_fmt(r['y90p_dc'], '.3f')} | "
              f"{_fmt(r['v90p_vc'], '.3f')} | {_fmt(r['min_y90p_dp'], '.1f')} | "
              f"{_fmt(r['q2p_q'], '.3f')} |")
    single = [r for r in rs if r["label"] == "single"]
    if len(single) >= 3:
        dps = [r["dp"] for r in single]
        print()
        for q in ("y90_dc", "v90_vc", "q2_q", "eta", "y90p_dc", "v90p_vc", "q2p_q"):
            vals = [r[q] for r in single]
            if not all(math.isfinite(v) for v in vals[-3:]):
                continue  # a column the older rows lack
            p = observed_order(dps, vals)
            verdict = ("none (not monotone)" if not math.isfinite(p) else f"{p:.2f}"
                       + (" (the change grows with refinement: not yet converging)"
                          if p <= 0 else ""))
            print(f"{q}: observed order over dp {dps[-3]:g}, {dps[-2]:g}, {dps[-1]:g}: "
                  + verdict)
        timed = [r for r in single if math.isfinite(r["sphrun_cpu_s"])]
        if len(timed) >= 2:
            k = math.log(timed[-1]["sphrun_cpu_s"] / timed[0]["sphrun_cpu_s"]) / math.log(
                timed[0]["dp"] / timed[-1]["dp"])
            print(f"solver CPU time ~ dp^-{k:.2f} from dp {timed[0]['dp']:g} to "
                  f"{timed[-1]['dp']:g}")
    loads = [r["load_before"] for r in rs] + [r["load_after"] for r in rs]
    if loads:
        print(f"\n1-min load average during the runs: {min(loads):.2f} to {max(loads):.2f}")
    if png and single:
        plot(single, [r for r in rs if r["label"] == "two_phase"], png)


def _fmt(x: float, spec: str) -> str:
    return format(x, spec) if math.isfinite(x) else "-"


def plot(single: list[dict], two: list[dict], png: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axs = plt.subplots(1, 2, figsize=(11, 4.2))
    ax = axs[0]
    for rs, m, lab in ((single, "o-", "single phase"), (two, "s--", "two-phase")):
        if rs:
            ax.semilogx([r["dp"] for r in rs], [r["y90_dc"] for r in rs], m,
                        label=f"Y90/dc, {lab}")
            ax.semilogx([r["dp"] for r in rs], [r["v90_vc"] for r in rs], m,
                        label=f"V90/Vc, {lab}")
            ax.semilogx([r["dp"] for r in rs], [r["q2_q"] for r in rs], m,
                        label=f"q2/q, {lab}")
            prof = [r for r in rs if math.isfinite(r["y90p_dc"])]
            if prof:
                ax.semilogx([r["dp"] for r in prof], [r["y90p_dc"] for r in prof], m,
                            mfc="none", label=f"Y90/dc of the time-mean profile, {lab}")
    ax.invert_xaxis()
    ax.set_xlabel("dp (m)")
    ax.set_title("UQ chute Q22, steps 3-8 (window means)")
    ax.legend(fontsize=7)
    ax = axs[1]
    for rs, m, lab in ((single, "o-", "single phase"), (two, "s--", "two-phase")):
        if rs:
            ax.loglog([r["dp"] for r in rs], [r["cpu_s"] for r in rs], m, label=lab)
            for r in rs:
                ax.annotate(f"{r['cpu_s']:.0f} s", (r["dp"], r["cpu_s"]), fontsize=7,
                            textcoords="offset points", xytext=(4, 4))
    ax.invert_xaxis()
    ax.set_xlabel("dp (m)")
    ax.set_ylabel(f"CPU seconds for {TMAX:g} s of flow")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(png, dpi=110)
    print(f"wrote {png}")


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--csv", type=Path, default=Path("docs/chute-convergence.csv"))
    p.add_argument("--only", default=None,
                   help="comma-separated dp values to run (single phase, or two-phase with "
                        "--two-phase)")
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--label", default=None, choices=("single", "two_phase", "single_fixed_nu"),
                   help="run only the rows of this series")
    p.add_argument("--report", action="store_true", help="print the tables from the CSV only")
    p.add_argument("--png", type=Path, default=None)
    p.add_argument("--from-demo", type=Path, default=None, metavar="DIR",
                   help="add the row of a finished `stepsph demo` folder run with this "
                        "script's settings (--dp, --two-phase say which row; wall and CPU "
                        "columns from its run.json only)")
    p.add_argument("--dp", type=float, default=None)
    p.add_argument("--two-phase", action="store_true")
    args = p.parse_args(argv)
    if args.from_demo:
        run = json.loads((args.from_demo / "out" / "run.json").read_text(encoding="utf-8"))
        r = dict(label="two_phase" if args.two_phase else "single", dp=args.dp,
                 two_phase=args.two_phase)
        row = row_from_demo(args.from_demo, r, math.nan, math.nan, int(run["threads"]),
                            math.nan)
        append_row(args.csv, row)
        print(row)
        return
    if args.report:
        report(args.csv, args.png)
        return
    only = {float(x) for x in args.only.split(",")} if args.only else None
    t0 = time.perf_counter()
    study(args.csv, only, args.threads,
          True if args.two_phase else (False if only and not args.label else None), args.label)
    print(f"study done in {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
