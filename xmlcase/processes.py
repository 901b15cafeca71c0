"""Is a process that left a lock or a ``running`` status behind still there?

Locks and run records name a host and a process id; on the same host a pid that no longer
exists means the writer died (killed, out of memory, a batch system's wall-time limit) and its
lock can be taken over. Pids are reused, so where ``/proc`` is available the record also holds
the process's start time (field 22 of ``/proc/PID/stat``, in clock ticks since boot): a live pid
with another start time is another process.
"""

from __future__ import annotations

import os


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


def same_process_alive(pid: int, ticks: int | None) -> bool:
    """True if ``pid`` runs and, where both start times are known, is the process recorded."""
    if not pid_alive(pid):
        return False
    if ticks is None:
        return True
    now = start_ticks(pid)
    return now is None or now == ticks
