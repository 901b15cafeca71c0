"""Is a process that left a lock or a ``running`` status behind still there?

Locks and run records name a host and a process id; on the same host a pid that no longer
exists means the writer died (killed, out of memory, a batch system's wall-time limit) and its
lock can be taken over. Pids are reused, so where ``/proc`` is available the record also holds
the process's start time (field 22 of ``/proc/PID/stat``, in clock ticks since boot): a live pid
with another start time is another process.

Also what competes for the cores now (:func:`runnable_others`, :func:`cores_busy`), which the
solver's thread wait policy and ``stepsph demo``'s thread count follow.
"""

from __future__ import annotations

import math
import os
import statistics
from collections.abc import Callable


def pid_alive(pid: int) -> bool:
    """True if process ``pid`` exists on this host (also when it belongs to another user)."""
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    except OverflowError:
        return False
    return True


def start_ticks(pid: int) -> int | None:
    """Start time of ``pid`` in clock ticks since boot (Linux ``/proc``), None if unknown."""
    try:
        with open(f"/proc/{pid}/stat", encoding="ascii", errors="replace") as fh:
            stat = fh.read()
    except OSError:
        return None
    # the command name (field 2) is in parentheses and may hold spaces: split after it
    fields = stat[stat.rfind(")") + 2:].split()
    try:
        return int(fields[19])
    except (IndexError, ValueError):
        return None


def start_epoch(pid: int) -> float | None:
    """Start time of ``pid`` in seconds since the epoch (Linux ``/proc``), None if unknown."""
    ticks = start_ticks(pid)
    if ticks is None:
        return None
    try:
        with open("/proc/stat", encoding="ascii", errors="replace") as fh:
            btime = next(int(ln.split()[1]) for ln in fh if ln.startswith("btime "))
        return btime + ticks / os.sysconf("SC_CLK_TCK")
    except (OSError, StopIteration, ValueError, IndexError):
        return None


def same_process_alive(pid: int, ticks: int | None, written_at: float | None = None) -> bool:
    """True if ``pid`` runs and is, as far as can be told, the process that left the record.

    ``ticks`` is the start time recorded with the pid (compared exactly); a record without
    one (an older format) written at ``written_at`` (epoch seconds, e.g. the file's mtime)
    cannot be from a process that started later.
    """
    if not pid_alive(pid):
        return False
    if ticks is not None:
        now = start_ticks(pid)
        return now is None or now == ticks
    if written_at is not None:
        started = start_epoch(pid)
        # 2 s: btime is rounded to a second and ticks are coarse
        return started is None or started <= written_at + 2.0
    return True


#: the kernel's system statistics (``procs_running``: runnable tasks now)
PROC_STAT = "/proc/stat"


def runnable_others(samples: int = 7, interval_s: float = 0.003,
                    own: Callable[[], int] | None = None) -> float | None:
    """Number of other processes (threads) running or ready to run, now.

    Linux counts the runnable tasks of the whole system in ``procs_running`` of ``/proc/stat``,
    the caller included; this reads it ``samples`` times ``interval_s`` apart and returns the
    median less the caller's own runnable threads (``own()``, by default one: the calling
    thread): the median ignores a kernel thread or a short command that happened to run at
    one sample, and counts a process that keeps a core busy. Unlike the load average, which
    decays over a minute and so still counts a job that has just finished (a solver run
    started right after another one would see its predecessor's load), it says what competes
    for the cores at this moment.
    None where ``/proc/stat`` is not available (use the load average then).
    """
    import time

    counts = []
    for k in range(max(1, samples)):
        try:
            with open(PROC_STAT, encoding="ascii", errors="replace") as fh:
                running = next(int(line.split()[1]) for line in fh
                               if line.startswith("procs_running"))
        except (OSError, ValueError, IndexError, StopIteration):
            return None
        counts.append(running - (own() if own is not None else 1))
        if k + 1 < samples:
            time.sleep(interval_s)
    return max(0.0, float(statistics.median(counts)))


def cores_busy(threads: int, cores: int | None = None) -> tuple[float, int] | None:
    """(other runnable processes, cores) when ``threads`` more threads would oversubscribe.

    Busy when the other runnable processes (:func:`runnable_others`) plus ``threads`` exceed
    the cores by half a core or more; without ``/proc/stat`` the 1-minute load average stands
    in for the others. None when the cores are free enough.
    """
    cores = cores or os.cpu_count() or 1
    others = runnable_others()
    if others is None:
        try:
            others = os.getloadavg()[0]
        except (OSError, AttributeError):  # no measure at all: assume other programs run
            return (math.inf, cores)
    return (others, cores) if others + threads >= cores + 0.5 else None
