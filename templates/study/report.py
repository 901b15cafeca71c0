"""The validation report of a spillway run: per-step Y90/dc, V90/Vc and their plausibility.

Inputs are the files the stages wrote (``measuretool -spillway`` CSVs, the spillway JSON,
``gencase.json``, ``run.json``); nothing is recomputed from particles except the pictures.

Checks (validation-data.md section 3):

* critical flow (3.1): dc = (q^2/g)^(1/3), Vc = (g q)^(1/3) (:mod:`postproc.hydraulics`);
* flow regime (3.2): skimming once dc/h > 0.8 (Rajaratnam 1990) and once
  h/dc <= (7/6) (tan theta)^(1/6) (Ohtsu, Yasuda & Takahashi 2004), :func:`flow_regime`;
* continuity (3.4): with V = V90 (y/Y90)^(1/N) and a mean air concentration Cmean over
  0..Y90, q = Y90 V90 (1 - Cmean) N/(N + 1), so (Y90/dc)(V90/Vc) = (N + 1)/(N (1 - Cmean)) > 1,
  :func:`step_table`;
* energy (3.4): k step heights below the crest, V90/Vc <= sqrt(2 (k h/dc + 1.5)) (frictionless
  fall from the critical head over the crest), :func:`energy_bound`.

Whether the run resolves an established flow (issue 16; :func:`flow_criteria`): over the
averaging window the discharge at the chute foot q2 (counted by particle through section 2-2,
``q2p`` of measuretool, where the table has it) is within :data:`Q2_TOLERANCE` of the imposed
q, the water stored between sections 1-1 and 2-2 changes by less than
:data:`STORAGE_TOLERANCE` q (mass balance q1 - q2 = dV12/dt), and Y90 on steps 3-8 spans at
least :data:`MIN_Y90_DP` particle spacings.

Y90 and V90 are those of the time-mean profile over the window, the quantity the UQ
measurements give (a phase-detection probe time-averages the void fraction at each y;
:func:`postproc.hydraulics.mean_profile_y90`); the mean of the snapshots' own Y90 and V90 is
reported beside them.
"""

from __future__ import annotations

import json
import math
import os
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from postproc.hydraulics import (
    G,
    critical_depth,
    critical_velocity,
    mean_profile_y90,
    y90_v90,
)
from xmlcase.fileio import atomic_write_text

#: the step edges compared in the UQ validation (method.md section 2), numbered from the crest
VALIDATION_STEPS = (3, 4, 5, 6, 7, 8)
#: mean relative errors of the seed study (DualSPHysics, dp 0.005) against the UQ measurements
#: on steps 3-8 (validation-data.md section 3.4): depth Y90/dc and velocity V90/Vc [%]
SEED_ERROR_Y90 = 13.08
SEED_ERROR_V90 = 7.06
#: measuretool's CSV separator (postproc.csvio)
SEP = ";"
#: established flow: |q2/q - 1| at most this over the averaging window
Q2_TOLERANCE = 0.10
#: steady storage: |dV12/dt| / q at most this (the flow between the sections no longer fills)
STORAGE_TOLERANCE = 0.05
#: resolved depth: Y90 on every validation step at least this many particle spacings
MIN_Y90_DP = 8.0


@dataclass(frozen=True)
class FlowCriteria:
    """The established-and-resolved test of a run (:func:`flow_criteria`); NaN = not measured."""

    q2_over_q: float
    storage_over_q: float
    min_y90_dp: float
    #: the window mean of the snapshots' interpolated q2 over q (shown, not tested)
    q2_interpolated_over_q: float = math.nan
    #: the smallest window mean of the snapshots' own Y90 over dp (shown, not tested)
    min_y90_snapshots_dp: float = math.nan

    @property
    def q2_ok(self) -> bool:
        return bool(abs(self.q2_over_q - 1.0) <= Q2_TOLERANCE)

    @property
    def storage_ok(self) -> bool:
        return bool(abs(self.storage_over_q) <= STORAGE_TOLERANCE)

    @property
    def y90_ok(self) -> bool:
        return bool(self.min_y90_dp >= MIN_Y90_DP)

    @property
    def all_ok(self) -> bool:
        return self.q2_ok and self.storage_ok and self.y90_ok


def flow_criteria(summary: pd.DataFrame, steps: pd.DataFrame, q: float, dp: float
                  ) -> FlowCriteria:
    """q2/q and (dV12/dt)/q over the window, and the smallest Y90/dp on the step table's steps.

    ``summary`` is ``PREFIX_SpillwaySummary.csv`` (``q2p``, or in older tables ``q2``, and
    ``dV12/dt`` rows; NaN where measuretool wrote none), ``steps`` the :func:`step_table`: its
    ``Y90 [m]``, the Y90 of the time-mean profile (as measured), is tested; the snapshots'
    mean Y90 and interpolated q2 are carried along for the report where the tables have them.
    """
    by = summary.set_index("quantity")

    def mean(name: str) -> float:
        return float(by.loc[name, "mean"]) if name in by.index else math.nan

    def smallest(col: str) -> float:
        if col not in steps or not len(steps):
            return math.nan
        return float(np.min(steps[col].to_numpy(dtype=np.float64))) / dp

    # q2p, counted by particle through section 2-2 over the window, where measuretool has it
    q2 = mean("q2p") if "q2p" in by.index else mean("q2")
    return FlowCriteria(q2_over_q=q2 / q, storage_over_q=mean("dV12/dt") / q,
                        q2_interpolated_over_q=mean("q2") / q,
                        min_y90_dp=smallest("Y90 [m]"),
                        min_y90_snapshots_dp=smallest("Y90 snapshots [m]"))


class ReportError(RuntimeError):
    """An input of the report is missing or unusable (the message names the file)."""


def energy_bound(k: int, step_h: float, dc: float) -> float:
    """Frictionless upper bound of V90/Vc at step edge k: sqrt(2 (k h/dc + 1.5)).

    The water at the k-th step edge has fallen k h below the crest, where its total head
    above the crest is 1.5 dc at critical flow; without losses V^2/(2 g) <= k h + 1.5 dc, and
    Vc^2 = g dc, hence V/Vc <= sqrt(2 (k h/dc + 1.5)) (validation-data.md 3.4: 3.40 at step 3
    and 5.09 at step 8 for run Q22).
    """
    return math.sqrt(2.0 * (k * step_h / dc + 1.5))


def continuity_product(n: float, c_mean: float) -> float:
    """(Y90/dc)(V90/Vc) implied by continuity: (N + 1)/(N (1 - Cmean)).

    From q = int_0^Y90 (1 - C) V dy with V = V90 (y/Y90)^(1/N) and a uniform C = Cmean, and
    q = dc Vc (validation-data.md 3.4). Always above 1.
    """
    return (n + 1.0) / (n * (1.0 - c_mean))


@dataclass(frozen=True)
class FlowRegime:
    """The flow regime of a stepped chute by the two criteria of validation-data.md 3.2."""

    dc_over_h: float
    tan_theta: float
    ohtsu_limit: float  #: (7/6) (tan theta)^(1/6): skimming when h/dc is at most this
    rajaratnam_skimming: bool
    ohtsu_skimming: bool

    @property
    def verdict(self) -> str:
        """'skimming', 'nappe/transition' or 'criteria disagree'."""
        if self.rajaratnam_skimming and self.ohtsu_skimming:
            return "skimming"
        if not self.rajaratnam_skimming and not self.ohtsu_skimming:
            return "nappe/transition"
        return "criteria disagree"


def flow_regime(q: float, step_h: float, step_l: float, g: float = G) -> FlowRegime:
    """Onset of skimming flow (validation-data.md 3.2).

    Rajaratnam (1990): skimming once dc/h > 0.8. Ohtsu, Yasuda & Takahashi (2004), valid for
    5.7 to 55 deg: skimming when h/dc <= (7/6) (tan theta)^(1/6), tan theta = h/l.
    """
    dc = critical_depth(q, g)
    tan_t = step_h / step_l
    limit = 7.0 / 6.0 * tan_t ** (1.0 / 6.0)
    return FlowRegime(dc / step_h, tan_t, limit, dc / step_h > 0.8, step_h / dc <= limit)


def mean_profiles(profiles: pd.DataFrame, window: tuple[float, float]) -> dict[int, pd.DataFrame]:
    """Time-mean C and V per step over the window, from ``PREFIX_SpillwayProfiles.csv``.

    Returns step index (0-based, as in the CSV) -> frame with columns ``y``, ``C``, ``V``
    (NaN velocities, dry samples, are left out of the mean).
    """
    t = profiles["Time [s]"].to_numpy()
    eps = 1e-9 * max(1.0, float(np.abs(t).max()) if len(t) else 1.0)
    sel = profiles[(t >= window[0] - eps) & (t <= window[1] + eps)]
    if sel.empty:
        raise ReportError(f"no profile sample in the averaging window {window}")
    out = {}
    for k, grp in sel.groupby("step"):
        m = grp.groupby("y [m]")[["C [-]", "V [m/s]"]].mean()
        out[int(k)] = pd.DataFrame({"y": m.index.to_numpy(), "C": m["C [-]"].to_numpy(),
                                    "V": m["V [m/s]"].to_numpy()})
    return out


def profile_shape(y: np.ndarray, c: np.ndarray, v: np.ndarray, y90: float, v90: float
                  ) -> tuple[float, float, float]:
    """Cmean, the power-law exponent N and the discharge q90 of one mean profile.

    Cmean = (1/Y90) int_0^Y90 C dy (Chanson's depth-averaged air concentration); N from the
    least-squares slope 1/N of ln(V/V90) against ln(y/Y90) over 0 < y < Y90 (through the
    origin, since V = V90 at y = Y90); q90 = int_0^Y90 (1 - C) V dy, the discharge the
    profile carries (continuity: q90 = q). Trapezoidal rule with the end point at Y90
    interpolated. NaN where the profile cannot give them.
    """
    y = np.asarray(y, dtype=np.float64)
    c = np.asarray(c, dtype=np.float64)
    v = np.asarray(v, dtype=np.float64)
    if not (math.isfinite(y90) and y90 > 0):
        return math.nan, math.nan, math.nan
    inside = y < y90
    yy = np.r_[y[inside], y90]
    cc = np.r_[c[inside], np.interp(y90, y, c)]
    c_mean = float(np.trapezoid(cc, yy) / y90) if len(yy) > 1 else math.nan
    ok_v = np.isfinite(v)
    if ok_v.sum() >= 2:
        vv = np.r_[np.nan_to_num(v[inside], nan=0.0), np.interp(y90, y[ok_v], v[ok_v])]
        q90 = float(np.trapezoid((1.0 - np.clip(cc, 0.0, 1.0)) * vv, yy))
    else:
        q90 = math.nan
    fit = inside & (y > 0) & ok_v & (v > 0)
    n = math.nan
    if fit.sum() >= 3 and math.isfinite(v90) and v90 > 0:
        a = np.log(y[fit] / y90)
        b = np.log(v[fit] / v90)
        slope = float(np.dot(a, b) / np.dot(a, a))
        if slope > 0:
            n = 1.0 / slope
    return c_mean, n, q90


def profile_arrays(profiles: pd.DataFrame, k: int
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Step edge ``k``'s profiles of ``PREFIX_SpillwayProfiles.csv`` as arrays.

    Returns the snapshot times (n,), the profile abscissae y (m,) and C, V (n, m), in time
    order (NaN where a snapshot lacks a sample).
    """
    grp = profiles[profiles["step"] == k]
    c = grp.pivot_table(index="Time [s]", columns="y [m]", values="C [-]", aggfunc="mean",
                        dropna=False).sort_index()
    v = grp.pivot_table(index="Time [s]", columns="y [m]", values="V [m/s]", aggfunc="mean",
                        dropna=False).reindex(index=c.index, columns=c.columns)
    return (c.index.to_numpy(dtype=np.float64), c.columns.to_numpy(dtype=np.float64),
            c.to_numpy(dtype=np.float64), v.to_numpy(dtype=np.float64))


def step_table(summary: pd.DataFrame, means: dict[int, pd.DataFrame], q: float, step_h: float,
               steps: Sequence[int] = VALIDATION_STEPS, g: float = G, *,
               profiles: pd.DataFrame | None = None,
               window: tuple[float, float] | None = None) -> pd.DataFrame:
    """Per step edge (numbered from the crest, 1 = first): Y90/dc, V90/Vc and the checks.

    Y90 and V90 are those of the time-mean profile (``means`` from :func:`mean_profiles`),
    as a phase-detection probe measures them (:func:`postproc.hydraulics.mean_profile_y90`);
    with ``profiles`` (``PREFIX_SpillwayProfiles.csv``) and ``window`` also their standard
    errors by batch means. Beside them, the ``... snapshots`` columns hold the window mean and
    standard deviation of the snapshots' own Y90 and V90 (``Y90_k``, ``V90_k`` of
    ``summary``, ``PREFIX_SpillwaySummary.csv``, k = step - 1). The continuity and energy
    checks use the time-mean profile's Y90, V90, N and Cmean.
    """
    dc, vc = critical_depth(q, g), critical_velocity(q, g)
    by = summary.set_index("quantity")

    def stat(name: str, col: str) -> float:
        return float(by.loc[name, col]) if name in by.index else math.nan

    rows = []
    for step in steps:
        k = step - 1
        y90s, v90s = stat(f"Y90_{k}", "mean"), stat(f"V90_{k}", "mean")
        prof = means.get(k)
        y90 = v90 = c_mean = n = q90 = y90_se = v90_se = math.nan
        if prof is not None:
            y90, v90 = y90_v90(prof["y"].to_numpy(), prof["C"].to_numpy(),
                               prof["V"].to_numpy())
            c_mean, n, q90 = profile_shape(prof["y"].to_numpy(), prof["C"].to_numpy(),
                                           prof["V"].to_numpy(), y90, v90)
            if profiles is not None and window is not None:
                _, _, y90_se, v90_se, _ = mean_profile_y90(*profile_arrays(profiles, k),
                                                           window)
        product = (y90 / dc) * (v90 / vc)
        model = continuity_product(n, c_mean) if math.isfinite(n) else math.nan
        bound = energy_bound(step, step_h, dc)
        rows.append({
            "step": step, "Y90 [m]": y90, "Y90 sem [m]": y90_se, "Y90/dc": y90 / dc,
            "V90 [m/s]": v90, "V90 sem [m/s]": v90_se, "V90/Vc": v90 / vc,
            "Y90 snapshots [m]": y90s, "Y90 snapshots std [m]": stat(f"Y90_{k}", "std"),
            "Y90/dc snapshots": y90s / dc,
            "V90 snapshots [m/s]": v90s, "V90 snapshots std [m/s]": stat(f"V90_{k}", "std"),
            "V90/Vc snapshots": v90s / vc,
            "Cmean": c_mean, "N": n, "q90/q": q90 / q,
            "(Y90/dc)(V90/Vc)": product, "(N+1)/(N(1-Cmean))": model,
            "continuity ok": bool(math.isfinite(product) and product > 1.0),
            "energy bound": bound,
            "energy ok": bool(math.isfinite(v90) and v90 / vc <= bound),
        })
    return pd.DataFrame(rows)


@dataclass
class ReportInputs:
    """What the report reads from a finished run (see :func:`load_inputs`)."""

    spillway: dict[str, Any]
    table: pd.DataFrame
    summary: pd.DataFrame
    profiles: pd.DataFrame
    gencase: dict[str, Any] = field(default_factory=dict)
    run: dict[str, Any] = field(default_factory=dict)


def _read_csv(path: Path) -> pd.DataFrame:
    try:
        return pd.read_csv(path, sep=SEP)
    except (OSError, pd.errors.ParserError, pd.errors.EmptyDataError) as exc:
        raise ReportError(f"{path}: cannot read ({exc})") from None


def _read_json(path: Path, required: bool = True) -> dict[str, Any]:
    if not path.is_file():
        if required:
            raise ReportError(f"{path}: not found")
        return {}
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as exc:
        raise ReportError(f"{path}: cannot read ({exc})") from None


def load_inputs(spillway_json: str | os.PathLike, measure_prefix: str | os.PathLike,
                out_dir: str | os.PathLike | None = None) -> ReportInputs:
    """Read the spillway geometry, the three ``measuretool`` tables and the run summaries."""
    prefix = str(measure_prefix)
    inputs = ReportInputs(
        spillway=_read_json(Path(spillway_json)),
        table=_read_csv(Path(f"{prefix}_Spillway.csv")),
        summary=_read_csv(Path(f"{prefix}_SpillwaySummary.csv")),
        profiles=_read_csv(Path(f"{prefix}_SpillwayProfiles.csv")),
    )
    if out_dir is not None:
        out = Path(out_dir)
        found = sorted(out.glob("*.gencase.json"))
        inputs.gencase = _read_json(found[0]) if found else {}
        inputs.run = _read_json(out / "run.json", required=False)
    return inputs


# --------------------------------------------------------------------------------------------
# figures


def _pyplot():
    """matplotlib.pyplot on the Agg backend (no display needed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path: str | os.PathLike) -> Path:
    import io

    from xmlcase.fileio import atomic_write_bytes

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=120)
    _pyplot().close(fig)
    return atomic_write_bytes(path, buf.getvalue())


def steps_png(path: str | os.PathLike, steps: pd.DataFrame) -> Path:
    """Y90/dc and V90/Vc per step edge, with the energy bound of V90/Vc.

    Filled: of the time-mean profile (+- 2 standard errors); open: the mean of the snapshots'
    own values (+- their standard deviation).
    """
    plt = _pyplot()

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(9, 4))
    for ax, name, unit, ref in ((ax1, "Y90", "[m]", "dc"), (ax2, "V90", "[m/s]", "Vc")):
        scale = steps[f"{name}/{ref}"] / steps[f"{name} {unit}"]
        ax.errorbar(steps["step"], steps[f"{name}/{ref}"],
                    yerr=2.0 * steps[f"{name} sem {unit}"] * scale, fmt="o-", capsize=3,
                    label="time-mean profile")
        snap_scale = steps[f"{name}/{ref} snapshots"] / steps[f"{name} snapshots {unit}"]
        ax.errorbar(steps["step"], steps[f"{name}/{ref} snapshots"],
                    yerr=steps[f"{name} snapshots std {unit}"] * snap_scale, fmt="o--",
                    mfc="none", capsize=3, label="mean of the snapshots")
    ax1.set_xlabel("step edge")
    ax1.set_ylabel("Y90 / dc")
    ax1.legend(fontsize="small")
    ax2.plot(steps["step"], steps["energy bound"], "k--", label="frictionless bound")
    ax2.set_xlabel("step edge")
    ax2.set_ylabel("V90 / Vc")
    ax2.legend(fontsize="small")
    fig.tight_layout()
    return _save(fig, path)


def series_png(path: str | os.PathLike, table: pd.DataFrame, window: tuple[float, float],
               q: float, steps: Sequence[int] = VALIDATION_STEPS) -> Path:
    """Discharges q1, q2 and Y90 on the compared steps against time, averaging window shaded."""
    plt = _pyplot()

    t = table["Time [s]"]
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for col in ("q1", "q2"):
        if col in table:
            ax1.plot(t, table[col], label=col)
    ax1.axhline(q, color="k", ls="--", lw=1, label="q imposed")
    ax1.set_ylabel("q [m^2/s]")
    ax1.legend(fontsize="small")
    for s in steps:
        col = f"Y90_{s - 1}"
        if col in table:
            ax2.plot(t, table[col], label=f"step {s}")
    ax2.set_ylabel("snapshot Y90 [m]")
    ax2.set_xlabel("t [s]")
    ax2.legend(fontsize="small", ncol=3)
    for ax in (ax1, ax2):
        ax.axvspan(window[0], window[1], color="0.9", zorder=0)
    fig.tight_layout()
    return _save(fig, path)


def profile_figure(path: str | os.PathLike, means: dict[int, pd.DataFrame],
                   steps: Sequence[int] = VALIDATION_STEPS) -> Path | None:
    """C and V/V90 against y/Y90 of the time-mean profiles (``postproc.pictures.profiles_png``)."""
    from postproc.pictures import profiles_png

    keys = [s - 1 for s in steps if s - 1 in means]
    if not keys:
        return None
    y = means[keys[0]]["y"].to_numpy()
    c = np.stack([np.interp(y, means[k]["y"], means[k]["C"]) for k in keys])
    v = np.stack([means[k]["V"].to_numpy() if len(means[k]) == len(y)
                  else np.interp(y, means[k]["y"], means[k]["V"]) for k in keys])
    y90 = np.empty(len(keys))
    v90 = np.empty(len(keys))
    for i in range(len(keys)):
        y90[i], v90[i] = y90_v90(y, c[i], v[i])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return profiles_png(path, y, c, v, y90, v90, labels=[f"step {k + 1}" for k in keys])


# --------------------------------------------------------------------------------------------
# markdown


def _f(x: Any, fmt: str = ".3f") -> str:
    try:
        xf = float(x)
    except (TypeError, ValueError):
        return str(x)
    return format(xf, fmt) if math.isfinite(xf) else "n/a"


def _ok(flag: bool) -> str:
    return "yes" if flag else "**NO**"


def markdown(*, steps: pd.DataFrame, regime: FlowRegime, q: float, step_h: float,
             window: tuple[float, float], settings: dict[str, Any], gencase: dict[str, Any],
             run: dict[str, Any], timings: dict[str, float], figures: Sequence[str],
             notes: Sequence[str] = (), command: str = "", g: float = G,
             discharges: dict[str, tuple[float, float]] | None = None,
             criteria: FlowCriteria | None = None) -> str:
    """The text of ``REPORT.md``; ``discharges`` maps q1, q2 to their window mean and std."""
    discharges = discharges or {}
    dc, vc = critical_depth(q, g), critical_velocity(q, g)
    lines = ["# stepsph demo: University of Queensland stepped chute, run Q22", ""]
    if command:
        lines += [f"Command: `{command}`", ""]
    lines += [
        "Chanson & Toombes (2002) chute: 10 steps 0.10 m high x 0.25 m long (21.8 deg), 0.60 m "
        f"broad-crested weir, 2-D (1 m wide). Unit discharge q = {q:g} m^2/s: "
        f"dc = (q^2/g)^(1/3) = {dc:.4f} m, Vc = (g q)^(1/3) = {vc:.3f} m/s.", "",
        "## Run", "",
        "| quantity | value |", "|---|---|",
        f"| particle spacing dp | {_f(settings.get('dp'), 'g')} m |",
    ]
    if run.get("particles") is not None or gencase.get("total") is not None:
        gc = {k: gencase.get(k, "n/a") for k in ("bound", "fluid", "buffer")}
        lines.append(f"| particles at start | {run.get('particles', gencase.get('total'))} "
                     f"(boundary {gc['bound']}, fluid {gc['fluid']}, inlet/outlet buffer "
                     f"{gc['buffer']}) |")
    if run.get("particles_end") is not None:
        lines.append(f"| particles at the end | {run['particles_end']} "
                     f"({run.get('particles_out', 0)} left the domain) |")
    t_sim = run.get("time_simulated", settings.get("tmax"))
    lines.append(f"| simulated time | {_f(t_sim, 'g')} s |")
    if run.get("steps") is not None:
        lines.append(f"| time steps | {run['steps']} |")
    lines.append(f"| threads | {settings.get('threads', 'n/a')} |")
    if run.get("wall_s") is not None:
        lines.append(f"| solver wall time | {_f(run['wall_s'], '.1f')} s (of which compile "
                     f"{_f(run.get('compile_s'), '.1f')} s), "
                     f"{_f(run.get('particle_steps_per_s', 0) / 1e6, '.3f')} M particle-steps/s |")
    for name, sec in timings.items():
        lines.append(f"| {name} | {_f(sec, '.1f')} s |")
    lines.append(f"| averaging window | {_f(window[0], 'g')} to {_f(window[1], 'g')} s |")
    for key, where in (("q1", "section 1-1, reservoir"), ("q2", "section 2-2, chute foot"),
                       ("q2p", "section 2-2, counted by particle between snapshots")):
        if key in discharges:
            mean, std = discharges[key]
            lines.append(f"| discharge {key} ({where}) | {_f(mean, '.4f')} +- {_f(std, '.4f')} "
                         f"m^2/s ({_f(mean / q * 100, '.0f')} % of the imposed q) |")
    crit = flow_criteria_text(criteria) if criteria is not None else []
    lines += crit
    lines += ["", "## Flow regime (validation-data.md 3.2)", "",
              f"dc/h = {regime.dc_over_h:.3f}; Rajaratnam (1990), skimming once dc/h > 0.8: "
              f"**{'skimming' if regime.rajaratnam_skimming else 'nappe/transition'}**. "
              f"Ohtsu, Yasuda & Takahashi (2004), skimming when h/dc <= (7/6)(tan theta)^(1/6) "
              f"= {regime.ohtsu_limit:.3f} (tan theta = {regime.tan_theta:.3f}), here h/dc = "
              f"{1.0 / regime.dc_over_h:.3f}: "
              f"**{'skimming' if regime.ohtsu_skimming else 'nappe/transition'}**. "
              f"Regime: {regime.verdict}.", ""]
    lines += ["## Y90/dc and V90/Vc on steps 3-8", "",
              "Step edges numbered from the crest. Y90 is the depth normal to the "
              "pseudo-bottom where the time-mean air concentration over the averaging window "
              "reaches 0.9, V90 the time-mean velocity there, as a phase-detection probe "
              "measures them (Chanson & Toombes 2002); +- the standard error by batch means. "
              "Beside them, the window mean (+- standard deviation) of each snapshot's own Y90 "
              "and V90: lower where the flow leaves the edge as a jet with air under it (such a "
              "snapshot has C >= 0.9 at the bed and so its Y90 there).", "",
              "| step | Y90/dc | V90/Vc | Y90/dc, snapshots | V90/Vc, snapshots |",
              "|---|---|---|---|---|"]
    for _, row in steps.iterrows():
        lines.append(f"| {row['step']} | {_f(row['Y90/dc'])} +- "
                     f"{_f(row['Y90 sem [m]'] / dc)} | {_f(row['V90/Vc'])} +- "
                     f"{_f(row['V90 sem [m/s]'] / vc)} | {_f(row['Y90/dc snapshots'])} +- "
                     f"{_f(row['Y90 snapshots std [m]'] / dc)} | "
                     f"{_f(row['V90/Vc snapshots'])} +- "
                     f"{_f(row['V90 snapshots std [m/s]'] / vc)} |")
    lines += ["", "Published comparison: the reference material of this project "
              "(validation-data.md) does not give the UQ measured Y90/dc and V90/Vc per step, "
              "only the seed study's mean relative errors against them on steps 3-8: "
              f"{SEED_ERROR_Y90:g} % for depth and {SEED_ERROR_V90:g} % for velocity "
              "(DualSPHysics, two-phase, dp = 0.005 m, 20 s). No error against the measurements "
              "is therefore computed here.", ""]
    lines += ["## Plausibility checks (validation-data.md 3.4)", "",
              "Continuity: (Y90/dc)(V90/Vc) must exceed 1; with V = V90 (y/Y90)^(1/N) and the "
              "mean air concentration Cmean below Y90 it equals (N+1)/(N(1-Cmean)), N and Cmean "
              "taken from the time-mean profile; q90/q is the discharge of that profile over "
              "the imposed one. Energy: V90/Vc <= sqrt(2(k h/dc + 1.5)) at step k.", "",
              "| step | (Y90/dc)(V90/Vc) | > 1 | N | Cmean | (N+1)/(N(1-Cmean)) | q90/q | "
              "V90/Vc | bound | within |",
              "|---|---|---|---|---|---|---|---|---|---|"]
    for _, row in steps.iterrows():
        lines.append(f"| {row['step']} | {_f(row['(Y90/dc)(V90/Vc)'])} | "
                     f"{_ok(row['continuity ok'])} | {_f(row['N'], '.2f')} | "
                     f"{_f(row['Cmean'])} | {_f(row['(N+1)/(N(1-Cmean))'])} | "
                     f"{_f(row['q90/q'])} | {_f(row['V90/Vc'])} | "
                     f"{_f(row['energy bound'], '.2f')} | {_ok(row['energy ok'])} |")
    n_c = int(steps["continuity ok"].sum())
    n_e = int(steps["energy ok"].sum())
    lines += ["", f"Continuity check passed on {n_c} of {len(steps)} steps, energy bound on "
              f"{n_e} of {len(steps)}.", ""]
    if notes:
        lines += ["## Notes", ""] + [f"- {n}" for n in notes] + [""]
    if figures:
        lines += ["## Figures", ""] + [f"![{Path(f).stem}]({Path(f).name})" for f in figures]
        lines.append("")
    lines += ["Files: `steps.csv` (this table), `UQChute_Spillway.csv` (per snapshot), "
              "`UQChute_SpillwaySummary.csv` (window means), `UQChute_SpillwayProfiles.csv` "
              "(C and V profiles).", ""]
    return "\n".join(lines)


def flow_criteria_text(c: FlowCriteria) -> list[str]:
    """The report's section on whether the flow is established and resolved."""
    def verdict(ok: bool, value: float) -> str:
        return "not measured" if not math.isfinite(value) else ("**yes**" if ok else "**NO**")

    return ["", "## Established and resolved flow", "",
            "| criterion | measured | holds |", "|---|---|---|",
            f"| q2 within {Q2_TOLERANCE:.0%} of q (counted by particle through section 2-2 "
            f"over the window) | q2/q = {_f(c.q2_over_q)} (interpolated, mean of the "
            f"snapshots: {_f(c.q2_interpolated_over_q)}) | {verdict(c.q2_ok, c.q2_over_q)} |",
            f"| storage between sections 1-1 and 2-2 steady: abs(dV12/dt) <= "
            f"{STORAGE_TOLERANCE:.0%} q | (dV12/dt)/q = {_f(c.storage_over_q)} | "
            f"{verdict(c.storage_ok, c.storage_over_q)} |",
            f"| Y90 on steps 3-8 spans >= {MIN_Y90_DP:g} dp (Y90 of the time-mean profile) | "
            f"smallest Y90/dp = {_f(c.min_y90_dp, '.1f')} (mean of the snapshots' Y90: "
            f"{_f(c.min_y90_snapshots_dp, '.1f')}) | {verdict(c.y90_ok, c.min_y90_dp)} |", "",
            "The run resolves an established flow: " + ("**yes**." if c.all_ok else
            "**no** (see the rows above: run longer with --tmax, or finer with --dp)."), ""]


def write_markdown(path: str | os.PathLike, text: str) -> Path:
    """Write ``REPORT.md`` atomically."""
    return atomic_write_text(path, text)


# --------------------------------------------------------------------------------------------
# the whole report


def _step_geometry(spillway: dict[str, Any]) -> tuple[float, float]:
    """Step height and length from the first two step edges of the spillway JSON."""
    edges = np.asarray(spillway.get("edges", []), dtype=np.float64)
    if edges.ndim != 2 or len(edges) < 2:
        raise ReportError("spillway JSON: 'edges' needs at least two step edges")
    return float(edges[0, 1] - edges[1, 1]), float(edges[1, 0] - edges[0, 0])


def _discharges(summary: pd.DataFrame) -> dict[str, tuple[float, float]]:
    by = summary.set_index("quantity")
    return {k: (float(by.loc[k, "mean"]), float(by.loc[k, "std"]))
            for k in ("q1", "q2", "q2p") if k in by.index}


def write_demo_report(rep_dir: str | os.PathLike, spillway_json: str | os.PathLike,
                      measure_prefix: str | os.PathLike, out_dir: str | os.PathLike | None,
                      *, timings: dict[str, float] | None = None,
                      settings: dict[str, Any] | None = None, notes: Sequence[str] = (),
                      command: str = "", steps: Sequence[int] = VALIDATION_STEPS) -> Path:
    """Write ``REPORT.md``, ``steps.csv``, copies of the measuretool tables and the figures.

    Figures: ``snapshot.png`` (last snapshot coloured by |v|, when ``out_dir/data`` has one),
    ``profiles.png`` (time-mean C and V/V90 against y/Y90), ``steps.png`` (Y90/dc, V90/Vc per
    step with the energy bound) and ``series.png`` (q1, q2, Y90 against time). Returns the
    path of ``REPORT.md``.
    """
    import shutil

    settings = dict(settings or {})
    g = float(settings.get("params", {}).get("gravity", G))
    inputs = load_inputs(spillway_json, measure_prefix, out_dir)
    q = inputs.spillway.get("q")
    if q is None:
        raise ReportError(f"{spillway_json}: no 'q' (the imposed unit discharge)")
    q = float(q)
    step_h, step_l = _step_geometry(inputs.spillway)
    summ = inputs.summary
    if summ.empty or "t_start [s]" not in summ:
        raise ReportError(f"{measure_prefix}_SpillwaySummary.csv: no averaging window")
    window = (float(summ["t_start [s]"].iloc[0]), float(summ["t_end [s]"].iloc[0]))
    means = mean_profiles(inputs.profiles, window)
    table = step_table(summ, means, q, step_h, steps, g, profiles=inputs.profiles,
                       window=window)
    regime = flow_regime(q, step_h, step_l, g)

    rep = Path(rep_dir)
    rep.mkdir(parents=True, exist_ok=True)
    atomic_write_text(rep / "steps.csv", table.to_csv(sep=SEP, index=False))
    prefix = str(measure_prefix)
    for suffix in ("_Spillway.csv", "_SpillwaySummary.csv", "_SpillwayProfiles.csv"):
        shutil.copyfile(f"{prefix}{suffix}", rep / f"{Path(prefix).name}{suffix}")
    figures: list[Path] = []
    if out_dir is not None:
        from solver.snapshot import SnapshotError, list_snapshots, read_snapshot

        snaps = list_snapshots(Path(out_dir) / "data")
        if snaps:
            from postproc.pictures import snapshot_png

            try:
                figures.append(snapshot_png(read_snapshot(snaps[-1]), rep / "snapshot.png"))
            except SnapshotError as exc:
                raise ReportError(str(exc)) from None
    prof = profile_figure(rep / "profiles.png", means, steps)
    if prof is not None:
        figures.append(prof)
    figures.append(steps_png(rep / "steps.png", table))
    figures.append(series_png(rep / "series.png", inputs.table, window, q, steps))
    dp = settings.get("dp")
    criteria = flow_criteria(summ, table, q, float(dp)) if dp else None
    text = markdown(steps=table, regime=regime, q=q, step_h=step_h, window=window,
                    settings=settings, gencase=inputs.gencase, run=inputs.run,
                    timings=dict(timings or {}), figures=[str(f) for f in figures], notes=notes,
                    command=command, g=g, discharges=_discharges(summ), criteria=criteria)
    return write_markdown(rep / "REPORT.md", text)
