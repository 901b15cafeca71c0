"""``stepsph demo``: the main job, the UQ chute run Q22 from template to report.

``stepsph demo [-o OUTDIR] [--dp X] [--tmax S] [--threads N] [--set KEY=VALUE ...]`` renders the
``ucchute`` template (Chanson & Toombes 2002, q = 0.058 m^2/s), builds it with ``gencase``, runs
it with ``sphrun`` and measures it with ``measuretool -spillway``, each stage a subprocess with
its log in ``OUTDIR/logs/`` (the stage calls of the sweep's pipeline runner,
:func:`templates.study.runners._stage`), then writes ``OUTDIR/report/``: ``REPORT.md``,
``steps.csv`` (Y90/dc, V90/Vc and the plausibility checks on steps 3-8,
:mod:`templates.study.report`), the measuretool tables and PNG figures.

Folders: ``OUTDIR/case`` (rendered XML and spillway JSON), ``OUTDIR/out`` (particle set and
snapshots), ``OUTDIR/measure`` (measuretool tables), ``OUTDIR/logs``, ``OUTDIR/report``. A rerun
starts clean (the four stage folders are replaced).

Exit status: 0 report written, 1 a stage failed (the message names it and its log), 2 bad
option or template parameter, 130 interrupted.
"""

from __future__ import annotations

import argparse
import shutil
import sys
import threading
import time
from collections.abc import Callable, Sequence
from pathlib import Path

from templates.study.runners import DEFAULT_COMMANDS, RunnerError, _stage, check_run_finished

TEMPLATE = "ucchute"
CASE = "UQChute"
#: default resolution and run length: over the window DEFAULT_WINDOW_START..DEFAULT_TMAX the
#: flow is established and resolved (2026-12-21: q2 0.98 q counted by particle, storage
#: -0.9 % of q, Y90 of the time-mean profile 8.2-15 dp on steps 3-8; 8.9 min on 2 cores from
#: a fresh clone; docs/demo.md, measured). dp 0.007 m (5 min) meets the two discharge
#: criteria but its Y90 spans 7.3 dp at the thinnest step.
DEFAULT_DP = 0.005
DEFAULT_TMAX = 4.0
DEFAULT_TOUT = 0.05
#: start of the averaging window [s]: from here on the default run's flow is established
#: (q2 within 3 % of q and storage between the sections below 1 % of q from 2 s on at dp
#: 0.005; docs/demo.md, measured)
DEFAULT_WINDOW_START = 2.5
#: shortest averaging window [s] the fixed start leaves; a shorter run uses the detection
MIN_WINDOW = 0.5
#: fraction of the run averaged when the steady-window detection finds no steady tail
FALLBACK_WINDOW = 0.4


class DemoError(RuntimeError):
    """The demo cannot run or a stage failed (the message names the stage and its log)."""


def demo_params(dp: float, tmax: float, sets: Sequence[str] = ()) -> dict[str, str]:
    """Template parameters of the demo run: dp, time_max, time_out, then ``--set`` items.

    Raises
    ------
    DemoError
        For an item that is not KEY=VALUE or a parameter the template rejects (named).
    """
    import templates

    params = {"dp": f"{dp:g}", "time_max": f"{tmax:g}", "time_out": f"{DEFAULT_TOUT:g}"}
    for item in sets:
        key, eq, value = item.partition("=")
        if not eq or not key.strip():
            raise DemoError(f"--set {item!r} is not KEY=VALUE")
        params[key.strip()] = value.strip()
    try:
        templates.render(TEMPLATE, **params)
    except templates.TemplateError as exc:
        raise DemoError(str(exc)) from None
    return params


def _watch_snapshots(data_dir: Path, tout: float, tmax: float, say: Callable[[str], None],
                     done: threading.Event, every: float) -> None:
    """Progress of sphrun from the snapshots it has written (its own output is captured).

    The time left is extrapolated from the rate since the first snapshot (Part_0000 at t = 0 is
    written after the kernels are compiled, so the compile time does not count).
    """
    t0 = time.perf_counter()
    first: tuple[float, float] | None = None  # (wall, simulated time) at the first snapshot
    last = -1
    while not done.wait(every):
        n = len(list(data_dir.glob("Part_*.npz"))) if data_dir.is_dir() else 0
        if n == last or n == 0:
            continue
        last = n
        now = time.perf_counter()
        t_sim = (n - 1) * tout
        if first is None:
            first = (now, t_sim)
        line = f"  sphrun: t = {t_sim:.2f} / {tmax:g} s, {n} snapshots, {now - t0:.0f} s elapsed"
        if t_sim > first[1] and now > first[0]:
            rate = (t_sim - first[1]) / (now - first[0])
            line += f", about {(tmax - t_sim) / rate:.0f} s left"
        say(line)


def _run_stage(name: str, cmd: list[str], outdir: Path, timings: dict[str, float],
               threads: int, timeout: float | None) -> str:
    try:
        return _stage(name, cmd, outdir, timeout, timings, threads, capture=name == "render")
    except RunnerError as exc:
        raise DemoError(str(exc)) from None


def run_demo(outdir: str | Path = "demo", *, dp: float = DEFAULT_DP, tmax: float = DEFAULT_TMAX,
             threads: int | None = None, sets: Sequence[str] = (),
             say: Callable[[str], None] = print,
             commands: dict[str, list[str]] | None = None, timeout_s: float | None = None,
             progress_every: float = 10.0,
             window_start: float | None = DEFAULT_WINDOW_START) -> Path:
    """Run the UQ chute Q22 end to end and write its report; return ``OUTDIR/report/REPORT.md``.

    Parameters
    ----------
    outdir : path
        Output folder (created; its case, out, measure and report folders are replaced).
    dp, tmax : float
        Particle spacing [m] and simulated time [s].
    threads : int, optional
        Numba threads of the stages (NUMBA_NUM_THREADS). Default: 2 (1 on a one-core
        machine), or 1 when other runnable processes already hold the cores, since competing
        multi-threaded programs slow each other 5-20x (python-stack.md).
    sets : sequence of str
        More ``KEY=VALUE`` template parameters (``stepsph list``).
    say : callable
        Receives the progress lines.
    commands : dict, optional
        Stage command prefixes overriding :data:`templates.study.runners.DEFAULT_COMMANDS`.
    timeout_s : float, optional
        Limit per stage.
    window_start : float or None
        Start of the averaging window [s] (it ends with the run); default
        :data:`DEFAULT_WINDOW_START`, measured for the default case. None, or a start that
        leaves less than :data:`MIN_WINDOW` of the run, uses measuretool's steady-window
        detection instead (moved later if the flow had not reached the chute foot).
    """
    busy = _busy_cores()
    auto = threads is None
    if auto:
        threads = 1 if busy is not None else min(2, _cores())
    if threads < 1:
        raise DemoError(f"--threads {threads}: must be >= 1")
    if not tmax > 0 or not dp > 0:
        raise DemoError("--dp and --tmax must be > 0")
    params = demo_params(dp, tmax, sets)
    outdir = Path(outdir)
    cmds = {**DEFAULT_COMMANDS, **(commands or {})}
    case_dir, out_dir, meas_dir = outdir / "case", outdir / "out", outdir / "measure"
    rep_dir, log_dir = outdir / "report", outdir / "logs"
    for old in (case_dir, out_dir, meas_dir, rep_dir, log_dir):
        shutil.rmtree(old, ignore_errors=True)
    outdir.mkdir(parents=True, exist_ok=True)
    timings: dict[str, float] = {}
    sets_args = [a for k, v in params.items() for a in ("--set", f"{k}={v}")]
    tmax_run = float(params["time_max"])
    tout = float(params["time_out"])

    say(f"stepsph demo: UQ chute, run Q22, dp = {params['dp']} m, {tmax_run:g} s simulated, "
        f"{threads} thread(s), in {outdir}")
    if busy is not None and (auto or threads > 1):
        say(f"  note: {busy[0]:.1f} other runnable processes on {busy[1]} cores: other "
            "programs are running"
            + (", so 1 thread (--threads N to choose)" if auto else
               f"; {threads} Numba threads can then be 5-20x slower than 1 (--threads 1)"))
    say("[1/5] render: stepsph render ucchute")
    stdout = _run_stage("render", [*cmds["render"], TEMPLATE, "-o", str(case_dir), *sets_args],
                        outdir, timings, threads, timeout_s)
    lines = stdout.strip().splitlines()
    xml = Path(lines[-1].strip()) if lines else case_dir / f"{CASE}_Def.xml"
    found = sorted(case_dir.glob("*Spillway*.json"))
    if not xml.is_file() or not found:
        raise DemoError(f"render: no case XML or *Spillway*.json in {case_dir} "
                        f"(log {log_dir / 'render.log'})")
    spill = found[0]

    say("[2/5] gencase: particles")
    _run_stage("gencase", [*cmds["gencase"], str(xml), str(out_dir), "-save:-all"], outdir,
               timings, threads, timeout_s)
    gen = sorted(out_dir.glob("*.gencase.json"))
    if gen:
        import json

        info = json.loads(gen[0].read_text(encoding="utf-8"))
        say(f"  {info.get('total')} particles (boundary {info.get('bound')}, fluid "
            f"{info.get('fluid')}, buffer {info.get('buffer')})")

    say(f"[3/5] sphrun: {tmax_run:g} s of flow (log {log_dir / 'sphrun.log'})")
    done = threading.Event()
    watcher = threading.Thread(target=_watch_snapshots, daemon=True,
                               args=(out_dir / "data", tout, tmax_run, say, done, progress_every))
    watcher.start()
    try:
        _run_stage("sphrun", [*cmds["sphrun"], str(out_dir), "--quiet"], outdir, timings,
                   threads, timeout_s)
        try:  # exit status 0 is also --max-steps' "stopped": only "finished" is a whole run
            check_run_finished(out_dir)
        except RunnerError as exc:
            raise DemoError(str(exc)) from None
    finally:
        done.set()
        watcher.join()
    say(f"  sphrun finished in {timings.get('sphrun_s', 0):.0f} s")

    say("[4/5] measuretool: Y90, V90 per step edge, sections 1-1 and 2-2")
    prefix = meas_dir / CASE
    notes: list[str] = []
    mcmd = [*cmds["measuretool"], str(out_dir), "-spillway", str(spill), "-savecsv", str(prefix),
            "-quiet"]
    if window_start is not None and window_start + MIN_WINDOW <= tmax_run:
        # the window end a snapshot past tmax, so that the last one (t slightly above tmax)
        # counts
        _run_stage("measuretool", [*mcmd, f"-steady:{window_start:g}:{tmax_run + tout:g}"],
                   outdir, timings, threads, timeout_s)
        return _report(rep_dir, spill, prefix, out_dir, timings, params, tmax_run, threads,
                       notes, outdir, say)
    if window_start is not None:
        notes.append(f"The run ({tmax_run:g} s) is too short for the averaging window of the "
                     f"default case ({window_start:g} s to the end, at least {MIN_WINDOW:g} s): "
                     "the window comes from measuretool's steady-window detection instead.")
    try:
        _run_stage("measuretool", mcmd, outdir, timings, threads, timeout_s)
    except DemoError as exc:
        if "steady window" not in str(exc):
            raise
        t0 = (1.0 - FALLBACK_WINDOW) * tmax_run
        say(f"  no steady window detected; averaging over {t0:g} to {tmax_run:g} s")
        notes.append(f"The steady-window detection of measuretool found no steady tail of q2 "
                     f"(docs: postproc.hydraulics.steady_window); the means are over the last "
                     f"{FALLBACK_WINDOW:.0%} of the run ({t0:g} to {tmax_run:g} s). Run longer "
                     "(--tmax) for established flow.")
        # the end a snapshot past tmax so that the last one (t slightly above tmax) counts
        _run_stage("measuretool", [*mcmd, f"-steady:{t0:g}:{tmax_run + tout:g}"], outdir,
                   timings, threads, timeout_s)

    window = _established_window(prefix, float(params.get("q", 0.058)), tmax_run, notes)
    if window is not None:
        say(f"  averaging window {window[0]:g} to {tmax_run:g} s: {notes[-1]}")
        _run_stage("measuretool", [*mcmd, f"-steady:{window[0]:.10g}:{window[1]:.10g}"], outdir,
                   timings, threads, timeout_s)
    return _report(rep_dir, spill, prefix, out_dir, timings, params, tmax_run, threads, notes,
                   outdir, say)


def _report(rep_dir: Path, spill: Path, prefix: Path, out_dir: Path, timings: dict[str, float],
            params: dict[str, str], tmax_run: float, threads: int, notes: list[str],
            outdir: Path, say: Callable[[str], None]) -> Path:
    """Stage 5: write the report from the measuretool tables."""
    say("[5/5] report")
    from templates.study.report import ReportError, write_demo_report

    t_rep = time.perf_counter()
    settings = {"dp": float(params["dp"]), "tmax": tmax_run, "threads": threads,
                "params": params}
    try:
        report = write_demo_report(rep_dir, spill, prefix, out_dir, timings=timings,
                                   settings=settings, notes=notes,
                                   command=_command_line(params, threads, outdir))
    except ReportError as exc:
        raise DemoError(f"report: {exc}") from None
    say(f"  report written in {time.perf_counter() - t_rep:.1f} s")
    return report


def _busy_cores() -> tuple[float, int] | None:
    """(other runnable processes, cores) when two demo threads would oversubscribe the cores.

    :func:`xmlcase.processes.cores_busy`: what runs now (``/proc/stat``), not the load
    average, which still counts a run that has just finished for a minute.
    """
    from xmlcase.processes import cores_busy

    cores = _cores()
    return cores_busy(min(2, cores), cores)


def _cores() -> int:
    import os

    return os.cpu_count() or 1


def _established_window(prefix: Path, q: float, tmax: float, notes: list[str]
                        ) -> tuple[float, float] | None:
    """A later averaging window if measuretool's starts before the flow reached the chute foot.

    The steady-window detection (``postproc.hydraulics.steady_window``) also accepts a q2 that
    is still zero (the water has not arrived). The flow counts as arrived at section 2-2 from
    the first snapshot where q2 >= 0.5 q. Returns the window to use (the last
    :data:`FALLBACK_WINDOW` of the run if the flow never arrives), or None to keep
    measuretool's; adds a note for the report when it changes the window.
    """
    import pandas as pd

    try:
        table = pd.read_csv(f"{prefix}_Spillway.csv", sep=";")
        summ = pd.read_csv(f"{prefix}_SpillwaySummary.csv", sep=";")
    except (OSError, pd.errors.ParserError, pd.errors.EmptyDataError) as exc:
        raise DemoError(f"measuretool: cannot read its tables {prefix}_Spillway*.csv "
                        f"({exc})") from None
    if "q2" not in table or summ.empty:
        return None
    t = table["Time [s]"].to_numpy()
    arrived = t[table["q2"].to_numpy() >= 0.5 * q]
    t_start = float(summ["t_start [s]"].iloc[0])
    t_end = float(t[-1]) + 1e-6
    if len(arrived) == 0:
        notes.append(f"The flow is NOT established: the discharge at the chute foot (section "
                     f"2-2) never reached half the imposed q = {q:g} m^2/s within {tmax:g} s. "
                     "The step values below describe a flow still developing; run longer "
                     "(--tmax) or finer (--dp). The means are over the last "
                     f"{FALLBACK_WINDOW:.0%} of the run.")
        return (1.0 - FALLBACK_WINDOW) * tmax, t_end
    t_arr = float(arrived[0])
    if t_start >= t_arr:
        return None
    if t_end - t_arr < 0.25 * tmax:
        notes.append(f"The flow reached the chute foot only at t = {t_arr:g} s; the averaging "
                     f"window {t_arr:g} to {tmax:g} s is short. Run longer (--tmax).")
    else:
        notes.append(f"The averaging window starts when the flow reached the chute foot "
                     f"(q2 >= q/2 at t = {t_arr:g} s), later than the steady-window detection "
                     f"of measuretool (t = {t_start:g} s) proposed.")
    return t_arr, t_end


def _command_line(params: dict[str, str], threads: int, outdir: Path) -> str:
    extra = [f"--set {k}={v}" for k, v in params.items() if k not in ("dp", "time_max",
                                                                       "time_out")]
    return " ".join(["stepsph demo", "-o", str(outdir), "--dp", params["dp"], "--tmax",
                     params["time_max"], "--threads", str(threads), *extra])


# --------------------------------------------------------------------------------------------
# command line


def build_parser(prog: str = "stepsph demo") -> argparse.ArgumentParser:
    """Options of ``stepsph demo``."""
    p = argparse.ArgumentParser(
        prog=prog, description="Run the UQ stepped chute (Chanson & Toombes 2002, run "
                "Q22) end to end: render, gencase, sphrun, measuretool, and write a report "
                "(OUTDIR/report/REPORT.md).")
    p.add_argument("-o", "--outdir", default="demo", help="output folder (default: demo)")
    p.add_argument("--dp", type=float, default=DEFAULT_DP,
                   help=f"particle spacing [m] (default {DEFAULT_DP:g})")
    p.add_argument("--tmax", type=float, default=DEFAULT_TMAX,
                   help=f"simulated time [s] (default {DEFAULT_TMAX:g})")
    p.add_argument("--threads", type=int, default=None,
                   help="Numba threads (default 2, or 1 when the cores are already busy)")
    p.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE",
                   help="ucchute template parameter (repeatable; see `stepsph list`)")
    p.add_argument("--timeout", type=float, default=None, metavar="S",
                   help="limit per stage [s] (default none)")
    p.add_argument("--window-start", type=_window_start, default=DEFAULT_WINDOW_START,
                   metavar="T0|auto",
                   help=f"start of the averaging window [s], which ends with the run (default "
                        f"{DEFAULT_WINDOW_START:g}, measured for the default case: docs/demo.md); "
                        "'auto': measuretool's steady-window detection")
    return p


def _window_start(text: str) -> float | None:
    if text.strip().lower() == "auto":
        return None
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is neither a time [s] nor 'auto'") from None
    if not value >= 0.0:
        raise argparse.ArgumentTypeError(f"{text!r}: the window start must be >= 0")
    return value


def main_demo(argv: Sequence[str] | None = None) -> int:
    """``stepsph demo``; returns the exit status."""
    args = build_parser().parse_args(argv)

    def say(line: str) -> None:
        print(line, flush=True)

    t0 = time.perf_counter()
    try:
        report = run_demo(args.outdir, dp=args.dp, tmax=args.tmax, threads=args.threads,
                          sets=args.sets, say=say, timeout_s=args.timeout,
                          window_start=args.window_start)
    except DemoError as exc:
        print(f"stepsph demo: error: {exc}", file=sys.stderr)
        return 1 if _is_stage_failure(str(exc)) else 2
    except KeyboardInterrupt:
        print("stepsph demo: interrupted", file=sys.stderr)
        return 130
    except OSError as exc:
        print(f"stepsph demo: error: {exc.filename or ''}: {exc.strerror or exc}",
              file=sys.stderr)
        return 2
    wall = time.perf_counter() - t0
    print(f"stepsph demo: report {report} (all stages {wall / 60:.1f} min, {wall:.0f} s)")
    return 0


def _is_stage_failure(message: str) -> bool:
    return message.startswith(("render", "gencase", "sphrun", "measuretool", "report"))

