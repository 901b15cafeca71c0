"""The output folder of a run: what an earlier run left, and what a restart continues from.

Nothing of an earlier run is deleted unasked: a new run refuses a folder that holds one unless
told to overwrite it, and a restart moves the snapshots after its restart point aside.
"""

from __future__ import annotations

import json
import os
import socket
import time
from pathlib import Path

from solver import snapshot as snap_io
from solver.runlog import RunLog
from xmlcase.processes import same_process_alive


class RunExistsError(ValueError):
    """The output folder holds an earlier run and neither a restart nor overwrite was asked."""


#: files of a run besides its snapshots (relative to the output folder)
RUN_FILES = ("run.json", "Run.csv", "Run.out", "data/PartOut.csv")


def earlier_run(outdir: Path) -> list[str]:
    """What in ``outdir`` belongs to an earlier run (snapshots, logs); empty if nothing."""
    found = [p.name for p in snap_io.list_snapshots(outdir / "data")]
    found += [name for name in RUN_FILES if (outdir / name).exists()]
    return found


def stale_temporaries(data: Path) -> list[Path]:
    """Temporary files of atomic snapshot writes cut short (a killed run leaves one)."""
    return sorted(data.glob(".Part_*.tmp")) + sorted(data.glob(".PartOut.csv.*.tmp"))


def remove_earlier_run(outdir: Path, log: RunLog) -> None:
    """``--overwrite``: delete the snapshots and logs of the earlier run, saying what went."""
    data = outdir / "data"
    snaps = snap_io.list_snapshots(data)
    for p in snaps + stale_temporaries(data):
        p.unlink()
    gone = [name for name in RUN_FILES if (outdir / name).exists()]
    for name in gone:
        (outdir / name).unlink()
    if snaps or gone:
        log.log(f"sphrun: --overwrite: removed the earlier run in {outdir} ({len(snaps)} "
                f"snapshots{', ' if gone else ''}{', '.join(gone)})")


def check_not_running(outdir: Path) -> None:
    """Refuse to write where another sphrun on this host is running (its run.json says so)."""
    try:
        info = json.loads((outdir / "run.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return
    if not isinstance(info, dict) or info.get("status") != "running":
        return
    pid = info.get("pid")
    if (info.get("host") == socket.gethostname() and isinstance(pid, int) and pid > 0
            and pid != os.getpid() and same_process_alive(pid, info.get("start_ticks"))):
        raise RunExistsError(f"{outdir}: another sphrun (pid {pid}) is running in this folder "
                             "(run.json); wait for it or stop it first")


def pick_restart(data: Path, restart: str | int, log: RunLog) -> tuple[int, snap_io.Snapshot]:
    """The snapshot to continue from: PART, or the last one that reads (named if others did
    not)."""
    files = snap_io.list_snapshots(data)
    if not files:
        raise snap_io.SnapshotError(f"{data}: no snapshots to restart from")
    if str(restart) != "last":
        path = snap_io.snapshot_path(data, int(restart))
        if not path.is_file():
            raise snap_io.SnapshotError(
                f"{path}: no such snapshot (there are {files[0].name} to {files[-1].name})")
        return int(restart), snap_io.read_snapshot(path, restart=True)
    bad: list[str] = []
    for path in reversed(files):
        try:
            snap = snap_io.read_snapshot(path, restart=True)
        except snap_io.SnapshotError as exc:
            bad.append(str(exc))
            continue
        if bad:
            log.log(f"sphrun: warning: {len(bad)} later snapshot(s) unreadable ({bad[0]}); "
                    f"continuing from {path.name}, the last readable snapshot")
        return snap_io.snapshot_number(path), snap
    raise snap_io.SnapshotError(f"{data}: no readable snapshot to restart from ({bad[0]})")


def set_aside_later(data: Path, part: int, log: RunLog) -> None:
    """Move the snapshots after ``part`` (of the run being continued) to a folder of their own,
    so the new series is not mixed with the old one and nothing is deleted unasked."""
    later = [p for p in snap_io.list_snapshots(data) if snap_io.snapshot_number(p) > part]
    for tmp in stale_temporaries(data):
        tmp.unlink()
        log.log(f"sphrun: removed {tmp.name}, a snapshot write cut short")
    if not later:
        return
    stamp = time.strftime("%Y%m%dT%H%M%S")
    dest = data / f"superseded-{stamp}"
    k = 1
    while dest.exists():
        k += 1
        dest = data / f"superseded-{stamp}-{k}"
    dest.mkdir()
    for p in later:
        os.replace(p, dest / p.name)
    log.log(f"sphrun: restart from Part_{part:04d}: moved {len(later)} later snapshot(s) "
            f"({later[0].name} to {later[-1].name}) of the earlier run to "
            f"{dest.relative_to(data.parent)}/")
