"""Shared pytest configuration: small cases, one Numba thread per test process."""

import os

# Two cores on CI: keep each test process single-threaded so tests don't oversubscribe.
os.environ.setdefault("NUMBA_NUM_THREADS", "1")
# The GPU backend's tests run under Numba's CUDA simulator (no GPU on CI); set before numba is
# imported. NUMBA_ENABLE_CUDASIM=0 runs them on a real GPU instead.
os.environ.setdefault("NUMBA_ENABLE_CUDASIM", "1")
