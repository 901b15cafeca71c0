"""Every template renders, builds and runs a few solver steps (issue 6 acceptance).

Each case goes through the stage commands as a user runs them (``stepsph render``, ``gencase``,
``sphrun --max-steps``), at a coarse spacing so the whole set stays cheap; every template and
its two-phase variant must run.
"""

import json
import subprocess
import sys

import pytest

import templates

#: coarse, cheap parameters per template; every template must appear here
CASES = {
    "dambreak2d": {"dp": 0.05},
    "dambreak3d": {"dp": 0.06},
    "stilltank": {"dp": 0.05},
    "channel": {"dp": 0.02, "length": 0.5},
    "ucchute": {"dp": 0.02},
    "steppedspillway": {"dp": 0.03, "N": 10, "chute_height": 1.0},
    "wavemaker2d": {"dp": 0.025, "length": 1.0},
}
#: two-phase variants: (template, extra parameters)
TWO_PHASE = [
    ("dambreak2d", {"dp": 0.1}),
    ("stilltank", {"dp": 0.05, "depth": 0.3, "height": 0.5, "length": 0.6}),
    # two-phase together with inlet/outlet zones (air inlet above the water inlet)
    ("channel", {"dp": 0.02, "length": 0.5}),
    ("ucchute", {"dp": 0.03}),
    ("steppedspillway", {"dp": 0.03, "N": 10, "chute_height": 1.0}),
]


def _cmd(name: str) -> list[str]:
    modules = {"stepsph": "templates.cli", "gencase": "xmlcase.cli", "sphrun": "solver.cli"}
    return [sys.executable, "-m", modules[name]]


def _build(tmp_path, name: str, params: dict) -> "subprocess.CompletedProcess[str]":
    render = [*_cmd("stepsph"), "render", name, "-o", str(tmp_path / "def")]
    for key, value in params.items():
        render += ["--set", f"{key}={value}"]
    done = subprocess.run(render, capture_output=True, text=True, check=True)
    xml = done.stdout.strip().splitlines()[-1]  # the case XML is printed last
    subprocess.run([*_cmd("gencase"), xml, str(tmp_path / "out"), "-save:-all"],
                   capture_output=True, text=True, check=True)
    return subprocess.run([*_cmd("sphrun"), str(tmp_path / "out"), "--max-steps", "5",
                           "--quiet", "--threads", "1"], capture_output=True, text=True)


def test_every_template_is_covered():
    assert sorted(CASES) == sorted(templates.list_templates())


#: templates whose first run compiles for over ~20 s on one CI core (73-155 s measured on a
#: loaded 2-core machine): long, run by .ci/run's second step
LONG_TEMPLATES = frozenset({"dambreak2d", "dambreak3d", "stilltank"})


@pytest.mark.parametrize("name", [pytest.param(n, marks=pytest.mark.long) if n in LONG_TEMPLATES
                                  else n for n in sorted(CASES)])
def test_template_runs_a_few_steps(tmp_path, name):
    run = _build(tmp_path, name, CASES[name])
    assert run.returncode == 0, run.stderr
    summary = json.loads((tmp_path / "out" / "run.json").read_text())
    assert summary["steps"] == 5
    assert summary["particles"] > 0


@pytest.mark.parametrize("name, params", TWO_PHASE, ids=[c[0] for c in TWO_PHASE])
def test_two_phase_variant(tmp_path, name, params):
    run = _build(tmp_path, name, {**params, "two_phase": "true"})
    assert run.returncode == 0, run.stderr
    summary = json.loads((tmp_path / "out" / "run.json").read_text())
    assert summary["features"]["two_phase"] is not None
