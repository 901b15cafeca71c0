"""``stepsph optimum TABLE.csv [-o OUT]``: optimal step count of a parametric study.

TABLE needs the columns ``q``, ``alpha``, ``N`` and ``eta`` (eta in percent), e.g. the
``results.csv`` of ``stepsph sweep``. Writes OUT/optimum.csv (q, alpha, N_opt, eta_max, ... per
combination), OUT/optimum_summary.json and OUT/eta_vs_N.png, OUT/optima.png; the method is in
:mod:`postproc.optimum`. Exit status 2 with one line naming the file, column, line or
combination for bad input.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence
from pathlib import Path

from postproc.optimum import OptimumError, analyse_optimum, read_table, write_outputs
from xmlcase.cliexit import fail


def build_parser(prog: str = "stepsph optimum") -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog=prog, description="Akima optimum of eta(N) per (q, alpha), outlier "
                "rejection, confidence interval of the optimal N and the band serving most "
                "combinations.")
    p.add_argument("table", help="CSV with columns q, alpha, N, eta [%%] (',' or ';')")
    p.add_argument("-o", "--outdir", help="output folder (default: TABLE_optimum next to TABLE)")
    p.add_argument("--confidence", type=float, default=0.999,
                   help="confidence level of the interval of the mean optimal N (default 0.999)")
    p.add_argument("--reject", default="chauvenet",
                   help="outlier rule: chauvenet (default, iterated), sigma:K, none")
    p.add_argument("--method", default="akima", choices=("akima", "makima"),
                   help="interpolation of eta(N) (default akima)")
    p.add_argument("--share", type=float, default=0.5,
                   help="fraction of combinations a band must serve (default 0.5)")
    p.add_argument("--tol", type=float, default=0.5,
                   help="near-optimal tolerance on eta [percentage points] (default 0.5)")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG figures")
    p.add_argument("--quiet", action="store_true", help="print nothing on success")
    return p


def main_optimum(argv: Sequence[str] | None = None, prog: str = "stepsph optimum") -> int:
    """Entry point of ``stepsph optimum``; returns the exit status (0 ok, 2 bad input)."""
    args = build_parser(prog).parse_args(sys.argv[1:] if argv is None else list(argv))
    table_path = Path(args.table)
    out = Path(args.outdir) if args.outdir else table_path.with_name(table_path.stem + "_optimum")
    try:
        table = read_table(table_path)
        res = analyse_optimum(table, method=args.method, reject=args.reject,
                              confidence=args.confidence, share=args.share, tol=args.tol,
                              source=str(table_path))
        written = write_outputs(res, out, plots=not args.no_plots)
    except OptimumError as exc:
        return fail(prog, exc)
    except OSError as exc:
        return fail(prog, f"{exc.filename or out}: {exc.strerror or exc}")
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # noqa: BLE001 - the promise is one line, no traceback
        return fail(prog, f"{type(exc).__name__}: {exc}", 1, internal=True)
    if not args.quiet:
        s = res.summary

        def f(x):
            return "nan" if x is None or not math.isfinite(x) else f"{x:.1f}"

        print(f"{prog}: {s.n_combinations} combinations, {s.n_kept} kept ({s.reject_rule})")
        print(f"{prog}: mean optimal N = {f(s.N_opt_mean)} (std {f(s.N_opt_std)}), "
              f"{100 * s.confidence:g} % CI [{f(s.ci_low)}, {f(s.ci_high)}]")
        print(f"{prog}: band of optima ({100 * s.share:g} %): "
              f"[{f(s.band_optima[0])}, {f(s.band_optima[1])}]; near-optimal "
              f"(eta within {s.tol:g}): [{f(s.band_near_optimal[0])}, "
              f"{f(s.band_near_optimal[1])}]")
        if s.n_resolved is not None:
            for _, r in res.combos.iterrows():
                print(f"{prog}: q = {r['q']:g}, alpha = {r['alpha']:g}: N_opt {f(r['N_opt'])} "
                      f"(95 % [{f(r['N_opt_lo'])}, {f(r['N_opt_hi'])}]), N effect "
                      f"{r['N_effect']:.2f} points = {r['effect_over_se']:.1f} standard "
                      "errors, interior maximum "
                      + ("resolved" if r["optimum_resolved"] else "not resolved"))
        for note in s.notes:
            print(f"{prog}: note: {note}")
        for p in written:
            print(f"{prog}: wrote {p}")
    return 0


def summary_json(path: str | Path) -> dict:
    """Read an ``optimum_summary.json`` back."""
    return json.loads(Path(path).read_text(encoding="utf-8"))


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main_optimum())
