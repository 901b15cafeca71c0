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
"""

from __future__ import annotations

import os

#: Busy machine: threads sleep at barriers.
PASSIVE = {"OMP_WAIT_POLICY": "PASSIVE", "KMP_BLOCKTIME": "0"}
#: Quiet machine: threads spin between the step's parallel regions.
ACTIVE = {"OMP_WAIT_POLICY": "ACTIVE", "KMP_BLOCKTIME": "200"}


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


def policy() -> dict[str, str]:
    """The threading settings in force (for run.json)."""
    import numba

    out = {key: os.environ.get(key, "") for key in DEFAULTS}
    try:
        out["threading_layer"] = numba.threading_layer()
    except ValueError:  # no parallel region has run yet
        out["threading_layer"] = str(numba.config.THREADING_LAYER)
    return out
