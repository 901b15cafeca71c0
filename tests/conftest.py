"""Shared pytest configuration: small cases, one Numba thread per test process."""

import os

import pytest

# Two cores on CI: keep each test process single-threaded so tests don't oversubscribe.
os.environ.setdefault("NUMBA_NUM_THREADS", "1")
# The GPU backend's tests run under Numba's CUDA simulator (no GPU on CI); set before numba is
# imported. NUMBA_ENABLE_CUDASIM=0 runs them on a real GPU instead.
os.environ.setdefault("NUMBA_ENABLE_CUDASIM", "1")


def render_and_generate(root, template: str, dp: float, **sets):
    """``stepsph render`` (``dp`` and the other template parameters ``sets``) then ``gencase``
    into ``root``: (case XML, gencase output folder).

    Console scripts in subprocesses: under pytest, tests/templates and tests/xmlcase shadow
    the packages of the same name (namespace portions first on sys.path).
    """
    import subprocess
    import sys
    from pathlib import Path

    bin_dir = Path(sys.executable).parent
    subprocess.run([str(bin_dir / "stepsph"), "render", template, "-o", str(root / "def"),
                    "--set", f"dp={dp}",
                    *[a for k, v in sets.items() for a in ("--set", f"{k}={v}")]],
                   check=True, capture_output=True)
    (xml,) = (root / "def").glob("*_Def.xml")
    subprocess.run([str(bin_dir / "gencase"), str(xml), str(root / "case"), "-save:-all"],
                   check=True, capture_output=True)
    return xml, root / "case"


@pytest.fixture(scope="module")
def dambreak_case(tmp_path_factory):
    """The dambreak2d template at dp = 0.04 (1501 particles): (case XML, gencase output)."""
    return render_and_generate(tmp_path_factory.mktemp("dambreak"), "dambreak2d", 0.04)
