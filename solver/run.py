"""The run loop: steps, output schedule, run logs, exclusions, divergence and restart.

``run_case(outdir, ...)`` runs a case that ``gencase`` wrote into ``outdir`` and returns the
run summary (also written to ``outdir/run.json``).
"""

from __future__ import annotations

import json
import math
import os
import resource
import signal
import socket
import sys
import threading
import time
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from solver import snapshot as snap_io
from solver.assemble import make_stepper
from solver.config import RunConfig
from solver.layout import DIVERGED_BOUNDARY, OUT_REASONS
from solver.runfolder import (
    RunExistsError,
    check_not_running,
    earlier_run,
    pick_restart,
    remove_earlier_run,
    set_aside_later,
)
from solver.runlog import RunLog, trim_logs
from solver.state import State, internal_axes, make_state, scratch_copy
from solver.terms import tait_pressure
from solver.threads import ThreadGovernor
from solver.threads import policy as threads_policy
from xmlcase.fileio import ChunkedArray, atomic_write_text
from xmlcase.processes import start_ticks


class DivergenceError(RuntimeError):
    """The simulation produced non-finite values or a runaway density."""


def _versions() -> dict[str, str]:
    from importlib import metadata

    import numba

    try:
        stepsph_version = metadata.version("stepsph")
    except metadata.PackageNotFoundError:  # pragma: no cover - source tree without install
        stepsph_version = "0+unknown"
    return {"stepsph": stepsph_version, "numpy": np.__version__, "numba": numba.__version__}


class NoZoneReport:
    """What the run loop writes about inlet/outlet zones in a case without them: nothing.

    The null counterpart of ``solver.inflow.ZoneReport``; :func:`zone_report` picks one, so
    the run loop never asks whether a case has zones (and a case without them never imports
    ``solver.inflow``).
    """

    def csv_header(self, st: State) -> list[str]:
        """No Run.csv columns."""
        return []

    def csv_values(self, st: State) -> list[int]:
        """No Run.csv values."""
        return []

    def part_suffix(self, st: State) -> str:
        """Nothing after a Part line."""
        return ""

    def restart_arrays(self, st: State) -> dict[str, np.ndarray]:
        """No zone arrays to restart from."""
        return {}

    def snapshot_meta(self, st: State) -> dict:
        """No zone balance."""
        return {}

    def fluid_change(self, st: State) -> int:
        """No fluid comes in or leaves through zones."""
        return 0

    def drain_log(self, st: State) -> list[str]:
        """No zone messages."""
        return []

    def run_summary(self, st: State, sync_host: Any) -> dict:
        """No ``inout`` entry in run.json."""
        return {}


NO_ZONE_REPORT = NoZoneReport()


def zone_report(st: State) -> Any:
    """``solver.inflow.ZoneReport`` for a state with zones, else :data:`NO_ZONE_REPORT`."""
    if st.zones is None:
        return NO_ZONE_REPORT
    from solver.inflow import ZoneReport

    return ZoneReport()


def _xyz_rows(values: np.ndarray, axes: list[int], fill_y: float):
    """``fill(start, stop)`` of a :class:`ChunkedArray`: rows of the solver's (n, dim) array
    as (rows, 3) x, y, z, with ``fill_y`` as y in 2-D."""

    def rows(start: int, stop: int) -> np.ndarray:
        out = np.empty((stop - start, 3))
        out[:, 1] = fill_y
        out[:, axes] = values[start:stop]
        return out

    return rows


def snapshot_of(st: State, part: int, zones: Any) -> snap_io.Snapshot:
    """The current state as a snapshot (active particles in their current order); ``zones``
    (:func:`zone_report` of the run) adds the zones' restart arrays and balance."""
    cfg = st.cfg
    f = cfg.features
    n = st.n
    a = st.arrays
    axes = internal_axes(f.dim)
    rho = a["rho"][:n]
    phase = a["phase"][:n] if "phase" in a else None
    # The file's (n, 3) positions and velocities and the pressures are made a block at a
    # time as the snapshot is written (ChunkedArray), not whole: at 1 M particles the whole
    # arrays were 90 MiB above the stepping state, the run's peak memory. The snapshot is
    # written before the state steps again (write_part), so the blocks see this state.
    pos = ChunkedArray((n, 3), np.float64, _xyz_rows(a["pos"], axes, cfg.data2d_posy))
    vel = ChunkedArray((n, 3), np.float32, _xyz_rows(a["vel"], axes, 0.0))
    if phase is not None:
        from solver.multiphase import pressure

        def press_rows(start: int, stop: int) -> np.ndarray:
            return pressure(rho[start:stop], phase[start:stop], cfg)
    else:
        def press_rows(start: int, stop: int) -> np.ndarray:
            return tait_pressure(rho[start:stop].astype(np.float64, copy=False), cfg.b,
                                 1.0 / cfg.rhop0, cfg.gamma)
    press = ChunkedArray((n,), np.float32, press_rows)
    # Views, not copies: the snapshot is written before the state steps again (write_part),
    # and at 1 M particles copies would add 56 bytes per particle to the run's peak memory.
    restart = {
        "vel": a["vel"][:n],
        "rho": rho,
        "mass": a["mass"][:n],
        "counters": np.array([st.step, st.verlet_counter, st.n_out, st.dt_clamped],
                             dtype=np.int64),
        "dt_pre": np.array(st.dt_pre, dtype=np.float64),
    }
    for key in ("vel_m1", "rho_m1"):
        if key in a:
            restart[key] = a[key][:n]
    restart.update(zones.restart_arrays(st))
    meta = {
        "case": cfg.name,
        "dim": f.dim,
        "data2d_posy": cfg.data2d_posy,
        "dp": cfg.dp,
        "h": cfg.h,
        "rhop0": cfg.rhop0,
        "gamma": cfg.gamma,
        "b": cfg.b,
        "c0": cfg.c0,
        "gravity": list(cfg.gravity),
        "kernel": f.kernel.name.lower(),
        "part": part,
        "features": f.as_dict(),
        "constants": cfg.as_dict(),
        "versions": _versions(),
        "particles_out": st.n_out,
    }
    meta.update(zones.snapshot_meta(st))
    return snap_io.Snapshot(time=st.time, step=st.step, pos=pos, vel=vel, rho=rho, press=press,
                            mass=a["mass"][:n], ptype=a["ptype"][:n], mk=a["mk"][:n],
                            idp=a["idp"][:n], meta=meta, restart=restart, phase=phase)


def state_from_snapshot(cfg: RunConfig, snap: snap_io.Snapshot) -> State:
    """Rebuild the exact state a snapshot was written from (needs its ``restart_*`` arrays)."""
    r = snap.restart
    needed = {"vel", "rho", "mass", "counters", "dt_pre"}
    if cfg.features.integrator.name == "VERLET":
        needed |= {"vel_m1", "rho_m1"}
    missing = needed - set(r)
    if missing:
        raise snap_io.SnapshotError(f"snapshot lacks restart arrays {sorted(missing)}")
    axes = internal_axes(cfg.dim)
    vel3 = np.zeros((snap.n, 3))
    vel3[:, axes] = r["vel"]
    if cfg.features.two_phase is not None and snap.phase is None:
        raise snap_io.SnapshotError("snapshot of a two-phase run lacks the phase array")
    st = make_state(cfg, snap.pos, vel3, r["rho"], r["mass"], snap.ptype, snap.mk, snap.idp,
                    phase=snap.phase)
    st.arrays["vel"][:] = r["vel"]
    if "vel_m1" in st.arrays:
        st.arrays["vel_m1"][:] = r["vel_m1"]
        st.arrays["rho_m1"][:] = r["rho_m1"]
    st.time = snap.time
    st.step, st.verlet_counter, st.n_out, st.dt_clamped = (int(v) for v in r["counters"])
    st.dt_pre = float(np.ravel(r["dt_pre"])[0])
    if cfg.features.inflow is not None:
        from solver import inflow

        if "zone" not in r:
            raise snap_io.SnapshotError("snapshot of a run with inout zones lacks restart_zone")
        inflow.attach(st, r["zone"], r)
    return st


def _record_out(st: State, log: RunLog) -> int:
    """Append newly excluded particles to the PartOut rows; return how many."""
    a = st.arrays
    idx = np.flatnonzero(a["outflag"][:st.n])
    axes = internal_axes(st.cfg.dim)
    for i in idx:
        p = np.zeros(3)
        v = np.zeros(3)
        p[axes] = a["pos"][i]
        v[axes] = a["vel"][i]
        if st.cfg.dim == 2:
            p[1] = st.cfg.data2d_posy
        log.partout.append([repr(st.time), int(a["idp"][i]), *map(float, p), *map(float, v),
                            float(a["rho"][i]), OUT_REASONS.get(int(a["outflag"][i]), "?")])
    st.n_out += len(idx)
    return len(idx)


def _divergence_message(st: State, bad: int) -> str:
    a = st.arrays
    axes = internal_axes(st.cfg.dim)
    p = np.full(3, st.cfg.data2d_posy)
    p[axes] = a["pos"][bad]
    kind = "fluid" if a["ptype"][bad] == 1 else "boundary"
    if a["outflag"][bad] == DIVERGED_BOUNDARY:
        check = (f"boundary density {float(a['rho'][bad]):.6g} above RhopOutMax "
                 f"{st.cfg.rhop_out_max:g}")
        # Fluid is being driven into the wall faster than the wall pressure can build up.
        hint = ("reduce CFLNumber (e.g. to 0.1), switch density diffusion on (DensityDT 2, "
                "DensityDTvalue 0.1) or refine dp so the wall is at least 2h thick")
    else:
        check = "non-finite position, velocity or density"
        hint = ("reduce CFLNumber (or DtFixed), switch density diffusion on (DensityDT 2) "
                "or raise the artificial viscosity (Visco); a coarse dp makes this more likely")
    clamped = (f"; dt was clamped to DtMin {st.dt_clamped} times (the time step collapsed "
               "before the blow-up)") if st.dt_clamped else ""
    return (f"simulation diverged at step {st.step}, t = {st.time:.9g} s: {kind} particle "
            f"id {int(a['idp'][bad])} at ({p[0]:.6g}, {p[1]:.6g}, {p[2]:.6g}): {check}"
            f"{clamped}; usually helps: {hint}")


def _fmt_s(s: float) -> str:
    if not math.isfinite(s):
        return "?"
    s = int(s)
    return f"{s // 3600:d}:{s // 60 % 60:02d}:{s % 60:02d}"


class RunInterrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM stopped the run; a last snapshot was written (``message`` says which).

    A ``KeyboardInterrupt`` so that a caller who does not look for it stops as on Ctrl-C.
    """

    def __init__(self, message: str, signum: int) -> None:
        super().__init__(message)
        self.message = message
        self.signum = signum


class RunFailed(RuntimeError):
    """The run stopped on an unexpected error (a full disk, a bug); the message names it and
    the last good snapshot. The original exception is its ``__cause__``."""


def next_output_time(t: float, time_out: float) -> float:
    """The first output time ``k * time_out`` (k integer) after ``t``.

    The schedule is anchored at t = 0, so a restart (from any time, with any TimeOut) goes on
    with the times an uninterrupted run with that TimeOut writes, and a step longer than
    TimeOut skips the outputs it jumped over instead of writing one per step to catch up.
    """
    k = math.floor(t / time_out) + 1
    while k * time_out <= t:  # t / time_out rounded down to just below an integer
        k += 1
    return k * time_out


class _StopRequest:
    """SIGINT/SIGTERM handler for the run loop: remembers the signal, the loop stops cleanly.

    A second signal gets the default behaviour (Ctrl-C twice stops at once). Handlers can only
    be installed from the main thread; elsewhere the loop runs without them.
    """

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self) -> None:
        self.signum: int | None = None
        self.previous: dict[int, Any] = {}

    def _handle(self, signum: int, frame: Any) -> None:
        self.signum = signum
        for sig, old in self.previous.items():
            signal.signal(sig, old)

    def __enter__(self) -> _StopRequest:
        if threading.current_thread() is threading.main_thread():
            for sig in self.SIGNALS:
                self.previous[sig] = signal.getsignal(sig)
                signal.signal(sig, self._handle)
        return self

    def __exit__(self, *exc: object) -> None:
        for sig, old in self.previous.items():
            signal.signal(sig, old)


def _summary_base(st: State, status: str) -> dict[str, Any]:
    return {"case": st.cfg.name, "status": status, "host": socket.gethostname(),
            "pid": os.getpid(), "start_ticks": start_ticks(os.getpid())}


def _write_run_json(outdir: Path, summary: dict[str, Any], log: RunLog) -> None:
    """run.json, atomically; a failure (full disk) is reported, not raised over the real one."""
    try:
        atomic_write_text(outdir / "run.json", json.dumps(summary, indent=2) + "\n")
    except OSError as exc:
        log.log(f"warning: cannot write {outdir / 'run.json'}: {exc.strerror or exc}")


def _continue_hint(outdir: Path) -> str:
    return f"continue with: sphrun {outdir} --restart last"


def simulate(st: State, outdir: Path, part: int, log: RunLog, progress: TextIO | None = None,
             write_first: bool = True, max_steps: int | None = None,
             device: str = "cpu") -> dict[str, Any]:
    """Step ``st`` to TimeMax writing snapshots; return the run summary dict.

    ``part`` is the number of the snapshot describing ``st`` (0 at t = 0); it is written when
    ``write_first``. ``run.json`` says ``running`` while the loop runs and then ``finished``,
    ``stopped`` (``max_steps``), ``interrupted``, ``diverged`` or ``failed``.

    Raises
    ------
    DivergenceError
        Non-finite values, a runaway density or MinFluidStop (snapshots up to then are kept).
    RunInterrupted
        SIGINT or SIGTERM: the current state was written as a last snapshot first.
    RunFailed
        Any other error (e.g. no space left for a snapshot); the last good snapshot is kept.
    """
    cfg = st.cfg
    data = outdir / "data"
    data.mkdir(parents=True, exist_ok=True)
    n_start = st.n
    # Boundaries are never excluded, so the fluid at t = 0 is what is left plus what went out.
    n_fluid = int((st.ptype[:st.n] == 1).sum()) + st.n_out
    zones = zone_report(st)
    log.extra_header = zones.csv_header(st)
    step_start = st.step
    t_start = st.time
    status = "running"
    message = ""
    compile_s = 0.0
    stepper = None
    governor = None
    threads_asked = _threads()
    particle_steps = 0
    last_dt = 0.0
    # the snapshot a restart would continue from, and the step it describes
    last_good = snap_io.snapshot_path(data, part) if not write_first else None
    last_step = st.step if not write_first else -1
    tty = progress is not None and progress.isatty()
    stop = _StopRequest()
    wall0 = time.perf_counter()
    cpu0 = time.process_time()

    def write_part(k: int) -> None:
        nonlocal last_good, last_step
        path = snap_io.snapshot_path(data, k)
        stepper.sync_host(st)  # a GPU run copies its particles back for the snapshot
        snap_io.write_snapshot(path, snapshot_of(st, k, zones))
        last_good, last_step = path, st.step

    def kept() -> str:
        return (f"the last good snapshot is {last_good.relative_to(outdir)}" if last_good
                else "no snapshot was written")

    _write_run_json(outdir, {**_summary_base(st, status), "time_start": t_start,
                             "time_max": cfg.time_max, "first_part": part}, log)
    with stop:
        try:
            t0 = time.perf_counter()
            stepper = make_stepper(st, device=device)
            stepper.step(scratch_copy(st))  # compile (or load from cache) on a throw-away copy
            compile_s = time.perf_counter() - t0
            log.log(f"Kernels ready in {compile_s:.2f} s (compile or cache load) on "
                    f"{stepper.device_name}")
            if stepper.device_name == "cpu":
                # the slabs stay cut for the threads asked for: the same sums on fewer threads
                stepper.pair_work.threads = threads_asked
                if os.environ.get("STEPSPH_THREAD_GOVERNOR", "1") != "0":
                    governor = ThreadGovernor(threads_asked)
                if governor is not None and governor.current != threads_asked:
                    _log_threads(log, governor)
            if write_first:
                write_part(part)
                log.rows.append([part, repr(st.time), st.step, 0.0, st.n, st.n_out, 0.0]
                                + zones.csv_values(st))
                log.flush()
            next_out = next_output_time(st.time, cfg.time_out)
            wall0 = time.perf_counter()
            # CPU seconds of the process (all its threads): on a shared machine the wall time
            # depends on the other programs, the CPU time far less
            cpu0 = time.process_time()
            last_progress = wall0
            while st.time < cfg.time_max:
                if stop.signum is not None:
                    break
                if max_steps is not None and st.step - step_start >= max_steps:
                    status = "stopped"
                    break
                n_before = st.n
                res = stepper.step(st)
                particle_steps += n_before
                st.time += res.dt
                st.step += 1
                last_dt = res.dt
                if res.bad >= 0:
                    message = _divergence_message(st, res.bad)
                    status = "diverged"
                    raise DivergenceError(message)
                if res.n_new_out:
                    _record_out(st, log)
                    # The fluid a run should hold: the initial fluid plus what the zones'
                    # balance brought in and took out (solver.inflow.balance), without exclusions.
                    n_expect = n_fluid + zones.fluid_change(st)
                    if (cfg.min_fluid_stop > 0
                            and n_expect - st.n_out < cfg.min_fluid_stop * n_expect):
                        message = (f"fluid particles fell below MinFluidStop "
                                   f"({cfg.min_fluid_stop:g} of {n_expect}) at step {st.step}, "
                                   f"t = {st.time:.9g} s: {st.n_out} excluded (reasons in "
                                   f"data/PartOut.csv); usually helps: enlarge the simulation "
                                   f"domain if they left by position, switch density diffusion "
                                   f"on or reduce CFLNumber if by density (RhopOut)")
                        status = "diverged"
                        raise DivergenceError(message)
                if st.time >= next_out or st.time >= cfg.time_max:
                    part += 1
                    next_out = next_output_time(st.time, cfg.time_out)
                    write_part(part)
                    _log_part(st, log, zones, part, last_dt, time.perf_counter() - wall0)
                now = time.perf_counter()
                if governor is not None and governor.poll(now) is not None:
                    _log_threads(log, governor)
                if progress is not None and now - last_progress > (1.0 if tty else 10.0):
                    last_progress = now
                    _progress_line(st, progress, tty, now - wall0, step_start, t_start)
            if stop.signum is not None:
                if last_step != st.step:  # the state is between two steps: consistent
                    part += 1
                    write_part(part)
                    _log_part(st, log, zones, part, last_dt, time.perf_counter() - wall0)
                status = "interrupted"
                message = (f"interrupted by {signal.Signals(stop.signum).name} at step "
                           f"{st.step}, t = {st.time:.9g} s of {cfg.time_max:g} s; {kept()}; "
                           + _continue_hint(outdir))
            elif status == "running":
                status = "finished"
        except DivergenceError:
            message = f"{message}; {kept()}"
            raise
        except KeyboardInterrupt:
            # a second Ctrl-C (or no handler outside the main thread): no last snapshot
            status = "interrupted"
            message = (f"interrupted at step {st.step}, t = {st.time:.9g} s without a last "
                       f"snapshot; {kept()}; " + _continue_hint(outdir))
            raise RunInterrupted(message, int(signal.SIGINT)) from None
        except Exception as exc:
            status = "failed"
            what = (f"cannot write {exc.filename}: {exc.strerror}"
                    if isinstance(exc, OSError) and exc.filename and exc.strerror
                    else f"{type(exc).__name__}: {exc}")
            message = (f"failed at step {st.step}, t = {st.time:.9g} s: {what}; {kept()}"
                       + (f"; {_continue_hint(outdir)}" if last_good else ""))
            raise RunFailed(message) from exc
        finally:
            wall_s = time.perf_counter() - wall0
            if governor is not None:
                governed = governor.summary(time.perf_counter())
                governor.restore()  # the process goes on with the threads it had
            cpu_s = time.process_time() - cpu0
            if tty:
                print(file=progress, flush=True)
            steps = st.step - step_start
            summary = {
                **_summary_base(st, status),
                "message": message,
                "particles": n_start,
                "particles_end": st.n,
                "particles_out": st.n_out,
                "steps": steps,
                "steps_total": st.step,
                "time_start": t_start,
                "time_simulated": st.time,
                "time_max": cfg.time_max,
                "wall_s": wall_s,
                "cpu_s": cpu_s,
                "compile_s": compile_s,
                "particle_steps_per_s": particle_steps / wall_s if wall_s > 0 else 0.0,
                "steps_per_s": steps / wall_s if wall_s > 0 else 0.0,
                "dt_clamped_to_dtmin": st.dt_clamped,
                "peak_rss_bytes": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024,
                "threads": threads_asked,
                "threading": threads_policy(),
                "features": cfg.features.as_dict(),
                "last_part": part,
                "last_snapshot": str(last_good.relative_to(outdir)) if last_good else None,
                "device": stepper.device_name if stepper is not None else device,
            }
            if stepper is not None and stepper.device_name != "cpu":
                summary["device_bytes_per_particle"] = (stepper.device_bytes()
                                                        / max(st.n_alloc, 1))
            if governor is not None:
                summary["threads_governor"] = governed
            if stop.signum is not None:
                summary["signal"] = signal.Signals(stop.signum).name
            def sync_host() -> None:
                if stepper is not None and status != "failed":
                    stepper.sync_host(st)  # a GPU run's buffer counts (no last snapshot)

            summary.update(zones.run_summary(st, sync_host))
            summary["peak_rss_bytes_per_particle"] = summary["peak_rss_bytes"] / max(n_start, 1)
            state_bytes = sum(a.nbytes for a in st.arrays.values())
            state_bytes += sum(a.nbytes for a in st.work.values())
            summary["state_bytes_per_particle"] = state_bytes / max(st.n_alloc, 1)
            log.log(f"{status}: {steps} steps, t = {st.time:.6f} s, {wall_s:.2f} s wall, "
                    f"{summary['particle_steps_per_s'] / 1e6:.3f} M particle-steps/s"
                    + (f"; {message}" if message else ""))
            try:
                log.flush()
            except OSError as exc:
                if log.stream is not None:
                    print(f"warning: cannot append to the run logs: {exc.strerror or exc}",
                          file=log.stream, flush=True)
            _write_run_json(outdir, summary, log)
    if status == "interrupted":
        raise RunInterrupted(message, int(stop.signum or signal.SIGINT))
    return summary


def _log_part(st: State, log: RunLog, zones: Any, part: int, last_dt: float,
              wall: float) -> None:
    """The Run.csv row and Run.out line of snapshot ``part`` (appended to disk at once)."""
    log.rows.append([part, repr(st.time), st.step, last_dt, st.n, st.n_out, round(wall, 3)]
                    + zones.csv_values(st))
    for msg in zones.drain_log(st):
        log.log(msg)
    log.lines.append(f"Part_{part:04d}  t={st.time:.6f}  steps={st.step}  "
                     f"dt={last_dt:.3e}  np={st.n}  out={st.n_out}  "
                     f"wall={wall:.1f}s" + zones.part_suffix(st))
    log.flush()


def _progress_line(st: State, progress: TextIO, tty: bool, el: float, step_start: int,
                   t_start: float) -> None:
    cfg = st.cfg
    rate = (st.step - step_start) / el if el > 0 else 0.0
    done = (st.time - t_start) / max(cfg.time_max - t_start, 1e-300)
    eta = el * (1.0 - done) / done if done > 0 else math.inf
    line = (f"t={st.time:.4f}/{cfg.time_max:g} s  steps={st.step}  "
            f"{rate:.0f} steps/s  np={st.n}  out={st.n_out}  ETA {_fmt_s(eta)}")
    print(("\r" + line) if tty else line, end="" if tty else "\n", file=progress, flush=True)


def _log_threads(log: RunLog, governor: ThreadGovernor) -> None:
    others = governor.others()
    log.log(f"threads: the step runs on {governor.current} of {governor.requested} "
            f"({others:.0f} runnable thread{'s' if others != 1 else ''} of other processes "
            f"on {governor.cores} cores; solver.threads.ThreadGovernor)")


def _threads() -> int:
    import numba

    return int(numba.get_num_threads())


def find_case(outdir: Path) -> tuple[Path, Path]:
    """The resolved case XML and particle set file in a gencase output folder."""
    psets = sorted(outdir.glob("*.particles.npz"))
    if not psets:
        raise FileNotFoundError(f"{outdir}: no *.particles.npz (run gencase into this folder)")
    if len(psets) > 1:
        raise FileNotFoundError(f"{outdir}: several particle sets {[p.name for p in psets]}")
    name = psets[0].name[: -len(".particles.npz")]
    xml = outdir / f"{name}.xml"
    if not xml.is_file():
        raise FileNotFoundError(f"{xml}: resolved case file not found")
    return xml, psets[0]


def run_case(outdir: str | Path, overrides: dict[str, Any] | None = None,
             restart: str | int | None = None, threads: int | None = None,
             progress: TextIO | None = sys.stderr, stream: TextIO | None = sys.stdout,
             max_steps: int | None = None, overwrite: bool = False,
             device: str = "cpu") -> dict[str, Any]:
    """Run (or continue, with ``restart`` = ``"last"`` or a PART number) the case in ``outdir``.

    A folder that holds an earlier run (snapshots or run logs) is refused
    (:class:`RunExistsError`) unless ``restart`` continues it or ``overwrite`` deletes it.
    ``restart="last"`` continues from the last snapshot that reads, naming the ones that do
    not; the snapshots after the restart point are moved to ``data/superseded-<time>/``.
    """
    import numba

    from solver.config import ConfigError, config_from_case
    from xmlcase.case import load_case
    from xmlcase.particleset import ParticleSetError, read_particleset

    outdir = Path(outdir)
    if threads:
        numba.set_num_threads(max(1, min(int(threads), numba.config.NUMBA_NUM_THREADS)))
    if restart is not None and overwrite:
        raise RunExistsError("--restart and --overwrite exclude each other")
    xml, pset_path = find_case(outdir)
    case = load_case(xml)
    pset = read_particleset(pset_path)
    cfg = config_from_case(case, pset.pos, overrides)
    kinds = set(np.unique(pset.ptype).tolist()) - {0, 1}
    if cfg.features.inflow is not None:
        kinds -= {3}  # inlet/outlet buffers (solver.inflow)
    if cfg.features.motion:
        kinds -= {2}  # moving boundaries (solver.motion)
    if kinds:
        raise ConfigError(f"{pset_path}: particle types {sorted(kinds)} (moving boundaries, "
                          "inlet buffers) are not supported by the solver yet")
    if (pset.phase is not None) != (cfg.features.two_phase is not None):
        raise ConfigError(f"{pset_path}: a phase array needs a two-phase case (<phases> with an "
                          "air phase) and a two-phase case needs the phase array; run gencase "
                          "again")
    if device == "gpu":
        from solver.cuda_stepper import check_features, device_name

        check_features(cfg.features)
        device_name()  # no GPU: refused here, never run on the CPU instead
    check_not_running(outdir)
    log = RunLog(outdir, stream=stream)
    data = outdir / "data"
    if restart is None:
        found = earlier_run(outdir)
        if found and not overwrite:
            raise RunExistsError(
                f"{outdir}: holds an earlier run ({', '.join(found[:3])}"
                f"{', ...' if len(found) > 3 else ''}); continue it with --restart last or "
                "delete it with --overwrite")
        st = make_state(cfg, pset.pos, pset.vel, pset.rho, pset.mass, pset.ptype, pset.mk,
                        pset.idp, phase=pset.phase)
        if cfg.features.inflow is not None:
            from solver import inflow

            try:
                inflow.attach(st, pset.zone)
            except ValueError as exc:
                raise ParticleSetError(f"{pset_path}: {exc}; run gencase again") from None
        if overwrite:
            remove_earlier_run(outdir, log)
        part = 0
        write_first = True
        log.log(f"sphrun: case {cfg.name}, {st.n} particles, features {cfg.features.as_dict()}")
    else:
        part, snap = pick_restart(data, restart, log)
        path = snap_io.snapshot_path(data, part)
        try:
            st = state_from_snapshot(cfg, snap)
        except (ValueError, IndexError) as exc:  # arrays of another case (solver.inflow.attach)
            if isinstance(exc, snap_io.SnapshotError):
                raise snap_io.SnapshotError(f"{path}: {exc}") from None
            raise snap_io.SnapshotError(f"{path}: does not fit the case {xml.name} ({exc})"
                                        ) from None
        trim_logs(outdir, part, snap.time)
        set_aside_later(data, part, log)
        write_first = False
        log.log(f"sphrun: restart of case {cfg.name} from {path.name} (t = {st.time:.6f} s, "
                f"TimeOut {cfg.time_out:g} s: next output at "
                f"t = {next_output_time(st.time, cfg.time_out):.6g} s)")
        del snap
    del pset  # the state holds its own copies: free the files' arrays before the run
    return simulate(st, outdir, part, log, progress=progress, write_first=write_first,
                    max_steps=max_steps, device=device)
