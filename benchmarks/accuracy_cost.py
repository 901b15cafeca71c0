"""Accuracy-cost study (issue 7): what each gain in accuracy costs in run time.

Runs the full pipeline (``stepsph render`` -> ``gencase`` -> the sphrun loop, one thread) for

* the 2-D dam break (template ``dambreak2d``, Koshizuka & Oka geometry: column 1 x 2 m,
  tank 4 m) to t = 0.6 s at dp 0.08, 0.04, 0.028, 0.02, 0.014, 0.01; error of the surge
  front (largest x of fluid particles with >= 3 fluid neighbours within 2h,
  ``solver.diagnostics.front_series``) against the Koshizuka & Oka (1996) digitisation
  shipped with DualSPHysics (validation-data.md 1.3 b, 0.3 <= t <= 0.6 s), Martin & Moyce
  (1952, a = 2.25 in series, validation-data.md 1.2, scaled with a = column width) and the
  DualSPHysics 5.4 front at dp 0.01 (dualsphysics.md s. 4);
* the still tank (template ``stilltank``, 1 m x 0.5 m water, hydrostatic start) to t = 1 s at
  dp 0.05, 0.0333, 0.025, 0.02; error of the bed pressure (linear fit of p(z) mid-tank,
  evaluated at the wall interface, mean over 0.8-1.0 s, as tests/solver/test_validation.py)
  against the analytic rho0 g H, and |u|max / sqrt(g H) (validation-data.md s. 2);
* the options at dam-break dp 0.04: Symplectic, cubic spline, Molteni diffusion, float32,
  alpha 0.01 / 0.05; and the still-tank wall layers (1 vs 3) at dp 0.04 on the template's
  default 2 x 0.9 m tank to 2 s.

Each run appends one row to ``--csv`` (so an interrupted study keeps its rows; a row already
there is not rerun). ``--report`` then fits the convergence order and cost exponent, writes
the PNG and prints the Markdown tables used in docs/accuracy-cost.md::

    .venv/bin/python benchmarks/accuracy_cost.py --csv docs/accuracy-cost.csv
    .venv/bin/python benchmarks/accuracy_cost.py --csv docs/accuracy-cost.csv --report \\
        --png docs/accuracy-cost.png
"""

from __future__ import annotations

import argparse
import csv
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numpy as np  # noqa: E402

BIN = Path(sys.executable).parent
G = 9.81
# Koshizuka & Oka (1996), DualSPHysics' digitisation (validation-data.md 1.3 b): t (s), x (m).
KO = np.array([(0.3221, 1.695), (0.3681, 1.903), (0.4140, 2.123), (0.4466, 2.365),
               (0.4958, 2.584), (0.5219, 2.804), (0.5646, 3.034), (0.5940, 3.219)])
# Martin & Moyce (1952), a = 2.25 in, n^2 = 2 (validation-data.md 1.2): T = t sqrt(2g/a), Z/a.
MM = np.array([(0.832, 1.217), (1.219, 1.474), (1.997, 2.292), (2.547, 2.995)])
# DualSPHysics 5.4, same case at dp 0.01 (shared/reference/dualsphysics.md s. 4): t, x.
DSPH = np.array([(0.3, 1.85), (0.4, 2.36), (0.6, 3.55)])

FIELDS = ["study", "label", "dp", "particles", "steps", "t_end", "wall_s", "cpu_s", "compile_s",
          "particle_steps_per_s", "err_ko", "err_mm", "err_dsph", "err_pbed", "umax",
          "load_before", "load_after", "sets"]

#: Resolution of the options' runs (the coarser mid resolution: the machine is shared).
OPTIONS_DP = 0.04
STILL = {"length": 1.0, "depth": 0.5, "height": 0.6}


def runs() -> list[dict]:
    """The study's runs: (study, label, template, dp, template --set values, t_end)."""
    out = []
    for dp in (0.08, 0.04, 0.028, 0.02, 0.014, 0.01):
        out.append(dict(study="dambreak", label="base", template="dambreak2d", dp=dp, sets={},
                        t_end=0.6))
        if dp == OPTIONS_DP:
            for label, sets in (("symplectic", {"step_algorithm": 2}),
                                ("cubic", {"kernel": 1}),
                                ("molteni", {"density_dt": 1}),
                                ("float32", {"precision": 32}),
                                ("alpha0.01", {"visco": 0.01}),
                                ("alpha0.05", {"visco": 0.05})):
                out.append(dict(study="dambreak", label=label, template="dambreak2d", dp=dp,
                                sets=sets, t_end=0.6))
    for dp in (0.05, 0.0333, 0.025, 0.02):
        out.append(dict(study="stilltank", label="base", template="stilltank", dp=dp,
                        sets=dict(STILL), t_end=1.0))
    for layers in (1, 3):
        out.append(dict(study="stilltank", label=f"wall_layers{layers}", template="stilltank",
                        dp=0.04, sets={"wall_layers": layers}, t_end=2.0))
    # Order: cheap first, the finest dam breaks last.
    return sorted(out, key=lambda r: (r["dp"] < 0.02, r["study"] != "dambreak", -r["dp"]))


def build(template: str, dp: float, sets: dict, workdir: Path) -> Path:
    """Render and gencase one case; return the gencase output folder."""
    args = ["--set", f"dp={dp}"]
    for k, v in sets.items():
        args += ["--set", f"{k}={v}"]
    subprocess.run([str(BIN / "stepsph"), "render", template, "-o", str(workdir / "def"),
                    *args], check=True, capture_output=True)
    (xml,) = (workdir / "def").glob("*_Def.xml")
    out = workdir / "out"
    subprocess.run([str(BIN / "gencase"), str(xml), str(out)], check=True, capture_output=True)
    return out


def dambreak_errors(data: Path) -> dict:
    """Mean relative front errors against Koshizuka & Oka, Martin & Moyce and DualSPHysics."""
    from solver.diagnostics import front_series

    times, x = front_series(data)
    rel = lambda ref_t, ref_x: float(np.mean(np.abs(np.interp(ref_t, times, x) / ref_x - 1)))  # noqa: E731
    a = 1.0  # column width (m), Martin & Moyce's a
    mm_t = MM[:, 0] / math.sqrt(2 * G / a)
    return {"err_ko": rel(KO[:, 0], KO[:, 1]), "err_mm": rel(mm_t, MM[:, 1] * a),
            "err_dsph": rel(DSPH[:, 0], DSPH[:, 1])}


def stilltank_errors(data: Path, depth: float, t_from: float) -> dict:
    """Bed-pressure error (linear fit of p(z) mid-tank, 2h above the bed, 3 dp below the
    surface, evaluated at the wall interface z = dp/2, averaged over snapshots t >= t_from)
    and the largest |u| / sqrt(g H) over the same snapshots."""
    from solver.snapshot import list_snapshots, read_snapshot

    ratios, umax = [], 0.0
    for path in list_snapshots(data):
        s = read_snapshot(path)
        if s.time < t_from - 1e-9:
            continue
        dp, h = s.meta["dp"], s.meta["h"]
        fl = s.ptype == 1
        x, z = s.pos[fl, 0], s.pos[fl, 2]
        xc = 0.5 * (x.min() + x.max())
        half = 0.25 * (x.max() - x.min())
        mid = (np.abs(x - xc) < half) & (z > 2 * h + dp / 2) & (z < depth - 3 * dp)
        coef = np.polyfit(z[mid], s.press[fl][mid], 1)
        ratios.append(np.polyval(coef, dp / 2) / (s.meta["rhop0"] * G * depth))
        umax = max(umax, float(np.sqrt((s.vel[fl].astype(float) ** 2).sum(axis=1)).max()))
    return {"err_pbed": abs(float(np.mean(ratios)) - 1.0), "umax": umax / math.sqrt(G * depth)}


def run_one(r: dict, workdir: Path) -> dict:
    from solver.run import run_case

    load0 = os.getloadavg()[0]
    out = build(r["template"], r["dp"], r["sets"], workdir)
    tout = 0.01
    # CPU time of this (single-threaded) process: on a shared machine the wall time depends
    # on the other jobs, the CPU time far less. It includes the kernel load from the cache.
    cpu0 = time.process_time()
    s = run_case(out, overrides={"time_max": r["t_end"], "time_out": tout}, threads=1,
                 progress=sys.stderr, stream=None, overwrite=True)
    cpu_s = time.process_time() - cpu0
    if s["status"] != "finished":
        raise RuntimeError(f"{r['label']} dp {r['dp']}: {s['status']}: {s['message']}")
    row = {k: r[k] for k in ("study", "label", "dp", "t_end")}
    row.update(particles=s["particles"], steps=s["steps"], wall_s=round(s["wall_s"], 2),
               cpu_s=round(cpu_s, 2),
               compile_s=round(s["compile_s"], 2),
               particle_steps_per_s=round(s["particle_steps_per_s"]),
               sets=" ".join(f"{k}={v}" for k, v in r["sets"].items()))
    if r["study"] == "dambreak":
        row.update(dambreak_errors(out / "data"))
    else:
        depth = float(r["sets"].get("depth", 0.9))
        row.update(stilltank_errors(out / "data", depth, r["t_end"] - 0.2))
    row["load_before"] = round(load0, 2)
    row["load_after"] = round(os.getloadavg()[0], 2)
    return row


def key(row: dict) -> tuple:
    return (row["study"], row["label"], f"{float(row['dp']):g}")


def read_rows(path: Path) -> list[dict]:
    if not path.is_file():
        return []
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def study(csv_path: Path, only: str | None) -> None:
    old = read_rows(csv_path)
    if old and list(old[0]) != FIELDS:
        # a CSV from before columns were added: rewrite it with the current header
        with open(csv_path, "w", newline="") as fh:
            w = csv.DictWriter(fh, FIELDS)
            w.writeheader()
            for row in old:
                w.writerow({k: row.get(k, "") for k in FIELDS})
    done = {key(r) for r in old}
    for r in runs():
        if only and r["study"] != only:
            continue
        if key(r) in done:
            continue
        print(f"== {r['study']} {r['label']} dp={r['dp']} to t={r['t_end']} s", flush=True)
        with tempfile.TemporaryDirectory(prefix="stepsph_ac_") as tmp:
            row = run_one(r, Path(tmp))
        new = not csv_path.is_file()
        with open(csv_path, "a", newline="") as fh:
            w = csv.DictWriter(fh, FIELDS)
            if new:
                w.writeheader()
            w.writerow({k: row.get(k, "") for k in FIELDS})
        print("   " + ", ".join(f"{k}={row[k]}" for k in FIELDS if row.get(k, "") != ""),
              flush=True)


def fit_power(x, y) -> float:
    """Exponent k of y = C x^k (least squares in log-log)."""
    return float(np.polyfit(np.log(x), np.log(y), 1)[0])


def report(csv_path: Path, png: Path | None) -> None:
    rows = read_rows(csv_path)
    for r in rows:
        for k in (f for f in FIELDS[2:] if f != "sets"):
            r[k] = float(r[k]) if r[k] not in ("", None) else float("nan")
    for r in rows:
        # particle-steps per CPU second (the run log's rate is per wall second)
        r["rate_cpu"] = r["particle_steps_per_s"] * r["wall_s"] / r["cpu_s"]
    db = sorted([r for r in rows if r["study"] == "dambreak" and r["label"] == "base"],
                key=lambda r: -r["dp"])
    st = sorted([r for r in rows if r["study"] == "stilltank" and r["label"] == "base"],
                key=lambda r: -r["dp"])
    print("| case | dp (m) | particles | steps | wall (s) | CPU (s) | M particle-steps/CPU-s "
          "| error |")
    print("|---|---|---|---|---|---|---|---|")
    for r in db:
        print(f"| dam break | {r['dp']:g} | {r['particles']:,.0f} | {r['steps']:,.0f} | "
              f"{r['wall_s']:.1f} | {r['cpu_s']:.1f} | {r['rate_cpu'] / 1e6:.3f} | K&O "
              f"{r['err_ko'] * 100:.1f} %, M&M {r['err_mm'] * 100:.1f} %, DualSPHysics "
              f"{r['err_dsph'] * 100:.1f} % |")
    for r in st:
        print(f"| still tank | {r['dp']:g} | {r['particles']:,.0f} | {r['steps']:,.0f} | "
              f"{r['wall_s']:.1f} | {r['cpu_s']:.1f} | {r['rate_cpu'] / 1e6:.3f} | bed p "
              f"{r['err_pbed'] * 100:.2f} %, umax {r['umax']:.4f} sqrt(gH) |")
    fits = {}
    for name, rs, err in (("dambreak", db, "err_dsph"), ("dambreak K&O", db, "err_ko"),
                          ("stilltank", st, "err_pbed")):
        if len(rs) >= 3:
            dp = np.array([r["dp"] for r in rs])
            fits[name] = dict(order=fit_power(dp, [r[err] for r in rs]),
                              cost=fit_power(dp, [r["cpu_s"] for r in rs]),
                              steps=fit_power(dp, [r["steps"] for r in rs]))
    print()
    for name, f in fits.items():
        print(f"{name}: error ~ dp^{f['order']:.2f}, CPU time ~ dp^{f['cost']:.2f}, "
              f"steps ~ dp^{f['steps']:.2f}")
    if len(db) >= 3:
        # Extrapolation to the study resolution: dp 0.005, 20 s, 453,000 particles (2-phase).
        dp = np.array([r["dp"] for r in db])
        steps_per_s = np.array([r["steps"] / r["t_end"] for r in db])
        ks = fit_power(dp, steps_per_s)
        c = steps_per_s[-1] * dp[-1] ** -ks
        steps = c * 0.005**ks * 20.0
        rate = db[-1]["rate_cpu"]
        wall = steps * 453_000 / rate
        print(f"extrapolated dp 0.005, 20 s, 453,000 particles: {steps:,.0f} steps (steps/s of "
              f"flow ~ dp^{ks:.2f} from the dam break), at {rate / 1e6:.3f} M particle-steps/s "
              f"per CPU-s (dp {dp[-1]:g}, 1 thread): {wall:,.0f} CPU-s = {wall / 3600:.1f} h "
              "single-phase; "
              "two-phase costs more per particle-step (not measured here)")
    opts = [r for r in rows if r["label"] != "base"]
    base02 = next((r for r in db if abs(r["dp"] - OPTIONS_DP) < 1e-9), None)
    print()
    print("| option | dp (m) | wall (s) | CPU (s) | steps | M particle-steps/CPU-s | error |")
    print("|---|---|---|---|---|---|---|")
    for r in ([base02] if base02 else []) + opts:
        if r["study"] == "dambreak":
            err = (f"K&O {r['err_ko'] * 100:.1f} %, M&M {r['err_mm'] * 100:.1f} %, "
                   f"DualSPHysics {r['err_dsph'] * 100:.1f} %")
        else:
            err = f"bed p {r['err_pbed'] * 100:.2f} %, umax {r['umax']:.4f} sqrt(gH)"
        print(f"| {r['study']} {r['label']} | {r['dp']:g} | {r['wall_s']:.1f} | "
              f"{r['cpu_s']:.1f} | {r['steps']:,.0f} | {r['rate_cpu'] / 1e6:.3f} | {err} |")
    loads = [r["load_before"] for r in rows] + [r["load_after"] for r in rows]
    print(f"\n1-min load average during the runs: {min(loads):.2f} to {max(loads):.2f} "
          f"(2 cores); total wall {sum(r['wall_s'] for r in rows):.0f} s, CPU "
          f"{sum(r['cpu_s'] for r in rows):.0f} s")
    if png:
        plot(db, st, opts, png)


def plot(db, st, opts, png: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axs = plt.subplots(1, 2, figsize=(11, 4.2))
    ax = axs[0]
    for err, lab, m in (("err_ko", "vs Koshizuka & Oka", "o-"),
                        ("err_mm", "vs Martin & Moyce", "s-"),
                        ("err_dsph", "vs DualSPHysics 5.4 (dp 0.01)", "^-")):
        ax.loglog([r["cpu_s"] for r in db], [r[err] * 100 for r in db], m, label=lab)
    for r in db:
        ax.annotate(f"dp {r['dp']:g}", (r["cpu_s"], r["err_ko"] * 100), fontsize=7,
                    textcoords="offset points", xytext=(4, 4))
    for r in opts:
        if r["study"] == "dambreak":
            ax.plot(r["cpu_s"], r["err_ko"] * 100, "kx")
            ax.annotate(r["label"], (r["cpu_s"], r["err_ko"] * 100), fontsize=7,
                        textcoords="offset points", xytext=(4, -8))
    ax.set_xlabel("CPU time, 1 thread (s)")
    ax.set_ylabel("mean |front error| (%)")
    ax.set_title(f"2-D dam break to t = 0.6 s (x: options at dp {OPTIONS_DP:g}, vs K&O)")
    ax.legend(fontsize=8)
    ax = axs[1]
    ax.loglog([r["cpu_s"] for r in st], [r["err_pbed"] * 100 for r in st], "o-",
              label="bed pressure vs rho0 g H")
    for r in st:
        ax.annotate(f"dp {r['dp']:g}", (r["cpu_s"], r["err_pbed"] * 100), fontsize=7,
                    textcoords="offset points", xytext=(4, 4))
    ax.loglog([r["cpu_s"] for r in st], [r["umax"] * 100 for r in st], "s-",
              label="|u|max / sqrt(gH) (criterion 2 %)")
    ax.set_ylim(0.05, 10)
    ax.set_xlabel("CPU time, 1 thread (s)")
    ax.set_ylabel("error (%)")
    ax.set_title("still tank 1 x 0.5 m to t = 1 s")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(png, dpi=110)
    print(f"wrote {png}")


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--csv", type=Path, default=Path("docs/accuracy-cost.csv"))
    p.add_argument("--only", choices=["dambreak", "stilltank"], default=None)
    p.add_argument("--report", action="store_true", help="fit and print from the CSV only")
    p.add_argument("--png", type=Path, default=None)
    args = p.parse_args(argv)
    if args.report:
        report(args.csv, args.png)
    else:
        t0 = time.perf_counter()
        study(args.csv, args.only)
        print(f"study done in {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
