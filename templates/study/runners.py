"""Runners: the work of one sweep run, ``runner(params, run_dir) -> dict`` of results.

A runner is named in the specification by a registry name (:data:`RUNNERS`) or by a
``package.module:function`` path, resolved on the worker. It receives the run's parameters
(``run_id``, ``N``, ``alpha``, ``q`` and the sweep's ``[params]``) and its own folder, and returns
a mapping of JSON-serialisable results; the hydraulic ones are ``eta`` [%], ``E1``, ``E2``,
``h2`` [m] and ``v2`` [m/s]. It raises on failure (the engine records the error and retries).
A runner may carry a ``check(runs)`` attribute, called on the client before submission, that
raises :class:`RunnerError` for runs that cannot work.

* ``pipeline`` (:func:`pipeline_runner`): the real chain of stage commands as subprocesses;
* ``synthetic`` (:func:`synthetic_runner`): a cheap closed-form model for tests and dry runs.
"""

from __future__ import annotations

import glob
import importlib
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pandas as pd

G = 9.81

RUNNERS: dict[str, str] = {
    "pipeline": "templates.study.runners:pipeline_runner",
    "synthetic": "templates.study.runners:synthetic_runner",
}

Runner = Callable[[dict[str, Any], Path], dict[str, Any]]


class RunnerError(RuntimeError):
    """A run failed (the message names the stage and its log)."""


def resolve_runner(name: str) -> Runner:
    """The runner function for a registry name or a ``module:function`` path."""
    path = RUNNERS.get(name, name)
    module, sep, func = path.partition(":")
    if not sep or not module or not func:
        raise RunnerError(f"runner {name!r}: expected one of {sorted(RUNNERS)} or "
                          "'package.module:function'")
    try:
        fn = getattr(importlib.import_module(module), func)
    except (ImportError, AttributeError) as exc:
        raise RunnerError(f"runner {name!r}: cannot import {path} ({exc})") from None
    if not callable(fn):
        raise RunnerError(f"runner {name!r}: {path} is not callable")
    return fn


# --------------------------------------------------------------------------------------------
# synthetic runner


def _inject_fault(run_dir: Path) -> None:
    """Test hook: a file ``run_dir/FAULT`` holding ``kill``, ``kill_once``, ``fail`` or
    ``fail_once`` makes the run kill its own worker process (SIGKILL) or raise; ``*_once`` only
    on the first attempt (a marker file remembers it)."""
    fault_file = run_dir / "FAULT"
    if not fault_file.is_file():
        return
    fault = fault_file.read_text().strip()
    marker = run_dir / "FAULT.done"
    if fault.endswith("_once"):
        if marker.exists():
            return
        marker.write_text("1\n")
    if fault.startswith("kill"):
        os.kill(os.getpid(), signal.SIGKILL)
    if fault.startswith("fail"):
        raise RunnerError(f"{fault_file}: injected failure ({fault})")


def supercritical_depth(e: float, q: float, alpha_rad: float, g: float = G) -> float:
    """Supercritical root h of E = h cos(alpha) + q^2 / (2 g h^2) (specific energy).

    The specific-energy curve has its minimum 1.5 h_c cos(alpha) at the critical depth
    h_c = (q^2 / (g cos(alpha)))^(1/3) (Henderson 1966, *Open Channel Flow*, section 2.3);
    the root below h_c is found by bisection. Raises ValueError if E is below the minimum.
    """
    ca = math.cos(alpha_rad)
    hc = (q * q / (g * ca)) ** (1.0 / 3.0)
    if e < 1.5 * hc * ca * (1.0 - 1e-12):
        raise ValueError(f"specific energy {e:g} m below its minimum {1.5 * hc * ca:g} m")
    lo, hi = 1e-9 * hc, hc
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if mid * ca + q * q / (2.0 * g * mid * mid) > e:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def synthetic_eta(n: float, alpha: float, q: float, p: dict[str, Any] | None = None) -> float:
    """Closed-form stand-in for eta(N, alpha, q) [%] with the trends of method.md section 3.

    eta = eta_ref - a_q (q - 0.18) - a_alpha (alpha - 35) - c (ln(N / N*))^2 with
    N* = n_ref + b_q (q - 0.18) + b_alpha (alpha - 35): eta falls with q and with the slope and
    has one maximum in N at N*. Coefficients from ``p`` (keys ``eta_ref`` 70, ``a_q`` 60,
    ``a_alpha`` 0.25, ``c`` 8, ``n_ref`` 50, ``b_q`` 40, ``b_alpha`` 0.2). Not physics: a
    test signal whose optimum is known exactly.
    """
    p = p or {}
    n_star = (p.get("n_ref", 50.0) + p.get("b_q", 40.0) * (q - 0.18)
              + p.get("b_alpha", 0.2) * (alpha - 35.0))
    return (p.get("eta_ref", 70.0) - p.get("a_q", 60.0) * (q - 0.18)
            - p.get("a_alpha", 0.25) * (alpha - 35.0)
            - p.get("c", 8.0) * math.log(n / n_star) ** 2)


def synthetic_runner(params: dict[str, Any], run_dir: Path) -> dict[str, Any]:
    """Energies of a stepped chute from :func:`synthetic_eta`, consistent with method.md 3.

    E1 = H0 + H1 with H0 = ``chute_height`` (default 1.0 m) and H1 = 1.5 dc, the head over a
    broad-crested weir at critical flow (dc = (q^2/g)^(1/3); Henderson 1966, section 2.3);
    E2 = E1 (1 - eta/100); h2 the supercritical depth with E2 = h2 cos(alpha) + v2^2/(2g),
    v2 = q/h2. Optional: ``delay_s`` (sleep, to emulate work), ``noise`` (standard deviation of
    a deterministic per-run perturbation of eta, percentage points), ``model`` (coefficients
    of :func:`synthetic_eta`). Honours the ``FAULT`` test hook (:func:`_inject_fault`).
    """
    run_dir = Path(run_dir)
    _inject_fault(run_dir)
    if params.get("delay_s"):
        time.sleep(float(params["delay_s"]))
    n, alpha, q = float(params["N"]), float(params["alpha"]), float(params["q"])
    eta = synthetic_eta(n, alpha, q, params.get("model"))
    if params.get("noise"):
        import random

        eta += random.Random(params["run_id"]).gauss(0.0, float(params["noise"]))
    from postproc.hydraulics import critical_depth, energy_downstream

    a = math.radians(alpha)
    dc = critical_depth(q, G)
    e1 = float(params.get("chute_height", 1.0)) + 1.5 * dc
    h2 = supercritical_depth(e1 * (1.0 - eta / 100.0), q, a)
    v2 = q / h2
    e2 = energy_downstream(h2, v2, a, G)  # the same E2 the post-processing would report
    return {"eta": eta, "E1": e1, "E2": e2, "h2": h2, "v2": v2, "H1": 1.5 * dc,
            "model": "synthetic"}


# --------------------------------------------------------------------------------------------
# pipeline runner

#: parameters the pipeline runner consumes; all the others are template parameters
PIPELINE_KEYS = {"run_id", "template", "rename", "spillway", "timeout_s", "threads",
                 "commands", "gencase_args", "sphrun_args", "measure_args"}
#: the stage commands (overridable with the ``commands`` parameter, e.g. on a cluster whose
#: workers have another interpreter)
DEFAULT_COMMANDS = {
    "render": [sys.executable, "-m", "templates.cli", "render"],
    "gencase": [sys.executable, "-m", "xmlcase.cli"],
    "sphrun": [sys.executable, "-m", "solver.cli"],
    "measuretool": [sys.executable, "-m", "postproc.cli"],
}
#: the summary quantities copied into the results (mean and standard deviation)
SUMMARY_KEYS = ("eta", "E1", "E2", "h2", "v2", "H1", "q1", "h1", "v1", "q2")


def _stage(name: str, cmd: list[str], run_dir: Path, timeout: float | None,
           timings: dict[str, float], threads: int = 1, capture: bool = False) -> str:
    """Run one stage, its output streamed to ``run_dir/logs/<name>.log`` as it comes.

    The log exists from the stage's start, so a stage that times out or is killed leaves what
    it wrote. ``capture`` keeps the stage's stdout for the caller (short outputs such as
    ``stepsph render``'s paths), copying it into the log at the end; returns it ("" otherwise).
    """
    logs = run_dir / "logs"
    logs.mkdir(parents=True, exist_ok=True)
    log = logs / f"{name}.log"
    # default one single-threaded process per core (python-stack.md: oversubscription)
    env = {**os.environ, "NUMBA_NUM_THREADS": str(threads), "OMP_NUM_THREADS": str(threads)}
    t0 = time.perf_counter()
    with open(log, "w", encoding="utf-8") as fh:
        fh.write(f"$ {' '.join(map(str, cmd))}\n")
        fh.flush()
        try:
            proc = subprocess.Popen(cmd, stdout=subprocess.PIPE if capture else fh,
                                    stderr=fh, text=True, env=env)
        except OSError as exc:
            raise RunnerError(f"{name}: cannot start {cmd[0]!r} ({exc})") from None
        try:
            stdout, _ = proc.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.communicate()
            raise RunnerError(f"{name}: no result after {timeout:g} s (timeout_s); see {log}"
                              ) from None
        except BaseException:
            proc.kill()
            proc.communicate()
            raise
        if capture and stdout:
            fh.write(stdout)
    timings[f"{name}_s"] = time.perf_counter() - t0
    if proc.returncode != 0:
        text = log.read_text(encoding="utf-8", errors="replace").strip().splitlines()[1:]
        tail = text[-3:]
        raise RunnerError(f"{name} exited with status {proc.returncode}: {' | '.join(tail)} "
                          f"(log {log})")
    return stdout or ""


def check_run_finished(out_dir: Path) -> None:
    """The solver's ``run.json`` says ``finished`` (not stopped, interrupted or diverged)."""
    path = out_dir / "run.json"
    try:
        info = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise RunnerError(f"sphrun: cannot read {path} ({exc})") from None
    status = info.get("status") if isinstance(info, dict) else None
    if status != "finished":
        raise RunnerError(f"sphrun: {path} says status {status!r}, not 'finished'"
                          + (f": {info.get('message')}" if isinstance(info, dict)
                             and info.get("message") else ""))


def read_spillway_summary(path: Path) -> dict[str, Any]:
    """Means, standard deviations and standard errors (``KEY_sem``, batch means) of
    ``PREFIX_SpillwaySummary.csv`` (postproc.spillway), and the storage rate over q
    (``dV12_dt_over_q``) where the summary has it."""
    try:
        summ = pd.read_csv(path, sep=";")
    except (OSError, pd.errors.ParserError, pd.errors.EmptyDataError) as exc:
        raise RunnerError(f"{path}: cannot read the spillway summary ({exc})") from None
    by = summ.set_index("quantity")
    out: dict[str, Any] = {}
    for key in SUMMARY_KEYS:
        if key in by.index:
            out[key] = float(by.loc[key, "mean"])
            out[f"{key}_std"] = float(by.loc[key, "std"])
            if "sem" in by.columns:  # standard error of the window mean (batch means)
                out[f"{key}_sem"] = float(by.loc[key, "sem"])
    if "dV12/dt" in by.index and "normalised" in by.columns:
        out["dV12_dt_over_q"] = float(by.loc["dV12/dt", "normalised"])
    for col in ("t_start [s]", "t_end [s]"):
        if col in summ and len(summ):
            out[col.split()[0]] = float(summ[col].iloc[0])
    if "eta" not in out:
        raise RunnerError(f"{path}: no eta in the spillway summary (the spillway JSON needs "
                          "section1, section2 and crest_z)")
    return out


def template_params(params: dict[str, Any]) -> dict[str, str]:
    """The ``--set`` parameters of a run's template: renamed, runner keys left out, as text."""
    rename = params.get("rename", {})
    out = {}
    for key, value in params.items():
        if key in PIPELINE_KEYS:
            continue
        name = rename.get(key, key)
        if name is None:  # not a parameter of this template
            continue
        out[name] = str(value).lower() if isinstance(value, bool) else str(value)
    return out


def pipeline_check(runs: list[dict[str, Any]]) -> None:
    """Client-side check before anything is submitted: every run's template renders.

    Renders each run's template in memory (as ``stepsph render`` would, with the same text
    values) so that an unknown template or an impossible parameter is one error naming the
    run, not a failure of every run on the cluster. Skipped for runs with their own
    ``commands`` (another installation may have other templates).
    """
    import templates

    for run in runs:
        if "template" not in run:
            raise RunnerError("pipeline runner: parameter 'template' (the template to render) "
                              "is missing")
        if run.get("commands"):
            continue
        try:
            templates.render(run["template"], **template_params(run))
        except templates.TemplateError as exc:
            raise RunnerError(f"run {run.get('run_id')}: {exc}") from None


def pipeline_runner(params: dict[str, Any], run_dir: Path) -> dict[str, Any]:
    """render -> gencase -> sphrun -> measuretool -spillway, each as a subprocess.

    Parameters (besides the grid's ``N``, ``alpha``, ``q``)
    ----------
    template : str
        Template rendered by ``stepsph render`` (a parametric spillway template).
    rename : dict, optional
        Template parameter name of a grid axis, e.g. ``{"N": "steps", "alpha": "slope"}``;
        ``None`` (JSON ``null``) leaves that parameter out.
    spillway : str, optional
        The ``measuretool -spillway`` geometry; ``{case}`` is replaced by the rendered case
        folder. Default: the ``*Spillway*.json`` the template wrote next to its XML.
    timeout_s : float, optional
        Limit per stage.
    threads : int, optional
        NUMBA_NUM_THREADS of the stages (default 1: one single-threaded case per worker; more
        only with fewer workers than cores).
    commands, gencase_args, sphrun_args, measure_args : optional
        Stage command prefixes (see :data:`DEFAULT_COMMANDS`) and extra arguments.

    Every other parameter (``dp``, ``time_max``, ...) is passed as ``--set key=value`` to the
    template. Logs go to ``run_dir/logs/``; the case to ``case/``, the run to ``out/``, the
    measurements to ``measure/``. :func:`pipeline_check` is its client-side check.
    """
    run_dir = Path(run_dir)
    if "template" not in params:
        raise RunnerError("pipeline runner: parameter 'template' (the template to render) is "
                          "missing")
    cmds = {**DEFAULT_COMMANDS, **params.get("commands", {})}
    timeout = params.get("timeout_s")
    threads = int(params.get("threads", 1))
    timings: dict[str, float] = {}
    case_dir, out_dir, meas = run_dir / "case", run_dir / "out", run_dir / "measure"
    for old in (case_dir, out_dir, meas):  # a retry starts clean: no snapshot of an old attempt
        shutil.rmtree(old, ignore_errors=True)

    sets = []
    for name, value in template_params(params).items():
        sets += ["--set", f"{name}={value}"]
    stdout = _stage("render", [*cmds["render"], params["template"], "-o", str(case_dir), *sets],
                    run_dir, timeout, timings, threads, capture=True)
    lines = stdout.strip().splitlines()
    xml = Path(lines[-1].strip()) if lines else None
    if xml is None or not xml.is_file():
        raise RunnerError(f"render: no case file reported (stdout {stdout.strip()[-200:]!r})")
    if params.get("spillway"):
        spill = Path(str(params["spillway"]).replace("{case}", str(case_dir)))
    else:
        found = sorted(glob.glob(str(case_dir / "*Spillway*.json")))
        if not found:
            raise RunnerError(f"template {params['template']!r} wrote no {case_dir}/"
                              "*Spillway*.json geometry; give the 'spillway' parameter")
        spill = Path(found[0])
    if not spill.is_file():
        raise RunnerError(f"spillway geometry {spill} not found")
    _stage("gencase", [*cmds["gencase"], str(xml), str(out_dir), "-save:-all",
                       *params.get("gencase_args", [])], run_dir, timeout, timings, threads)
    _stage("sphrun", [*cmds["sphrun"], str(out_dir), "--quiet", *params.get("sphrun_args", [])],
           run_dir, timeout, timings, threads)
    check_run_finished(out_dir)
    _stage("measuretool", [*cmds["measuretool"], str(out_dir), "-spillway", str(spill),
                           "-savecsv", str(meas / "Sweep"), "-quiet",
                           *params.get("measure_args", [])], run_dir, timeout, timings, threads)
    result = read_spillway_summary(meas / "Sweep_SpillwaySummary.csv")
    result.update(timings)
    result.update(solver_cost(out_dir))
    return result


def solver_cost(out_dir: Path) -> dict[str, Any]:
    """What the run cost, from the solver's ``run.json``: ``solver_steps``, ``solver_cpu_s``
    (CPU seconds of the solver process), ``solver_particles`` (at the start); empty where the
    file lacks them."""
    try:
        info = json.loads((Path(out_dir) / "run.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}
    keys = {"steps": "solver_steps", "cpu_s": "solver_cpu_s", "particles": "solver_particles"}
    return {new: info[old] for old, new in keys.items()
            if isinstance(info, dict) and isinstance(info.get(old), int | float)}


pipeline_runner.check = pipeline_check  # type: ignore[attr-defined]
