"""Threading policy of the solver's parallel kernels, set before Numba starts its threads.

Numba runs ``prange`` loops on its threading layer; on Linux with GNU OpenMP available that
is the ``omp`` layer, whose worker threads by default spin-wait between parallel regions. A
step has about a dozen regions (sort, gathers, EOS, pair loop, update), so spinning threads
burn a core that another process on the machine needs, and a worker that the OS has
descheduled holds every region up: measured with other jobs on the 2-core machine, the 2-D
dam break at 21k particles took 164 ms a step on 2 threads with the default policy against
80 ms with passive waiting (and 52 ms on 1 thread). On a quiet machine passive waiting costs
instead: the same case on 2 threads ran 0.99 M particle-steps/s passive against 1.50 M
spinning (2026-12-16, load 0.6-0.9). So the policy follows the load average when the solver
is imported: ``OMP_WAIT_POLICY=PASSIVE`` (threads sleep at the barrier; Intel OpenMP's
``KMP_BLOCKTIME`` 0 is the same) when the 1-minute load average is at least the core count
minus 0.5 (other programs are running: the rule ``stepsph demo`` uses for its thread count),
else ``ACTIVE`` (``KMP_BLOCKTIME`` 200 ms, Intel's default). A value the user has set wins.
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


def machine_busy() -> bool:
    """True when the 1-minute load average is at least the core count minus 0.5."""
    try:
        load = os.getloadavg()[0]
    except OSError:  # no load average on this platform: assume other programs run
        return True
    return load >= (os.cpu_count() or 1) - 0.5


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
