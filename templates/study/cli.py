"""``stepsph sweep SWEEP [options]``: run a parametric grid on Dask distributed.

Without a specification or overrides, a folder that holds a ``sweep.json`` resumes that
specification; otherwise the default grid of method.md section 3 (288 runs, pipeline runner)
is used with the options applied over it. Exit status: 0 every run finished, 1 some runs
failed after their retries (run the command again to retry them), 2 bad input (one line
naming the file or option), 130 interrupted (finished runs are kept).
"""

from __future__ import annotations

import argparse
import importlib
import json
import sys
from collections.abc import Sequence
from pathlib import Path

from templates.study.grid import (
    SpecError,
    SweepSpec,
    load_spec,
    parse_list,
    parse_value,
    spec_from_dict,
)
from templates.study.runners import RunnerError
from templates.study.store import StoreError, collect, rebuild_table, run_dir
from xmlcase.cliexit import fail
from xmlcase.fileio import read_text


def build_parser(prog: str = "stepsph sweep") -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog=prog, description="Run a grid of N x alpha x q cases on Dask distributed; "
                "resumable (finished runs are skipped). Results: SWEEP/results.csv.")
    p.add_argument("sweep", help="sweep folder (runs in SWEEP/runs/<run_id>/)")
    p.add_argument("--spec", help="grid specification, .toml or .json (see docs/study.md)")
    p.add_argument("--N", dest="n_list", metavar="LIST", help="step counts, e.g. 30,60")
    p.add_argument("--alpha", metavar="LIST", help="slopes [deg], e.g. 21.8,45")
    p.add_argument("--q", metavar="LIST", help="unit discharges [m^2/s], e.g. 0.1188,0.2448")
    p.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE",
                   help="shared run parameter (repeatable; JSON literal or text), e.g. dp=0.02")
    p.add_argument("--runner", help="runner: pipeline, synthetic or package.module:function")
    p.add_argument("--retries", type=int, help="re-runs of a run that raised (default 2)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="address or scheduler-file of a running Dask scheduler (default: a "
                   "LocalCluster)")
    p.add_argument("--workers", type=int, help="LocalCluster worker processes (default: cores)")
    p.add_argument("--allowed-failures", type=int,
                   help="worker deaths a run may cause before it counts as failed (default 3)")
    p.add_argument("--only", metavar="IDS", help="comma-separated run ids to run")
    p.add_argument("--dry-run", action="store_true", help="list the runs and their state")
    p.add_argument("--table", action="store_true",
                   help="only rebuild SWEEP/results.csv from the run folders")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    return p


def require_study_extra() -> None:
    """Name the ``study`` extra when Dask is not installed (instead of an import traceback)."""
    missing = []
    for module in ("dask", "distributed"):
        try:
            importlib.import_module(module)
        except ImportError:
            missing.append(module)
    if missing:
        raise SpecError(f"stepsph sweep runs on Dask, which is not installed (no module "
                        f"{' or '.join(repr(m) for m in missing)}): install the study extra, "
                        "pip install 'stepsph[study]'")


def build_spec(args: argparse.Namespace) -> tuple[SweepSpec, str]:
    """The specification from the file / saved sweep.json / defaults plus the options."""
    saved = Path(args.sweep) / "sweep.json"
    overrides = any(v is not None for v in (args.n_list, args.alpha, args.q, args.runner,
                                            args.retries)) or bool(args.sets)
    if args.spec:
        spec, origin = load_spec(args.spec), args.spec
    elif saved.is_file() and not overrides:
        try:
            raw = json.loads(read_text(saved, SpecError))
        except json.JSONDecodeError as exc:
            raise SpecError(f"{saved}:{exc.lineno}: invalid JSON ({exc.msg})") from None
        if not isinstance(raw, dict):
            raise SpecError(f"{saved}: expected a JSON object (the sweep specification)")
        raw.pop("launched", None)
        spec, origin = spec_from_dict(raw, str(saved)), f"{saved} (resumed)"
    else:
        spec = SweepSpec()
        origin = "default grid (method.md section 3)" + (" with the options" if overrides
                                                           else "")
    d = spec.to_dict()
    if args.n_list is not None:
        d["grid"]["N"] = parse_list(args.n_list, "N")
    if args.alpha is not None:
        d["grid"]["alpha"] = parse_list(args.alpha, "alpha")
    if args.q is not None:
        d["grid"]["q"] = parse_list(args.q, "q")
    for item in args.sets:
        key, eq, value = item.partition("=")
        if not eq or not key.strip():
            raise SpecError(f"--set {item!r}: expected KEY=VALUE")
        d["params"][key.strip()] = parse_value(value)
    if args.runner is not None:
        d["runner"] = args.runner
    if args.retries is not None:
        d["retries"] = args.retries
    return spec_from_dict(d, "options"), origin


def main_sweep(argv: Sequence[str] | None = None, prog: str = "stepsph sweep") -> int:
    """Entry point of ``stepsph sweep``; returns the exit status (see the module docstring)."""
    args = build_parser(prog).parse_args(sys.argv[1:] if argv is None else list(argv))
    root = Path(args.sweep)
    try:
        if args.table:
            path = rebuild_table(root)
            table = collect(root)
            print(f"{prog}: {len(table)} runs, {int((table['status'] == 'ok').sum())} finished; "
                  f"wrote {path}")
            return 0
        spec, origin = build_spec(args)
        if args.workers is not None and args.workers < 1:
            raise SpecError(f"--workers {args.workers}: expected >= 1")
        if args.scheduler and args.workers is not None:
            raise SpecError("--workers sizes the LocalCluster a sweep starts; with --scheduler "
                            "the running cluster's workers are used: drop one of them")
        if args.scheduler and args.allowed_failures is not None:
            raise SpecError("--allowed-failures is a setting of the scheduler, fixed when it "
                            "started: start it with DASK_DISTRIBUTED__SCHEDULER__ALLOWED_"
                            "FAILURES=N instead, or drop --scheduler")
        if args.allowed_failures is not None and args.allowed_failures < 0:
            raise SpecError(f"--allowed-failures {args.allowed_failures}: expected >= 0")
        only = [s.strip() for s in args.only.split(",") if s.strip()] if args.only else None
        if args.dry_run:
            from templates.study.store import read_result

            runs = spec.runs()
            done = sum(read_result(run_dir(root, r["run_id"])) is not None for r in runs)
            print(f"{prog}: {origin}: {spec.size} runs ({len(spec.N)} N x {len(spec.alpha)} "
                  f"alpha x {len(spec.q)} q), runner {spec.runner}, {done} finished")
            for r in runs:
                state = "done" if read_result(run_dir(root, r["run_id"])) else "todo"
                print(f"  {r['run_id']}  {state}")
            return 0
        require_study_extra()
        print(f"{prog}: {origin}: {spec.size} runs, runner {spec.runner}", file=sys.stderr)
        from templates.study.engine import run_sweep

        report = run_sweep(spec, root, scheduler=args.scheduler, n_workers=args.workers,
                           allowed_failures=args.allowed_failures,
                           progress=not args.no_progress, only=only)
    except (SpecError, StoreError, RunnerError) as exc:
        return fail(prog, exc)
    except OSError as exc:
        return fail(prog, f"{exc.filename or root}: {exc.strerror or exc}")
    except KeyboardInterrupt:
        print(f"{prog}: interrupted; finished runs are kept, run again to continue",
              file=sys.stderr)
        return 130
    except Exception as exc:  # noqa: BLE001 - the promise is one line, no traceback
        return fail(prog, f"{type(exc).__name__}: {exc}", 1, internal=True)
    print(f"{prog}: {report.done} run(s) done, {report.skipped} already finished, "
          f"{len(report.failed)} failed, in {report.wall_s:.1f} s; table {report.table}")
    for rid, err in report.failed.items():
        print(f"{prog}: failed {rid}: {err} (see {run_dir(root, rid)}/error.json)",
              file=sys.stderr)
    return 1 if report.failed else 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main_sweep())
