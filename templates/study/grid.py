"""The grid of a parametric study: step counts N x slopes alpha x unit discharges q.

The default is the 288-run grid of ``method.md`` section 3. A specification file (TOML or
JSON) or command-line options override parts of it::

    runner = "pipeline"        # or "synthetic", or "package.module:function"
    retries = 2                # re-runs of a run that raised (Dask task retries)

    [grid]
    N = [30, 60]
    alpha = [21.80, 45.00]     # degrees
    q = [0.1188, 0.2448]       # m^2/s

    [params]                   # the same for every run, handed to the runner
    template = "spillway"      # the pipeline runner renders this template
    dp = 0.02
    time_max = 2.0

Every run gets the parameters ``N``, ``alpha``, ``q``, ``run_id`` and those of ``[params]``.
"""

from __future__ import annotations

import itertools
import json
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from xmlcase.fileio import read_text

#: method.md section 3: step counts, slopes [deg] (step height/length 1/3.5 ... 1.732) and
#: unit discharges [m^2/s] of the study's 6 x 8 x 6 = 288 runs
DEFAULT_N = (30, 40, 50, 60, 80, 100)
DEFAULT_ALPHA = (15.95, 21.80, 26.57, 33.69, 38.67, 45.00, 51.30, 60.00)
DEFAULT_Q = (0.1188, 0.1414, 0.1653, 0.1905, 0.2170, 0.2448)
#: method.md section 3: dp = 0.005 m and 20 s of flow per run
DEFAULT_PARAMS = {"template": "spillway", "dp": 0.005, "time_max": 20.0}

_TOP_KEYS = {"runner", "retries", "grid", "params"}
_GRID_KEYS = ("N", "alpha", "q")


class SpecError(ValueError):
    """A bad grid specification (the message names the file, key or option)."""


def run_id(n: int, alpha: float, q: float) -> str:
    """Folder name of one run, e.g. ``N030_a21.80_q0.1188``."""
    return f"N{n:03d}_a{alpha:05.2f}_q{q:.4f}"


@dataclass
class SweepSpec:
    """What to run: the grid axes, the runner and the parameters shared by every run."""

    N: list[int] = field(default_factory=lambda: list(DEFAULT_N))
    alpha: list[float] = field(default_factory=lambda: list(DEFAULT_ALPHA))
    q: list[float] = field(default_factory=lambda: list(DEFAULT_Q))
    runner: str = "pipeline"
    retries: int = 2
    params: dict[str, Any] = field(default_factory=lambda: dict(DEFAULT_PARAMS))

    def __post_init__(self) -> None:
        self.N = [_as_int(v, "N") for v in self.N]
        self.alpha = [_as_float(v, "alpha") for v in self.alpha]
        self.q = [_as_float(v, "q") for v in self.q]
        for name in _GRID_KEYS:
            values = getattr(self, name)
            if not values:
                raise SpecError(f"grid: '{name}' is empty")
            if len(set(values)) != len(values):
                raise SpecError(f"grid: '{name}' has repeated values {values}")
        if any(n < 1 for n in self.N):
            raise SpecError(f"grid: N must be >= 1, got {self.N}")
        if any(not 0.0 < a < 90.0 for a in self.alpha):
            raise SpecError(f"grid: alpha must be in (0, 90) degrees, got {self.alpha}")
        if any(not v > 0.0 for v in self.q):
            raise SpecError(f"grid: q must be > 0 m^2/s, got {self.q}")
        if not isinstance(self.retries, int) or self.retries < 0:
            raise SpecError(f"retries: expected an integer >= 0, got {self.retries!r}")
        if not isinstance(self.runner, str) or not self.runner:
            raise SpecError(f"runner: expected a name or 'module:function', got {self.runner!r}")
        clash = sorted(set(self.params) & {"N", "alpha", "q", "run_id"})
        if clash:
            raise SpecError(f"params: {clash} are grid axes or reserved; set them in [grid]")
        ids = [run_id(*c) for c in itertools.product(self.N, self.alpha, self.q)]
        if len(set(ids)) != len(ids):
            raise SpecError("grid: values closer than the run-id precision (alpha 0.01 deg, "
                            "q 0.0001 m^2/s) give the same run folder")

    @property
    def size(self) -> int:
        return len(self.N) * len(self.alpha) * len(self.q)

    def runs(self) -> list[dict[str, Any]]:
        """Parameters of every run (N slowest, q fastest), each with its ``run_id``."""
        out = []
        for n, a, q in itertools.product(self.N, self.alpha, self.q):
            out.append({"run_id": run_id(n, a, q), "N": n, "alpha": a, "q": q, **self.params})
        return out

    def to_dict(self) -> dict[str, Any]:
        return {"runner": self.runner, "retries": self.retries,
                "grid": {"N": self.N, "alpha": self.alpha, "q": self.q},
                "params": dict(self.params)}


def _as_int(v: Any, name: str) -> int:
    if isinstance(v, bool) or not isinstance(v, int | float) or float(v) != int(v):
        raise SpecError(f"grid: '{name}' values must be integers, got {v!r}")
    return int(v)


def _as_float(v: Any, name: str) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise SpecError(f"grid: '{name}' values must be finite numbers, got {v!r}")
    return float(v)


def spec_from_dict(raw: dict[str, Any], source: str = "spec") -> SweepSpec:
    """Build a spec from a parsed TOML/JSON mapping; missing parts keep their defaults."""
    if not isinstance(raw, dict):
        raise SpecError(f"{source}: expected a table/object at the top level")
    unknown = sorted(set(raw) - _TOP_KEYS)
    if unknown:
        raise SpecError(f"{source}: unknown key(s) {unknown}; expected {sorted(_TOP_KEYS)}")
    grid = raw.get("grid", {})
    if not isinstance(grid, dict):
        raise SpecError(f"{source}: 'grid' must be a table with N, alpha, q")
    bad = sorted(set(grid) - set(_GRID_KEYS))
    if bad:
        raise SpecError(f"{source}: grid: unknown key(s) {bad}; expected N, alpha, q")
    kwargs: dict[str, Any] = {}
    for k in _GRID_KEYS:
        if k in grid:
            if not isinstance(grid[k], list):
                raise SpecError(f"{source}: grid.{k} must be a list")
            kwargs[k] = grid[k]
    params = dict(DEFAULT_PARAMS)
    if "params" in raw:
        if not isinstance(raw["params"], dict):
            raise SpecError(f"{source}: 'params' must be a table")
        params.update(raw["params"])
    kwargs["params"] = params
    if "runner" in raw:
        kwargs["runner"] = raw["runner"]
    if "retries" in raw:
        kwargs["retries"] = raw["retries"]
    try:
        return SweepSpec(**kwargs)
    except SpecError as exc:
        raise SpecError(f"{source}: {exc}") from None


def load_spec(path: str | Path) -> SweepSpec:
    """Read a ``.toml`` or ``.json`` specification; errors name the file (and line)."""
    path = Path(path)
    if not path.is_file():
        raise SpecError(f"{path}: specification file not found")
    text = read_text(path, SpecError)
    if path.suffix.lower() == ".json":
        try:
            raw = json.loads(text)
        except json.JSONDecodeError as exc:
            raise SpecError(f"{path}:{exc.lineno}: invalid JSON ({exc.msg})") from None
    else:
        try:
            raw = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise SpecError(f"{path}: invalid TOML ({exc})") from None
    if not raw:
        raise SpecError(f"{path}: empty specification (expected at least a [grid] table; "
                        "leave --spec out for the default grid)")
    return spec_from_dict(raw, str(path))


def parse_list(text: str, name: str) -> list[float]:
    """``"30,40,50"`` -> [30.0, 40.0, 50.0] for a ``--N/--alpha/--q`` option."""
    try:
        return [float(t) for t in text.split(",") if t.strip()]
    except ValueError:
        raise SpecError(f"--{name} {text!r}: expected comma-separated numbers") from None


def parse_value(text: str) -> Any:
    """A ``--set KEY=VALUE`` value: a JSON literal (number, true/false, list, ...) or a string."""
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        return text
