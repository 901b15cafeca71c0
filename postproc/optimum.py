"""Optimal step count of a parametric stepped-spillway study (method.md section 3).

For every combination of unit discharge q and slope alpha the dissipation rate eta(N) is known
at a few step counts N. The analysis, in the order of method.md section 3:

1. **Interpolation.** eta(N) is interpolated with Akima's method (Akima 1970, *J. ACM* 17(4),
   589-602; ``scipy.interpolate.Akima1DInterpolator``, ``method="akima"``, or the modified
   ``"makima"``), a piecewise cubic that does not oscillate between the knots.
2. **Maximum.** The interpolant is a piecewise polynomial, so its maximum over [N_min, N_max] is
   found exactly among the roots of its derivative, the knots and the ends, then checked
   against a dense evaluation (2001 points). ``at_boundary`` flags an optimum at the smallest
   or largest N: the true optimum may lie outside the range studied.
3. **Outlier rejection.** Chauvenet's criterion (Taylor 1997, *An Introduction to Error
   Analysis*, section 6.2), iterated: with n kept optima of mean m and sample standard
   deviation s, the optimum x farthest from m is discarded when n * P(|Z| >= |x - m| / s) < 0.5
   (Z standard normal), and the test is repeated on the rest until nothing is discarded or
   three optima remain. ``sigma:K`` discards, iterated in the same way, the farthest optimum
   beyond K standard deviations; ``none`` keeps all.
4. **Confidence interval** of the mean optimal N (Student t, n - 1 degrees of freedom):
   m +- t_{(1 + c)/2, n - 1} s / sqrt(n), c = 0.999 by default (the study's 99.9 %).
5. **Band of N that serves most combinations**, reported two ways:
   ``band_optima``: the shortest interval of N holding at least ``share`` (default 0.5) of the
   kept optima; ``band_near_optimal``: the contiguous N range, around the N that is
   near-optimal for the most combinations, over which at least ``share`` of *all* combinations
   have eta(N) >= eta_max - ``tol`` (default 0.5 percentage points).
6. **Does the grid resolve N?** Where the table has ``eta_sem`` (the standard error of each
   run's window mean, by batch means, as ``stepsph sweep`` records it), each combination gets
   its N effect in standard errors and whether its runs show an interior maximum beyond
   :data:`Z_RESOLVED` standard errors (:func:`n_effect`), and a 95 % interval of its optimal N
   from a parametric bootstrap of the knots (:func:`optimum_spread`).

>>> from postproc.optimum import analyse_optimum  # doctest: +SKIP
>>> res = analyse_optimum(pd.read_csv("results.csv"))  # doctest: +SKIP
>>> res.combos[["q", "alpha", "N_opt", "eta_max"]]  # doctest: +SKIP
"""

from __future__ import annotations

import io
import json
import math
import os
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from postproc.errors import MeasureError
from xmlcase.fileio import atomic_write_bytes, atomic_write_text, read_text

REQUIRED = ("q", "alpha", "N", "eta")
DENSE = 2001
#: optional column: standard error of a run's eta [percentage points]
SEM = "eta_sem"
#: Monte Carlo draws of :func:`optimum_spread`
DRAWS = 2000
#: standard errors of a difference that make it resolved (about 95 % two-sided)
Z_RESOLVED = 2.0


class OptimumError(MeasureError):
    """A table that cannot be analysed (the message names the file, column or combination)."""


@dataclass
class OptimumSummary:
    """Statistics over the optimal step counts of all (q, alpha) combinations."""

    n_combinations: int
    n_kept: int
    rejected: list[dict[str, float]]
    reject_rule: str
    N_opt_mean: float
    N_opt_std: float
    confidence: float
    t_value: float
    ci_low: float
    ci_high: float
    share: float
    band_optima: tuple[float, float]
    tol: float
    band_near_optimal: tuple[float, float]
    best_N_near_optimal: float
    best_N_coverage: float
    eta_max_mean: float
    method: str
    #: combinations whose runs show an interior maximum beyond Z_RESOLVED standard errors
    #: (:func:`n_effect`); None when the table has no standard errors
    n_resolved: int | None = None
    notes: list[str] = field(default_factory=list)


@dataclass
class OptimumResult:
    """Per-combination optima (``combos``), the summary, and the interpolants for the plots."""

    combos: pd.DataFrame
    summary: OptimumSummary
    knots: dict[tuple[float, float], tuple[np.ndarray, np.ndarray]]
    interpolants: dict[tuple[float, float], Any]
    #: standard errors of the knots' eta (NaN where the table has none)
    sem: dict[tuple[float, float], np.ndarray] = field(default_factory=dict)


# --------------------------------------------------------------------------------------------
# reading and checking


def read_table(path: str | os.PathLike) -> pd.DataFrame:
    """Read a results table (``,`` or ``;`` separated); errors name the file."""
    path = Path(path)
    if not path.is_file():
        raise OptimumError(f"{path}: table not found")
    text = read_text(path, OptimumError)
    head = text.split("\n", 1)[0]
    sep = ";" if head.count(";") > head.count(",") else ","
    lines = text.rstrip("\n").split("\n")
    if not text.endswith("\n") and len(lines) > 1 and lines[-1].count(sep) < head.count(sep):
        # a row cut short: a copy or a write that did not finish, not a smaller table
        raise OptimumError(f"{path}: line {len(lines)} has {lines[-1].count(sep) + 1} fields, "
                           f"the header {head.count(sep) + 1}: the file looks truncated")
    try:
        return pd.read_csv(io.StringIO(text), sep=sep)
    except (pd.errors.ParserError, pd.errors.EmptyDataError) as exc:
        raise OptimumError(f"{path}: not a readable CSV table ({exc})") from None


def check_table(table: pd.DataFrame, source: str = "table") -> tuple[pd.DataFrame, list[str]]:
    """Validate and clean: the four columns, numeric values, >= 3 N values per combination.

    An optional ``eta_sem`` column (standard error of each run's eta, as ``stepsph sweep``
    writes it) is carried along; repeated points combine it as sqrt(mean(SE^2) / k).

    Rows with an empty ``eta`` (runs that failed) are dropped and noted; repeated (q, alpha, N)
    rows are averaged and noted. A non-numeric cell is an error naming its column and the line
    of the file (header = line 1).

    Returns
    -------
    clean : DataFrame
        Columns q, alpha, N, eta, n_samples, eta_sem (NaN where the table has no standard
        errors); sorted.
    notes : list of str
    """
    missing = [c for c in REQUIRED if c not in table.columns]
    if missing:
        raise OptimumError(f"{source}: missing column(s) {missing}; need {list(REQUIRED)} "
                           f"(found {list(map(str, table.columns))})")
    notes: list[str] = []
    data = pd.DataFrame(index=table.index)
    for col in REQUIRED:
        raw = table[col]
        num = pd.to_numeric(raw, errors="coerce")
        bad = num.isna() & raw.notna() & (raw.astype(str).str.strip() != "")
        if bad.any():
            i = int(np.flatnonzero(bad.to_numpy())[0])
            raise OptimumError(f"{source}: line {i + 2}: column {col!r}: {raw.iloc[i]!r} is not "
                               "a number")
        data[col] = num.astype(np.float64)
    empty_key = data[["q", "alpha", "N"]].isna().any(axis=1)
    if empty_key.any():
        i = int(np.flatnonzero(empty_key.to_numpy())[0])
        raise OptimumError(f"{source}: line {i + 2}: empty q, alpha or N")
    no_eta = data["eta"].isna()
    if no_eta.any():
        notes.append(f"{int(no_eta.sum())} row(s) without eta (failed runs) left out")
        data = data[~no_eta]
    if not np.all(np.isfinite(data[list(REQUIRED)].to_numpy())):
        raise OptimumError(f"{source}: infinite values in q, alpha, N or eta")
    if len(data) == 0:
        raise OptimumError(f"{source}: no row with an eta value")
    if SEM in table.columns:
        # the standard error of each run's window mean (batch means, postproc.hydraulics);
        # optional: a table without it (or with empty cells) is analysed without it
        data[SEM] = pd.to_numeric(table.loc[data.index, SEM], errors="coerce").astype(
            np.float64)
        data["_var"] = data[SEM] ** 2
    grouped = data.groupby(["q", "alpha", "N"], as_index=False).agg(
        eta=("eta", "mean"), n_samples=("eta", "size"),
        **({"_var": ("_var", "mean")} if SEM in data else {}))
    if "_var" in grouped:
        # the mean of k runs has the variance mean(SE_i^2) / k
        grouped[SEM] = np.sqrt(grouped.pop("_var") / grouped["n_samples"])
    else:
        grouped[SEM] = np.nan
    if (grouped["n_samples"] > 1).any():
        notes.append(f"{int((grouped['n_samples'] > 1).sum())} repeated (q, alpha, N) point(s) "
                     "averaged")
    counts = grouped.groupby(["q", "alpha"])["N"].size()
    few = counts[counts < 3]
    if len(few):
        (q, a), n = few.index[0], int(few.iloc[0])
        raise OptimumError(f"{source}: combination q = {q:g}, alpha = {a:g} has {n} N value(s); "
                           "need at least 3 for the interpolation")
    return grouped.sort_values(["q", "alpha", "N"]).reset_index(drop=True), notes


# --------------------------------------------------------------------------------------------
# per-combination maximum


def interpolant(n: np.ndarray, eta: np.ndarray, method: str = "akima"):
    """Akima interpolant of eta(N) (``method`` ``"akima"`` or ``"makima"``); ``eta`` may have a
    second axis (several curves through the same N at once)."""
    from scipy.interpolate import Akima1DInterpolator

    if method not in ("akima", "makima"):
        raise OptimumError(f"interpolation method {method!r}: expected 'akima' or 'makima'")
    return Akima1DInterpolator(np.asarray(n, float), np.asarray(eta, float), method=method)


def curve_maximum(n: np.ndarray, eta: np.ndarray, method: str = "akima"
                  ) -> tuple[float, float, bool, Any]:
    """N and eta at the maximum of the Akima interpolant over [min N, max N].

    Candidates: the real roots of the derivative inside the range (exact for the piecewise
    cubic), the knots and a dense evaluation of ``DENSE`` points; the best candidate wins.

    Returns
    -------
    n_opt, eta_max, at_boundary, interpolant
    """
    n = np.asarray(n, dtype=np.float64)
    eta = np.asarray(eta, dtype=np.float64)
    f = interpolant(n, eta, method)
    lo, hi = float(n.min()), float(n.max())
    roots = np.asarray(f.derivative().roots(extrapolate=False), dtype=np.float64)
    roots = roots[np.isfinite(roots) & (roots >= lo) & (roots <= hi)]
    cand = np.concatenate([roots, n, np.linspace(lo, hi, DENSE)])
    vals = f(cand)
    k = int(np.nanargmax(vals))
    n_opt = float(cand[k])
    span = hi - lo
    at_boundary = bool(min(n_opt - lo, hi - n_opt) <= 1e-9 * span)
    return n_opt, float(vals[k]), at_boundary, f


def n_effect(n: np.ndarray, eta: np.ndarray, sem: np.ndarray) -> dict[str, Any]:
    """How well one combination's runs resolve the effect of N against their uncertainty.

    With the runs' eta_i and standard errors SE_i (of their window means):

    * ``N_effect`` = max eta - min eta over N [percentage points];
    * ``effect_over_se`` = N_effect / sqrt(SE_max^2 + SE_min^2), the range in standard errors
      of the difference between the two runs (independent runs);
    * ``optimum_resolved``: the best run is not at an end of the N range and beats each end
      run by more than :data:`Z_RESOLVED` standard errors of their difference (about 95 %
      two-sided for a normal error), i.e. the data show a maximum inside the range.

    NaN / False where a standard error is missing.
    """
    n = np.asarray(n, dtype=np.float64)
    eta = np.asarray(eta, dtype=np.float64)
    sem = np.asarray(sem, dtype=np.float64)
    if not np.all(np.isfinite(sem)):
        return {"N_effect": float(eta.max() - eta.min()), "eta_sem": math.nan,
                "effect_over_se": math.nan, "optimum_resolved": False}
    order = np.argsort(n)
    eta, sem = eta[order], sem[order]
    hi, lo = int(np.argmax(eta)), int(np.argmin(eta))
    diff_se = math.hypot(sem[hi], sem[lo])
    z = (eta[hi] - eta[lo]) / diff_se if diff_se > 0 else math.inf
    interior = 0 < hi < len(eta) - 1
    resolved = bool(interior and all(
        eta[hi] - eta[e] > Z_RESOLVED * math.hypot(sem[hi], sem[e]) for e in (0, len(eta) - 1)))
    return {"N_effect": float(eta[hi] - eta[lo]), "eta_sem": float(np.sqrt(np.mean(sem ** 2))),
            "effect_over_se": float(z), "optimum_resolved": resolved}


def optimum_spread(n: np.ndarray, eta: np.ndarray, sem: np.ndarray, method: str = "akima",
                   draws: int = DRAWS, seed: int = 0) -> tuple[float, float]:
    """2.5 and 97.5 percentiles of the Akima optimum N when each knot's eta is redrawn.

    Parametric bootstrap (Efron & Tibshirani 1993, *An Introduction to the Bootstrap*, chapter
    6): eta_i* ~ Normal(eta_i, SE_i) independently, the optimum of the interpolant through the
    eta_i* found on the dense grid of :func:`curve_maximum`, ``draws`` times with a fixed seed
    (reproducible).
    An interval spanning the N range says the data do not locate an optimum. (NaN, NaN)
    without standard errors.
    """
    sem = np.asarray(sem, dtype=np.float64)
    if not np.all(np.isfinite(sem)):
        return math.nan, math.nan
    rng = np.random.default_rng(seed)
    n = np.asarray(n, dtype=np.float64)
    eta = np.asarray(eta, dtype=np.float64)
    order = np.argsort(n)
    n, eta, sem = n[order], eta[order], sem[order]
    ys = eta[:, None] + sem[:, None] * rng.standard_normal((len(eta), draws))
    # all draws as one vector-valued interpolant, maximised on the dense grid (spacing
    # (max N - min N) / 2000: far below any interval this can resolve)
    xx = np.linspace(n[0], n[-1], DENSE)
    vals = interpolant(n, ys, method)(xx)
    opts = xx[np.argmax(vals, axis=0)]
    lo, hi = np.percentile(opts, [2.5, 97.5])
    return float(lo), float(hi)


# --------------------------------------------------------------------------------------------
# statistics


def _normal_two_sided_tail(z: float) -> float:
    """P(|Z| >= z) for a standard normal Z."""
    return math.erfc(z / math.sqrt(2.0))


def reject_outliers(x: np.ndarray, rule: str = "chauvenet") -> np.ndarray:
    """Boolean mask of the values kept by the iterated rejection ``rule``.

    ``"chauvenet"``: discard the farthest value while n * P(|Z| >= |x - m| / s) < 0.5;
    ``"sigma:K"``: discard the farthest value while |x - m| > K s; ``"none"``: keep all.
    m and s (ddof = 1) are recomputed after every discard; at least three values are kept.
    """
    x = np.asarray(x, dtype=np.float64)
    keep = np.ones(len(x), dtype=bool)
    kind, _, arg = rule.partition(":")
    if kind == "none":
        return keep
    if kind == "sigma":
        try:
            k_sigma = float(arg)
        except ValueError:
            raise OptimumError(f"outlier rule {rule!r}: expected sigma:K with K a number") from None
        if not k_sigma > 0:
            raise OptimumError(f"outlier rule {rule!r}: K must be > 0")
    elif kind != "chauvenet" or arg:
        raise OptimumError(f"outlier rule {rule!r}: expected chauvenet, sigma:K or none")
    while keep.sum() > 3:
        xs = x[keep]
        m, s = xs.mean(), xs.std(ddof=1)
        if not s > 0:
            break
        dev = np.where(keep, np.abs(x - m), -1.0)
        j = int(np.argmax(dev))
        z = dev[j] / s
        if kind == "chauvenet":
            out = keep.sum() * _normal_two_sided_tail(z) < 0.5
        else:
            out = z > k_sigma
        if not out:
            break
        keep[j] = False
    return keep


def confidence_interval(x: np.ndarray, confidence: float = 0.999
                        ) -> tuple[float, float, float, float, float]:
    """Student-t interval of the mean: (mean, std, t, low, high).

    low, high = mean -+ t_{(1 + c)/2, n - 1} s / sqrt(n); NaN bounds for fewer than 2 values.
    """
    from scipy.stats import t as student_t

    if not 0.0 < confidence < 1.0:
        raise OptimumError(f"confidence {confidence!r}: expected a value in (0, 1), e.g. 0.999")
    x = np.asarray(x, dtype=np.float64)
    n = len(x)
    m = float(x.mean()) if n else math.nan
    if n < 2:
        return m, math.nan, math.nan, math.nan, math.nan
    s = float(x.std(ddof=1))
    t = float(student_t.ppf(0.5 * (1.0 + confidence), n - 1))
    half = t * s / math.sqrt(n)
    return m, s, t, m - half, m + half


def shortest_band(x: np.ndarray, share: float = 0.5) -> tuple[float, float]:
    """Shortest interval [lo, hi] holding at least ceil(share * n) of the values x."""
    x = np.sort(np.asarray(x, dtype=np.float64))
    k = max(1, math.ceil(share * len(x)))
    widths = x[k - 1:] - x[: len(x) - k + 1]
    i = int(np.argmin(widths))
    return float(x[i]), float(x[i + k - 1])


def near_optimal_band(curves: list[tuple[Any, float]], lo: float, hi: float,
                      tol: float = 0.5, share: float = 0.5
                      ) -> tuple[tuple[float, float], float, float]:
    """Range of N that is near-optimal for at least ``share`` of the combinations.

    ``curves`` holds (interpolant, eta_max) per combination, evaluated on a dense N grid over
    [lo, hi]; N is near-optimal for a combination when eta(N) >= eta_max - ``tol`` (percentage
    points; NaN outside that combination's own N range). Returns ((band_lo, band_hi), best_N,
    coverage at best_N); the band is the contiguous run of N around best_N whose coverage is at
    least ``share`` (NaN band if even best_N falls short).
    """
    grid = np.linspace(lo, hi, DENSE)
    cover = np.zeros(DENSE)
    for f, emax in curves:
        with np.errstate(invalid="ignore"):
            cover += np.nan_to_num(f(grid), nan=-np.inf) >= emax - tol
    cover /= max(1, len(curves))
    k = int(np.argmax(cover))
    k1 = k  # the middle of the plateau of highest coverage that starts at k
    while k1 < DENSE - 1 and cover[k1 + 1] == cover[k]:
        k1 += 1
    k = (k + k1) // 2
    best, best_cov = float(grid[k]), float(cover[k])
    if best_cov < share:
        return (math.nan, math.nan), best, best_cov
    i = j = k
    while i > 0 and cover[i - 1] >= share:
        i -= 1
    while j < DENSE - 1 and cover[j + 1] >= share:
        j += 1
    return (float(grid[i]), float(grid[j])), best, best_cov


# --------------------------------------------------------------------------------------------
# the whole analysis


def analyse_optimum(
    table: pd.DataFrame,
    *,
    method: str = "akima",
    reject: str = "chauvenet",
    confidence: float = 0.999,
    share: float = 0.5,
    tol: float = 0.5,
    source: str = "table",
) -> OptimumResult:
    """Optimal N per (q, alpha), outlier rejection, confidence interval and bands.

    Parameters
    ----------
    table : DataFrame
        At least the columns ``q`` [m^2/s], ``alpha`` [deg], ``N`` [-] and ``eta`` [%].
    method : {"akima", "makima"}
        Interpolation of eta(N).
    reject : str
        Outlier rule: ``"chauvenet"`` (default), ``"sigma:K"`` or ``"none"``.
    confidence : float
        Level of the Student-t interval of the mean optimal N (default 0.999).
    share : float
        Fraction of combinations a band must serve (default 0.5).
    tol : float
        Near-optimal tolerance [percentage points of eta] for ``band_near_optimal``.
    source : str
        Name used in error messages (the file).
    """
    if not 0.0 < share <= 1.0:
        raise OptimumError(f"share {share!r}: expected a value in (0, 1]")
    if not tol >= 0.0:
        raise OptimumError(f"tol {tol!r}: expected a value >= 0")
    clean, notes = check_table(table, source)
    rows, knots, interps, curves, sems = [], {}, {}, [], {}
    for (q, a), grp in clean.groupby(["q", "alpha"], sort=True):
        n, eta = grp["N"].to_numpy(), grp["eta"].to_numpy()
        sem = grp[SEM].to_numpy()
        n_opt, eta_max, edge, f = curve_maximum(n, eta, method)
        k = int(np.argmax(eta))
        row = {"q": q, "alpha": a, "N_opt": n_opt, "eta_max": eta_max,
               "at_boundary": edge, "N_best_run": float(n[k]), "eta_best_run": float(eta[k]),
               "n_points": len(n)}
        row.update(n_effect(n, eta, sem))
        row["N_opt_lo"], row["N_opt_hi"] = optimum_spread(n, eta, sem, method)
        rows.append(row)
        knots[(q, a)] = (n, eta)
        sems[(q, a)] = sem
        interps[(q, a)] = f
        curves.append((f, eta_max))
    combos = pd.DataFrame(rows)
    keep = reject_outliers(combos["N_opt"].to_numpy(), reject)
    combos["outlier"] = ~keep
    kept = combos.loc[keep, "N_opt"].to_numpy()
    m, s, t, lo, hi = confidence_interval(kept, confidence)
    if combos["at_boundary"].any():
        notes.append(f"{int(combos['at_boundary'].sum())} combination(s) have their optimum at "
                     "the smallest or largest N studied (the true optimum may lie outside)")
    with_se = combos["eta_sem"].notna()
    n_resolved = int(combos["optimum_resolved"].sum()) if with_se.any() else None
    if with_se.any():
        c = combos[with_se]
        notes.append(
            f"N effect (max - min eta over N) {c['N_effect'].min():.2f}-"
            f"{c['N_effect'].max():.2f} points against standard errors of the run means "
            f"{c['eta_sem'].min():.2f}-{c['eta_sem'].max():.2f} ({c['effect_over_se'].min():.1f}-"
            f"{c['effect_over_se'].max():.1f} standard errors of a difference); "
            f"{n_resolved} of {len(c)} combination(s) show an interior maximum beyond "
            f"{Z_RESOLVED:g} standard errors")
    band_nopt = near_optimal_band(curves, float(clean["N"].min()), float(clean["N"].max()),
                                  tol, share)
    summary = OptimumSummary(
        n_combinations=len(combos),
        n_kept=int(keep.sum()),
        rejected=combos.loc[~keep, ["q", "alpha", "N_opt"]].to_dict("records"),
        reject_rule=reject,
        N_opt_mean=m,
        N_opt_std=s,
        confidence=confidence,
        t_value=t,
        ci_low=lo,
        ci_high=hi,
        share=share,
        band_optima=shortest_band(kept, share),
        tol=tol,
        band_near_optimal=band_nopt[0],
        best_N_near_optimal=band_nopt[1],
        best_N_coverage=band_nopt[2],
        eta_max_mean=float(combos.loc[keep, "eta_max"].mean()),
        method=method,
        n_resolved=n_resolved,
        notes=notes,
    )
    return OptimumResult(combos, summary, knots, interps, sems)


# --------------------------------------------------------------------------------------------
# outputs


def _json_safe(obj):
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: _json_safe(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_json_safe(v) for v in obj]
    if isinstance(obj, np.generic):
        return _json_safe(obj.item())
    return obj


def write_outputs(result: OptimumResult, outdir: str | os.PathLike, plots: bool = True
                  ) -> list[Path]:
    """Write ``optimum.csv``, ``optimum_summary.json`` and, with ``plots``, the PNG figures.

    ``optimum.csv`` columns: q, alpha, N_opt, eta_max, at_boundary, N_best_run, eta_best_run,
    n_points, outlier. All files are written atomically.
    """
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    written = [atomic_write_text(out / "optimum.csv",
                                 result.combos.to_csv(index=False, float_format="%.6g",
                                                      lineterminator="\n"))]
    summ = _json_safe(asdict(result.summary))
    written.append(atomic_write_text(out / "optimum_summary.json",
                                     json.dumps(summ, indent=2) + "\n"))
    if plots:
        written += plot_eta_vs_n(result, out / "eta_vs_N.png")
        written += plot_optima(result, out / "optima.png")
    return written


def _figure_bytes(fig) -> bytes:
    import io

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    return buf.getvalue()


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_eta_vs_n(result: OptimumResult, path: str | os.PathLike) -> list[Path]:
    """One panel per slope alpha: eta against N per q (knots, Akima curve, optimum)."""
    plt = _pyplot()
    alphas = sorted({a for _, a in result.knots})
    qs = sorted({q for q, _ in result.knots})
    ncol = min(4, len(alphas))
    nrow = math.ceil(len(alphas) / ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(3.6 * ncol, 3.0 * nrow), squeeze=False,
                             sharex=True)
    cmap = plt.get_cmap("viridis")
    combos = result.combos.set_index(["q", "alpha"])
    for ax, a in zip(axes.flat, alphas, strict=False):
        for iq, q in enumerate(qs):
            if (q, a) not in result.knots:
                continue
            n, eta = result.knots[(q, a)]
            col = cmap(iq / max(1, len(qs) - 1))
            xx = np.linspace(n.min(), n.max(), 200)
            ax.plot(xx, result.interpolants[(q, a)](xx), color=col, lw=1.2,
                    label=f"q={q:g}")
            sem = result.sem.get((q, a)) if result.sem else None
            if sem is not None and np.all(np.isfinite(sem)):
                # 2 standard errors of each run's window mean
                ax.errorbar(n, eta, yerr=2.0 * sem, fmt="o", color=col, ms=3, capsize=2, lw=0.8)
            else:
                ax.plot(n, eta, "o", color=col, ms=3)
            row = combos.loc[(q, a)]
            ax.plot(row["N_opt"], row["eta_max"], "x" if row["outlier"] else "*",
                    color="k" if row["outlier"] else col, ms=8)
        ax.set_title(f"alpha = {a:g} deg", fontsize=9)
        ax.set_xlabel("N")
        ax.set_ylabel("eta [%]")
        ax.grid(alpha=0.3)
    for ax in list(axes.flat)[len(alphas):]:
        ax.set_visible(False)
    axes.flat[0].legend(fontsize=7)
    fig.suptitle("Energy dissipation rate against step count (Akima; * optimum, x outlier; "
                 "bars 2 standard errors)",
                 fontsize=10)
    fig.tight_layout()
    data = _figure_bytes(fig)
    plt.close(fig)
    return [atomic_write_bytes(path, data)]


def plot_optima(result: OptimumResult, path: str | os.PathLike) -> list[Path]:
    """Optimal N against slope per q, with the mean, its confidence interval and the band."""
    plt = _pyplot()
    s = result.summary
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    c = result.combos
    qs = sorted(c["q"].unique())
    cmap = plt.get_cmap("viridis")
    for iq, q in enumerate(qs):
        sub = c[c["q"] == q]
        col = cmap(iq / max(1, len(qs) - 1))
        k = ~sub["outlier"]
        ax.plot(sub.loc[k, "alpha"], sub.loc[k, "N_opt"], "o-", color=col, ms=4, lw=0.8,
                label=f"q={q:g}")
        ax.plot(sub.loc[~k, "alpha"], sub.loc[~k, "N_opt"], "x", color="k", ms=8)
    if math.isfinite(s.N_opt_mean):
        ax.axhline(s.N_opt_mean, color="C3", lw=1.2, label=f"mean {s.N_opt_mean:.1f}")
    if math.isfinite(s.ci_low):
        ax.axhspan(s.ci_low, s.ci_high, color="C3", alpha=0.15,
                   label=f"{100 * s.confidence:g} % CI of the mean")
    lo, hi = s.band_optima
    ax.axhline(lo, color="C1", ls="--", lw=0.8)
    ax.axhline(hi, color="C1", ls="--", lw=0.8, label=f"band ({100 * s.share:g} % of optima)")
    ax.set_xlabel("slope alpha [deg]")
    ax.set_ylabel("optimal N")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    data = _figure_bytes(fig)
    plt.close(fig)
    return [atomic_write_bytes(path, data)]
