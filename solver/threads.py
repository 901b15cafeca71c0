"""Threading policy of the solver's parallel kernels, set before Numba starts its threads.

Numba runs ``prange`` loops on its threading layer; on Linux with GNU OpenMP available that
is the ``omp`` layer, whose worker threads by default spin-wait between parallel regions. A
step has about a dozen regions (sort, gathers, EOS, pair loop, update), so spinning threads
burn a core that another process on the machine needs, and a worker that the OS has
descheduled holds every region up: measured with other jobs on the 2-core machine, the 2-D
dam break at 21k particles took 164 ms a step on 2 threads with the default policy against
80 ms with passive waiting (and 52 ms on 1 thread). On a quiet machine passive waiting costs
instead: the same case on 2 threads ran 0.99 M particle-steps/s passive against 1.50 M
spinning (2026-12-16, load 0.6-0.9). So the policy follows what competes for the cores when
the solver is imported: ``OMP_WAIT_POLICY=PASSIVE`` (threads sleep at the barrier; Intel
OpenMP's ``KMP_BLOCKTIME`` 0 is the same) when the other runnable processes plus the solver's
threads (``NUMBA_NUM_THREADS``, default the core count) exceed the cores by half a core
(:func:`xmlcase.processes.cores_busy`, the same rule ``stepsph demo`` uses for its thread
count), else ``ACTIVE`` (``KMP_BLOCKTIME`` 200 ms, Intel's default). The count is of processes
runnable now (``/proc/stat``), not the 1-minute load average, which for a minute still
counts a run that has just finished: measured 2026-12-20, the UQ chute at dp 0.014 m (2,085
particles, 2 threads) started right after another run picked passive waiting from the load
average and ran at 5.6 ms a step; started the same way under this rule, spinning, it took
0.96 ms a step (44.8 s for 46,437 steps). A value the user has set wins.
``solver.jitcache``, which every kernel module imports first,
imports this module, so the policy is in the environment before the first parallel call
loads the OpenMP runtime.

Spinning is bounded (``GOMP_SPINCOUNT`` 3,000,000, about 0.1 s here: measured 2026-12-21, a
GNU OpenMP worker left idle spun 0.03 s with 1,000,000, 0.34 s with 10,000,000 and without
end with ``ACTIVE`` alone), so a worker that a step no longer uses goes to sleep.

The policy is fixed when OpenMP starts; what competes for the cores may change during a run.
:class:`ThreadGovernor` follows it between steps: when other processes take cores, the step's
kernels run on the cores left (``numba.set_num_threads``), since a worker that the OS
deschedules holds every one of a step's parallel regions up. Measured 2026-12-21 on the 2-D
dam break (21k particles) beside one busy process, with the workers spinning as in a run that
started on free cores: 2 threads 1.83-3.70 M particle-steps/s without the governor, 4.69-4.94
M with it, 1 thread 3.77-4.94 M (with passive waiting, chosen when the busy process is there
at the start: 2 threads 2.27-3.10 M without, 2.92-3.40 M with it, 1 thread 2.36-3.84 M). The
pair loop's slabs stay cut for the threads asked for (``solver.stepper.PairWork.threads``) and
no kernel sums across particles in an order that depends on the threads running, so a run
gives the same numbers bit for bit whatever the governor does.
"""

from __future__ import annotations

import os
import statistics
from collections import deque
from collections.abc import Callable

#: Busy machine: threads sleep at barriers.
PASSIVE = {"OMP_WAIT_POLICY": "PASSIVE", "KMP_BLOCKTIME": "0"}
#: Quiet machine: threads spin between the step's parallel regions.
ACTIVE = {"OMP_WAIT_POLICY": "ACTIVE", "KMP_BLOCKTIME": "200"}
#: GNU OpenMP's spinning when active: bounded (module docstring), where ``ACTIVE`` alone spins
#: without end; set only when the policy in force is active (an explicit count would make a
#: passive policy spin too)
SPIN_BOUND = {"GOMP_SPINCOUNT": "3000000"}


def threads_wanted() -> int:
    """The solver's thread count: ``NUMBA_NUM_THREADS`` if set, else the core count."""
    try:
        return max(1, int(os.environ.get("NUMBA_NUM_THREADS", "")))
    except ValueError:
        return os.cpu_count() or 1


def machine_busy() -> bool:
    """True when the other runnable processes and our threads oversubscribe the cores."""
    from xmlcase.processes import cores_busy

    return cores_busy(threads_wanted()) is not None


#: Environment defaults applied when this module is imported (user settings win).
DEFAULTS = PASSIVE if machine_busy() else ACTIVE

for _key, _value in DEFAULTS.items():
    os.environ.setdefault(_key, _value)
if os.environ.get("OMP_WAIT_POLICY", "").upper() == "ACTIVE":
    for _key, _value in SPIN_BOUND.items():
        os.environ.setdefault(_key, _value)


def policy() -> dict[str, str]:
    """The threading settings in force (for run.json)."""
    import numba

    out = {key: os.environ.get(key, "") for key in (*DEFAULTS, *SPIN_BOUND)}
    try:
        out["threading_layer"] = numba.threading_layer()
    except ValueError:  # no parallel region has run yet
        out["threading_layer"] = str(numba.config.THREADING_LAYER)
    return out


def own_running_tasks() -> int:
    """Threads of this process that are running or ready to run now (Linux ``/proc``)."""
    n = 0
    try:
        tasks = os.listdir("/proc/self/task")
    except OSError:
        return 1
    for tid in tasks:
        try:
            with open(f"/proc/self/task/{tid}/stat", encoding="ascii", errors="replace") as fh:
                stat = fh.read()
        except OSError:
            continue
        # the state follows the command name, which is in parentheses and may hold spaces
        n += stat[stat.rfind(")") + 2:stat.rfind(")") + 3] == "R"
    return max(n, 1)


def others_running() -> float | None:
    """Runnable threads of other processes now, one reading: ``procs_running`` of
    ``/proc/stat`` less this process's own (its spinning workers are not competition).
    None without ``/proc/stat``."""
    from xmlcase.processes import runnable_others

    return runnable_others(samples=1, own=own_running_tasks)


def others_now() -> float | None:
    """The median of seven :func:`others_running` readings 3 ms apart
    (:func:`xmlcase.processes.runnable_others`, without this process's threads)."""
    from xmlcase.processes import runnable_others

    return runnable_others(own=own_running_tasks)


def sees_its_cores() -> bool:
    """True where ``procs_running`` tells what competes for this process's cores: it may run
    on every core of the machine and no CPU quota caps it.

    ``/proc/stat`` counts the whole machine's runnable threads; inside a cpuset (a batch job's
    share of a node) or under a container's CPU quota, other jobs' threads would look like
    competition that does not touch this process's cores, so the governor stays out there.
    """
    try:
        if len(os.sched_getaffinity(0)) < (os.cpu_count() or 1):
            return False
    except (AttributeError, OSError):
        pass
    paths = [("/sys/fs/cgroup/cpu.max", "max"), ("/sys/fs/cgroup/cpu/cpu.cfs_quota_us", "-1")]
    try:
        with open("/proc/self/cgroup", encoding="ascii", errors="replace") as fh:
            for line in fh:
                if line.startswith("0::"):  # cgroup v2: the process's own group
                    paths.append((f"/sys/fs/cgroup{line[3:].strip()}/cpu.max", "max"))
    except OSError:
        pass
    for path, unlimited in paths:
        try:
            with open(path, encoding="ascii", errors="replace") as fh:
                first = fh.read().split()[0]
        except (OSError, IndexError):
            continue
        if first != unlimited:
            return False
    return True


def threads_for(others: float, requested: int, cores: int) -> int:
    """Threads to run on beside ``others`` runnable threads: all ``requested`` while they and
    the others fit the cores within half a core (the rule of
    :func:`xmlcase.processes.cores_busy`), else the cores the others leave (at least one)."""
    if others + requested < cores + 0.5:
        return requested
    return max(1, min(requested, int(cores - others + 0.5)))


class ThreadGovernor:
    """Runs a run's parallel kernels on the cores that other processes leave free.

    :meth:`poll` is called between steps. Every ``every_s`` seconds it samples the other
    runnable threads (:func:`others_running`) and, from the median of the last ``window``
    samples (a short command does not count, a process that keeps a core busy does), sets the
    threads Numba runs (:func:`threads_for`; ``set_threads`` is ``numba.set_num_threads``).
    The first decision comes at once, from :func:`others_now`. Inactive for one thread and
    where :func:`sees_its_cores` is False (a cpuset or a CPU quota).
    """

    def __init__(self, requested: int, cores: int | None = None, every_s: float = 0.2,
                 window: int = 5, sample: Callable[[], float | None] | None = None,
                 set_threads: Callable[[int], None] | None = None,
                 first: float | None = None, watch: bool | None = None) -> None:
        self.requested = max(1, int(requested))
        self.cores = cores or os.cpu_count() or 1
        self.every_s = every_s
        self.samples: deque[float] = deque(maxlen=window)
        self._sample = sample or others_running
        if set_threads is None:
            import numba

            set_threads = numba.set_num_threads
        self._set = set_threads
        self.current = self.requested
        #: threads changes so far, the fewest threads run on, seconds below ``requested``
        self.switches = 0
        self.fewest = self.requested
        self.reduced_s = 0.0
        self._next = 0.0
        self._since = None
        #: False for one thread, or where the readings say nothing of this process's cores
        #: (:func:`sees_its_cores`; ``watch`` overrides)
        self.active = self.requested > 1 and (sees_its_cores() if watch is None else watch)
        if self.active:
            if first is None:
                first = others_now()
            if first is not None:
                self.samples.extend([first] * window)
                self._apply(threads_for(first, self.requested, self.cores), None)

    def _apply(self, want: int, now: float | None) -> bool:
        if want == self.current:
            return False
        if self.current < self.requested and self._since is not None and now is not None:
            self.reduced_s += now - self._since
        self._set(want)
        self.current = want
        self.switches += 1
        self.fewest = min(self.fewest, want)
        self._since = now if want < self.requested else None
        return True

    def poll(self, now: float) -> int | None:
        """Sample if due at ``now`` (``time.perf_counter``); the new thread count if it
        changed, else None."""
        if not self.active or now < self._next:
            return None
        self._next = now + self.every_s
        if self.current < self.requested and self._since is None:
            self._since = now  # reduced before the first poll
        others = self._sample()
        if others is None:
            return None
        self.samples.append(others)
        med = statistics.median(self.samples)
        return self.current if self._apply(threads_for(med, self.requested, self.cores),
                                           now) else None

    def restore(self) -> None:
        """Run on the threads asked for again (at the end of a run)."""
        if self.current != self.requested:
            self._set(self.requested)
            self.current = self.requested

    def others(self) -> float:
        """The median of the recent samples of other runnable threads."""
        return statistics.median(self.samples) if self.samples else 0.0

    def summary(self, now: float) -> dict[str, float]:
        """What the governor did, for ``run.json``."""
        reduced = self.reduced_s
        if self.current < self.requested and self._since is not None:
            reduced += now - self._since
        return {"watching": self.active, "requested": self.requested, "switches": self.switches,
                "fewest": self.fewest, "seconds_reduced": round(reduced, 3)}
