"""Threading policy of the solver's parallel kernels, set before Numba starts its threads.

Numba runs ``prange`` loops on its threading layer; on Linux with GNU OpenMP available that
is the ``omp`` layer, whose worker threads by default spin-wait between parallel regions. A
step has about a dozen regions (sort, gathers, EOS, pair loop, update), so spinning threads
burn a core that another process on the machine needs, and a worker that the OS has
descheduled holds every region up: measured with other jobs on the 2-core machine, the 2-D
dam break at 21k particles took 164 ms a step on 2 threads with the default policy against
80 ms with passive waiting (and 52 ms on 1 thread). So the default here is
``OMP_WAIT_POLICY=PASSIVE`` (threads sleep at the barrier; Intel OpenMP's ``KMP_BLOCKTIME``
0 is the same), which costs a few microseconds of wake-up per region on a quiet machine. A
value the user has set wins. ``solver.jitcache``, which every kernel module imports first,
imports this module, so the policy is in the environment before the first parallel call
loads the OpenMP runtime.
"""

from __future__ import annotations

import os

#: Environment defaults applied when this module is imported (user settings win).
DEFAULTS = {"OMP_WAIT_POLICY": "PASSIVE", "KMP_BLOCKTIME": "0"}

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
