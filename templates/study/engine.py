"""Run a sweep on Dask distributed: one task per run, resumable, results on disk.

* The client prepares every run folder (``params.json``), skips the runs whose
  ``result.json`` exists, and maps :func:`execute_run` over the others.
* Each task runs the runner on a worker and writes ``result.json`` atomically itself, so a
  finished run is on disk the moment it finishes, whatever happens later to the worker, the
  scheduler or the client. ``results.csv`` is rebuilt from the run folders at the end (also
  after an error or Ctrl-C) and by ``stepsph sweep SWEEP --table``.
* A run that raises is retried ``retries`` times (Dask task retries); a run whose worker dies
  is rescheduled by the scheduler up to ``allowed_failures`` times
  (``distributed.scheduler.allowed-failures``) and then reported as failed. Failed runs keep
  an ``error.json`` and are run again by the next launch.
* Default cluster: a LocalCluster with one single-threaded worker process per core
  (``threads_per_worker=1``, ``NUMBA_NUM_THREADS=1``; python-stack.md: oversubscription).
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import logging
import os
import socket
import sys
import time
import traceback
import uuid
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from templates.study.grid import SweepSpec
from templates.study.runners import resolve_runner
from templates.study.store import (
    ATTEMPTS,
    ERROR,
    RESULT,
    is_finished,
    prepare_run,
    read_result,
    rebuild_table,
    run_dir,
    write_json,
)
from xmlcase.processes import same_process_alive, start_ticks

WORKER_ENV = {"NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
              "OPENBLAS_NUM_THREADS": "1"}


def _now() -> str:
    return _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")


def execute_run(runner: str, params: dict[str, Any], rdir: str) -> dict[str, Any]:
    """Worker side: run one case and write its ``result.json`` atomically.

    Returns the existing record without running if ``result.json`` is already there. Appends a
    line to ``attempts.log`` first (so retries and rescheduled runs are visible), writes
    ``error.json`` and re-raises on failure.
    """
    for k, v in WORKER_ENV.items():  # for the stage subprocesses; the worker got them at spawn
        os.environ.setdefault(k, v)
    path = Path(rdir)
    path.mkdir(parents=True, exist_ok=True)
    done = read_result(path)
    if done is not None:
        # finished already: Dask recomputes a future whose result was held by a worker that
        # died, and a task may have been submitted by two launches; never run a case twice
        return done
    host, pid = socket.gethostname(), os.getpid()
    try:
        from distributed import get_worker

        worker = get_worker().address
    except (ImportError, ValueError):
        worker = "local"
    started = _now()
    with open(path / ATTEMPTS, "a", encoding="utf-8") as fh:
        fh.write(f"{started} host={host} pid={pid} worker={worker}\n")
    t0 = time.perf_counter()
    try:
        fn = resolve_runner(runner)
        result = fn(dict(params), path)
        if not isinstance(result, dict):
            raise TypeError(f"runner {runner!r} returned {type(result).__name__}, expected dict")
    except BaseException as exc:
        write_json(path / ERROR, {"run_id": params.get("run_id"), "error": f"{type(exc).__name__}:"
                                  f" {exc}", "traceback": traceback.format_exc(),
                                  "host": host, "pid": pid, "time": _now()})
        raise
    record = {
        "run_id": params.get("run_id"),
        "status": "ok",
        "params": params,
        "result": result,
        "meta": {"runner": runner, "wall_s": time.perf_counter() - t0, "host": host,
                 "pid": pid, "worker": worker, "started": started, "finished": _now(),
                 "numba_threads": os.environ.get("NUMBA_NUM_THREADS")},
    }
    write_json(path / RESULT, record)
    with contextlib.suppress(FileNotFoundError):
        (path / ERROR).unlink()
    return record


@dataclass
class SweepReport:
    """What a launch did."""

    total: int
    skipped: int
    done: int = 0
    failed: dict[str, str] = field(default_factory=dict)
    table: Path | None = None
    wall_s: float = 0.0

    @property
    def complete(self) -> bool:
        return self.skipped + self.done == self.total


@contextlib.contextmanager
def open_client(scheduler: str | None = None, n_workers: int | None = None,
                allowed_failures: int | None = None, connect_timeout: float = 20.0):
    """A Dask client on ``scheduler`` (address or scheduler-file path) or a new LocalCluster.

    The LocalCluster has ``n_workers`` (default: the number of cores) single-threaded worker
    processes started with :data:`WORKER_ENV`.
    """
    import dask
    from distributed import Client, LocalCluster

    cfg = {} if allowed_failures is None else {"distributed.scheduler.allowed-failures":
                                               int(allowed_failures)}
    with dask.config.set(cfg):
        if scheduler:
            from templates.study.grid import SpecError

            try:
                if scheduler.endswith(".json"):
                    if not Path(scheduler).is_file():
                        raise SpecError(f"--scheduler {scheduler}: scheduler file not found")
                    client = Client(scheduler_file=scheduler, timeout=connect_timeout)
                else:
                    client = Client(scheduler, timeout=connect_timeout)
            except (OSError, ValueError) as exc:
                if isinstance(exc, SpecError):
                    raise
                raise SpecError(f"--scheduler {scheduler}: cannot connect "
                                f"({type(exc).__name__}: {exc})") from None
            try:
                yield client
            finally:
                client.close()
            return
        n = n_workers or os.cpu_count() or 1
        # CRITICAL: a failing run is reported once by the engine (error.json, summary), not
        # by every worker's log
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                               dashboard_address=None, silence_logs=logging.CRITICAL,
                               env=dict(WORKER_ENV))
        client = Client(cluster)
        try:
            yield client
        finally:
            client.close()
            cluster.close()


def run_sweep(
    spec: SweepSpec,
    sweep_dir: str | os.PathLike,
    *,
    scheduler: str | None = None,
    n_workers: int | None = None,
    client: Any = None,
    allowed_failures: int | None = None,
    progress: bool = True,
    only: list[str] | None = None,
) -> SweepReport:
    """Run every unfinished run of ``spec`` under ``sweep_dir`` and rebuild the table.

    Parameters
    ----------
    spec : SweepSpec
        Grid, runner, retries and shared parameters.
    sweep_dir : path
        The sweep folder (created); finished runs in it are skipped.
    scheduler : str, optional
        Address (``tcp://host:8786``) or scheduler-file of a running Dask scheduler; default a
        new LocalCluster of ``n_workers`` processes.
    client : distributed.Client, optional
        Use this client (and its cluster) instead.
    allowed_failures : int, optional
        Worker deaths a run may cause before it is reported as failed (Dask default 3).
    progress : bool
        Show a tqdm progress bar on stderr.
    only : list of str, optional
        Run ids to run (the others are left as they are).

    Raises
    ------
    templates.study.store.StoreError
        A finished run in the folder was made with other parameters, or another client holds
        the folder's lock.
    templates.study.runners.RunnerError
        Unknown runner, or its ``check`` refused a run (nothing is written then).
    """
    t0 = time.perf_counter()
    root = Path(sweep_dir)
    root.mkdir(parents=True, exist_ok=True)
    with folder_lock(root):
        return _run_locked(spec, root, t0, scheduler, n_workers, client, allowed_failures,
                           progress, only)


@contextlib.contextmanager
def folder_lock(root: Path, say=None):
    """``SWEEP/sweep.lock`` (host, pid, start time): one client per sweep folder at a time.

    A lock left by a process of this host that is gone (a client killed by SIGKILL, e.g. at a
    batch system's wall-time limit; a pid now used by another process) is taken over, saying
    so through ``say`` (default: stderr); a lock from another host is respected (delete it by
    hand if that client is gone).
    """
    from templates.study.store import StoreError

    if say is None:
        def say(text: str) -> None:
            print(text, file=sys.stderr, flush=True)

    lock = root / "sweep.lock"
    ticks = start_ticks(os.getpid())
    me = f"{socket.gethostname()} {os.getpid()}" + (f" {ticks}" if ticks is not None else "")
    for _ in range(3):
        try:
            fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
        except FileExistsError:
            try:
                text = lock.read_text(encoding="utf-8", errors="replace")
                written = lock.stat().st_mtime
            except FileNotFoundError:
                continue  # released between the two calls
            host, pid, their_ticks = _parse_lock(text)
            if host == socket.gethostname() and not same_process_alive(pid, their_ticks,
                                                                      written):
                with contextlib.suppress(FileNotFoundError):
                    lock.unlink()
                say(f"stepsph sweep: {lock}: taking over the lock of sweep pid {pid} on this "
                    "host, which is no longer running")
                continue
            who = f"{host} pid {pid}" if host else f"unreadable lock {text.strip()[:40]!r}"
            raise StoreError(f"{lock}: another sweep ({who}) is running on this folder; wait "
                             "for it or delete the lock if it is gone") from None
        with os.fdopen(fd, "w") as fh:
            fh.write(me + "\n")
        break
    else:
        raise StoreError(f"{lock}: cannot take the lock (it keeps changing); is another sweep "
                         "starting on this folder?")
    try:
        yield
    finally:
        with contextlib.suppress(FileNotFoundError):
            if lock.read_text().strip() == me:
                lock.unlink()


def _parse_lock(text: str) -> tuple[str, int, int | None]:
    """(host, pid, start ticks or None) of a lock file; ("", 0, None) if it is not one."""
    parts = text.split()
    try:
        host, pid = parts[0], int(parts[1])
        ticks = int(parts[2]) if len(parts) > 2 else None
    except (IndexError, ValueError):
        return "", 0, None
    return host, pid, ticks


def _run_locked(spec, root, t0, scheduler, n_workers, client, allowed_failures, progress, only
                ) -> SweepReport:
    runs = spec.runs()
    if only is not None:
        unknown = sorted(set(only) - {r["run_id"] for r in runs})
        if unknown:
            from templates.study.grid import SpecError

            raise SpecError(f"--only: {unknown} are not runs of this grid")
        runs = [r for r in runs if r["run_id"] in set(only)]
    # every check before anything is written: a bad request leaves the folder as it was
    fn = resolve_runner(spec.runner)
    todo = [r for r in runs if not is_finished(run_dir(root, r["run_id"]), r)]
    if todo and callable(getattr(fn, "check", None)):
        fn.check(todo)
    write_json(root / "sweep.json", {**spec.to_dict(), "launched": _now()})
    for r in todo:
        prepare_run(run_dir(root, r["run_id"]), r)
    report = SweepReport(total=len(runs), skipped=len(runs) - len(todo))
    try:
        if todo:
            ctx = contextlib.nullcontext(client) if client is not None else open_client(
                scheduler, n_workers, allowed_failures)
            with ctx as cl:
                _submit_and_wait(cl, spec, root, todo, report, progress)
    finally:
        report.table = rebuild_table(root)
        report.wall_s = time.perf_counter() - t0
    return report


def _submit_and_wait(client, spec: SweepSpec, root: Path, todo: list[dict[str, Any]],
                     report: SweepReport, progress: bool) -> None:
    from asyncio import CancelledError

    from distributed import as_completed

    tag = uuid.uuid4().hex[:8]
    keys = [f"stepsph-{r['run_id']}-{tag}" for r in todo]
    futures = client.map(execute_run, [spec.runner] * len(todo), todo,
                         [str(run_dir(root, r["run_id"])) for r in todo],
                         key=keys, retries=spec.retries, pure=False)
    ids = dict(zip(keys, (r["run_id"] for r in todo), strict=True))
    bar = _progress_bar(len(todo), report.skipped, progress)
    try:
        for fut in as_completed(futures):
            rid = ids[fut.key]
            try:
                fut.result()
                report.done += 1
            except (Exception, CancelledError) as exc:  # failed after its retries, or the
                # scheduler lost it (a cancelled future is a BaseException): record, go on
                if read_result(run_dir(root, rid)) is not None:
                    # the run finished and wrote its result, but its worker died before the
                    # scheduler heard of it: the file is what counts
                    report.done += 1
                else:
                    report.failed[rid] = f"{type(exc).__name__}: {exc}"
                    if bar is not None:
                        bar.write(f"stepsph sweep: {rid} failed: {report.failed[rid]}")
            fut.release()  # its record is on disk: let the cluster forget it
            if bar is not None:
                bar.update(1)
                bar.set_postfix(failed=len(report.failed))
    finally:
        if bar is not None:
            bar.close()
        for fut in futures:
            fut.release()


def _progress_bar(n: int, skipped: int, enabled: bool):
    if not enabled:
        return None
    try:
        from tqdm import tqdm
    except ImportError:  # the study extra brings tqdm; without it, one line per run
        return _LineProgress(n)
    return tqdm(total=n, desc=f"sweep ({skipped} done before)", unit="run", file=sys.stderr,
                dynamic_ncols=True)


class _LineProgress:
    """Minimal stand-in for a tqdm bar: ``k/n runs`` lines on stderr."""

    def __init__(self, n: int) -> None:
        self.n, self.k, self.postfix = n, 0, {}

    def update(self, k: int) -> None:
        self.k += k
        extra = "".join(f", {a} {b}" for a, b in self.postfix.items())
        print(f"stepsph sweep: {self.k}/{self.n} runs{extra}", file=sys.stderr, flush=True)

    def set_postfix(self, **kw) -> None:
        self.postfix = kw

    def write(self, text: str) -> None:
        print(text, file=sys.stderr, flush=True)

    def close(self) -> None:
        pass
