"""``measuretool OUTDIR [options]``: MeasureTool-like post-processing of a stepsph run.

Options follow DualSPHysics' habits (``-name:value``; the file-taking options also accept
``-name VALUE``). Run ``measuretool -h`` for the list. Errors print one line naming the option,
file or point and exit with status 2.
"""

from __future__ import annotations

import sys
import time as _time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from postproc.csvio import SEP, write_measure_csv
from postproc.errors import MeasureError
from postproc.measure import (
    DEFAULT_VARS,
    VARIABLES,
    check_points_in_domain,
    elevation,
    measure_points,
)
from postproc.points import group_verticals, parse_pointsdef, read_points_file
from postproc.selection import ALL_TYPES, parse_names, parse_types
from postproc.series import SnapshotSeries
from postproc.vtkexport import (
    DEFAULT_PART_VARS,
    PART_VARS,
    points_mesh,
    snapshot_mesh,
    write_pvd,
    write_vtu,
)
from xmlcase.cliexit import fail, os_error_text
from xmlcase.fileio import atomic_write_text

USAGE = """\
usage: measuretool OUTDIR [options]

OUTDIR is a sphrun output folder (snapshots in OUTDIR/data/Part_XXXX.npz) or its data folder;
-dirdata DIR and -dirin DIR are accepted instead (DualSPHysics spelling).

Measuring points (for -vars and -elevation):
  -points FILE          points file: POINTS / POINTSLIST / POINTSENDLIST blocks
                        (syntax: postproc/points.py)
  -pointsdef:DEF        inline points: pt=x:y:z, ptls[x=x0:dx:nx,y=..,z=..],
                        ptels[x=x0:dx:x1,y=..,z=..]; items separated by commas
Measurements:
  -vars:LIST            interpolated variables, +/- list from the default vel,rhop,press;
                        names: vel vel.x vel.y vel.z vel.m rhop press mass vol kcorr air
  -elevation[:THR]      free-surface elevation on each vertical line of points
                        (kernel-sum threshold, default 0.4 in 2-D and 0.5 in 3-D)
  -onlytype:LIST        particles used: +/- all bound fixed moving fluid buffer (default
                        fluid for -vars/-elevation, all for -savepartvtk); not used by
                        -spillway and -savepng (refused without -vars/-elevation/-savepartvtk)
  -kclimit:V            minimum kernel sum for a wet point (default 0.5); -vars only
  -kcdummy:V            value written at dry points (default nan: empty cell; DualSPHysics: 0);
                        -vars only
  -kcorr:KIND           shepard (default) or linear (first-order corrected, exact for linear
                        fields); -vars only
  -spillway FILE        stepped-spillway analysis (JSON geometry; see postproc/spillway.py):
                        Y90, V90 per step edge, q, E1, E2, eta, averages over a steady window
  -steady:T0:T1         averaging window [s] for -spillway (default: detected)
Snapshots:
  -first:N -last:N      output numbers (Part_NNNN) to use, inclusive
  -tmin:T -tmax:T       time range [s]
  -corrupt:stop|skip    an unreadable snapshot (truncated, damaged) stops the tool with its
                        name (stop, default) or is left out with a warning (skip)
Outputs:
  -savecsv PREFIX       CSV prefix (default OUTDIR/measure/Measure): PREFIX_Vel.csv ...
  -savevtk PREFIX       measuring points with their -vars values as PREFIX_XXXX.vtu +
                        PREFIX.pvd (MeasureTool's -savevtk)
  -savepartvtk DIR      particles as DIR/PartVtk_XXXX.vtu + DIR/PartVtk.pvd (PartVTK)
  -partvars:LIST        fields in -savepartvtk (default idp,vel,rhop,press,type,mk; also mass,
                        vol, phase)
  -savepng PREFIX       PREFIX_XXXX.png per snapshot coloured by |v|, and with -spillway
                        PREFIX_Profiles.png (C and V/V90 against y/Y90)
  -quiet                no progress lines
  -h, -help             this text
"""

_FILE_OPTIONS = ("points", "savecsv", "savevtk", "savepartvtk", "savepng", "spillway",
                 "dirdata", "dirin")
_VALUE_OPTIONS = ("pointsdef", "vars", "onlytype", "first", "last", "tmin", "tmax", "kclimit",
                  "kcdummy", "kcorr", "steady", "partvars", "corrupt")
_FLAG_OPTIONS = ("elevation", "quiet")


@dataclass
class Options:
    """Parsed command line."""

    outdir: Path
    values: dict[str, str] = field(default_factory=dict)
    flags: set[str] = field(default_factory=set)

    def number(self, name: str, kind=float):
        raw = self.values.get(name)
        if raw is None:
            return None
        try:
            return kind(raw)
        except ValueError:
            expect = "an integer" if kind is int else "a number"
            raise MeasureError(f"-{name}:{raw}: expected {expect}") from None


def parse_args(argv: Sequence[str]) -> Options:
    """Parse DualSPHysics-style arguments (see :data:`USAGE`)."""
    outdir = None
    values: dict[str, str] = {}
    flags: set[str] = set()
    i = 0
    args = list(argv)
    while i < len(args):
        arg = args[i]
        i += 1
        if not arg.startswith("-") or arg == "-":
            if outdir is not None:
                raise MeasureError(f"unexpected argument {arg!r} (OUTDIR is already {outdir})")
            outdir = Path(arg)
            continue
        name, sep, value = arg.lstrip("-").partition(":")
        if "=" in name and not sep:
            name, _, value = name.partition("=")
            sep = "="
        key = name.lower()
        if key in _FILE_OPTIONS:
            if not sep:
                if i >= len(args):
                    raise MeasureError(f"-{name}: expected a value after it")
                value = args[i]
                i += 1
            values[key] = value
        elif key in _VALUE_OPTIONS:
            if not sep:
                raise MeasureError(f"-{name}: expected -{name}:VALUE")
            values[key] = value
        elif key in _FLAG_OPTIONS:
            flags.add(key)
            if sep:
                values[key] = value
        else:
            raise MeasureError(f"unknown option {arg!r}; run 'measuretool -h' for the list")
    for alias in ("dirdata", "dirin"):  # DualSPHysics tools' spelling of the data folder
        if alias in values:
            if outdir is not None:
                raise MeasureError(f"give OUTDIR or -{alias}, not both")
            outdir = Path(values.pop(alias))
    if outdir is None:
        raise MeasureError("missing OUTDIR (the sphrun output folder); see 'measuretool -h'")
    return Options(outdir, values, flags)


def _write_table(path: Path, table: pd.DataFrame) -> Path:
    return atomic_write_text(path, table.to_csv(sep=SEP, index=False, float_format="%.9g",
                                                lineterminator="\n"))


def run(opts: Options, out=print) -> list[Path]:
    """Execute a parsed request; returns the files written."""
    say = (lambda *_: None) if "quiet" in opts.flags else out
    on_corrupt = opts.values.get("corrupt", "stop").lower()
    if on_corrupt not in ("stop", "skip"):
        raise MeasureError(f"-corrupt:{on_corrupt}: expected stop or skip")
    series = SnapshotSeries(opts.outdir, skip_corrupt=on_corrupt == "skip").select(
        first=opts.number("first", int), last=opts.number("last", int),
        tmin=opts.number("tmin"), tmax=opts.number("tmax"),
    )
    types = parse_types(opts.values.get("onlytype"))
    if not types:
        raise MeasureError("-onlytype: the list selects no particle type")
    points = None
    if "points" in opts.values and "pointsdef" in opts.values:
        raise MeasureError("give -points FILE or -pointsdef:DEF, not both")
    if "points" in opts.values:
        points = read_points_file(opts.values["points"])
    elif "pointsdef" in opts.values:
        points = parse_pointsdef(opts.values["pointsdef"])
    want_vars = points is not None and ("vars" in opts.values or "elevation" not in opts.flags)
    names = parse_names(opts.values.get("vars"), VARIABLES, DEFAULT_VARS, "-vars") if want_vars \
        else []
    if "vars" in opts.values and points is None:
        raise MeasureError("-vars needs measuring points (-points FILE or -pointsdef:DEF)")
    if want_vars and not names:
        raise MeasureError("-vars: the list selects no variable")
    verticals = None
    threshold = None
    if "elevation" in opts.flags:
        if points is None:
            raise MeasureError("-elevation needs vertical lines of points (-points/-pointsdef)")
        verticals = group_verticals(points)
        short = [k for k, v in enumerate(verticals) if len(v) < 2]
        if short:
            raise MeasureError(
                f"-elevation: vertical {short[0]} at x={points[verticals[short[0]][0], 0]:g} "
                "has a single point; elevation needs vertical lines of points (e.g. "
                "-pointsdef:ptels[x=0.5,z=0:0.01:1])"
            )
        if opts.values.get("elevation"):
            threshold = opts.number("elevation")
    kclimit = opts.number("kclimit")
    kclimit = 0.5 if kclimit is None else kclimit
    kcdummy = opts.number("kcdummy")
    kcdummy = np.nan if kcdummy is None else kcdummy
    correction = opts.values.get("kcorr", "shepard").lower()
    if correction not in ("shepard", "linear"):
        raise MeasureError(f"-kcorr:{correction}: expected shepard or linear")
    part_vars = None
    # PartVTK exports every type unless told otherwise; MeasureTool interpolates from fluid.
    vtk_types = parse_types(opts.values.get("onlytype"), default=ALL_TYPES)
    if "savepartvtk" in opts.values:
        part_vars = parse_names(opts.values.get("partvars"), PART_VARS, DEFAULT_PART_VARS,
                                "-partvars")
    spec = None
    if "spillway" in opts.values:
        from postproc.spillway import SpillwaySpec

        spec = SpillwaySpec.load(opts.values["spillway"])
        if "steady" in opts.values:
            parts_ = opts.values["steady"].split(":")
            try:
                spec.steady = (float(parts_[0]), float(parts_[1]))
            except (ValueError, IndexError):
                raise MeasureError(f"-steady:{opts.values['steady']}: expected T0:T1") from None
    pngprefix = opts.values.get("savepng")
    for needs, opt in (("spillway", "steady"), ("savepartvtk", "partvars")):
        if opt in opts.values and needs not in opts.values:
            raise MeasureError(f"-{opt} applies to -{needs}, which is not given")
    for opt in ("kclimit", "kcdummy", "kcorr"):
        if opt in opts.values and not names:
            raise MeasureError(f"-{opt} applies to the interpolated -vars at measuring points, "
                               "which this request does not compute"
                               + (" (-spillway uses its own profiles)" if spec is not None
                                  else ""))
    if ("onlytype" in opts.values and points is None and part_vars is None):
        raise MeasureError("-onlytype selects the particles of -vars, -elevation and "
                           "-savepartvtk; none of them is requested"
                           + (" (-spillway uses the fluid)" if spec is not None else ""))
    if "savevtk" in opts.values and not names:
        raise MeasureError("-savevtk writes the measuring points' -vars values: give points")
    if points is None and spec is None and part_vars is None and pngprefix is None:
        raise MeasureError("nothing to do: give measuring points, -spillway, -savepartvtk or "
                           "-savepng (see 'measuretool -h')")
    prefix = Path(opts.values.get("savecsv", opts.outdir / "measure" / "Measure"))

    skipped: list[str] = []

    def read(k: int):
        try:
            return series[k]
        except MeasureError as exc:
            if on_corrupt != "skip":
                raise
            skipped.append(series.paths[k].name)
            say(f"measuretool: warning: skipping {str(exc).split('; -corrupt:skip')[0]}")
            return None

    first, k0 = None, 0
    while first is None and k0 < len(series):
        first = read(k0)
        k0 += 1
    if first is None:
        raise MeasureError(f"{series.data_dir}: no readable snapshot in the selection")
    if points is not None:
        check_points_in_domain(points, first)
    if spec is not None:
        from postproc.spillway import measuring_lines

        for name, (_, pts, _) in measuring_lines(spec).items():
            try:
                check_points_in_domain(pts[[0, -1]], first)
            except MeasureError as exc:
                raise MeasureError(f"-spillway {opts.values['spillway']}: {name}: {exc}") from None

    written: list[Path] = []
    all_parts = series.parts
    kept_parts: list[int] = []
    kept_times: list[float] = []
    var_values: dict[str, list[np.ndarray]] = {n: [] for n in names}
    elev_values: list[np.ndarray] = []
    spill_results = []
    vtk_entries: list[tuple[float, str]] = []
    point_entries: list[tuple[float, str]] = []
    t_start = _time.perf_counter()
    for k in range(k0 - 1, len(series)):
        snap = first if k == k0 - 1 else read(k)
        if snap is None:
            continue
        kept_parts.append(int(all_parts[k]))
        kept_times.append(float(snap.time))
        part_no = int(all_parts[k])
        if names:
            vals = measure_points(snap, points, names, types, kclimit, kcdummy, correction)
            for n in names:
                var_values[n].append(vals[n])
            if "savevtk" in opts.values:
                vprefix = Path(opts.values["savevtk"])
                fname = f"{vprefix.name}_{part_no:04d}.vtu"
                written.append(write_vtu(vprefix.parent / fname, points_mesh(points, vals)))
                point_entries.append((float(snap.time), fname))
        if verticals is not None:
            elev_values.append(elevation(snap, points, verticals, threshold, types))
        if spec is not None:
            from postproc.spillway import analyse_snapshot

            spill_results.append(analyse_snapshot(snap, spec, int(part_no)))
        if part_vars is not None:
            fname = f"PartVtk_{part_no:04d}.vtu"
            written.append(write_vtu(Path(opts.values["savepartvtk"]) / fname,
                                     snapshot_mesh(snap, vtk_types, part_vars)))
            vtk_entries.append((float(snap.time), fname))
        if pngprefix is not None:
            from postproc.pictures import snapshot_png

            written.append(snapshot_png(snap, f"{pngprefix}_{part_no:04d}.png"))
        say(f"measuretool: Part_{part_no:04d} t = {snap.time:.4f} s ({k + 1}/{len(series)}, "
            f"{_time.perf_counter() - t_start:.1f} s)")

    parts = np.array(kept_parts, dtype=int)
    times = np.array(kept_times)
    if skipped:
        say(f"measuretool: left out {len(skipped)} unreadable snapshot(s) (-corrupt:skip): "
            + ", ".join(skipped))
    for n in names:
        var = VARIABLES[n]
        written.append(write_measure_csv(f"{prefix}_{var.label}.csv", var.label, var.unit,
                                         points, parts, times, np.stack(var_values[n])))
    if verticals is not None:
        heads = np.array([[points[v[0], 0], points[v[0], 1], points[v[0], 2]] for v in verticals])
        written.append(write_measure_csv(f"{prefix}_Elevation.csv", "Elevation", "m", heads,
                                         parts, times, np.stack(elev_values)))
    if point_entries:
        vprefix = Path(opts.values["savevtk"])
        written.append(write_pvd(vprefix.parent / f"{vprefix.name}.pvd", point_entries))
    if part_vars is not None:
        written.append(write_pvd(Path(opts.values["savepartvtk"]) / "PartVtk.pvd", vtk_entries))
    if spec is not None:
        from postproc.spillway import analyse_series

        res = analyse_series(spill_results, spec)
        written.append(_write_table(Path(f"{prefix}_Spillway.csv"), res.table))
        written.append(_write_table(Path(f"{prefix}_SpillwaySummary.csv"), res.summary))
        written.append(_write_table(Path(f"{prefix}_SpillwayProfiles.csv"), res.profiles))
        say(f"measuretool: steady window t = {res.window[0]:g}..{res.window[1]:g} s")
        if pngprefix is not None:
            from postproc.pictures import profiles_png

            summ = res.summary.set_index("quantity")["mean"]
            nst = len(spec.edges)
            # the time-mean profiles, scaled by their own Y90 and V90
            y90 = np.array([summ.get(f"Y90p_{k}", np.nan) for k in range(nst)])
            v90 = np.array([summ.get(f"V90p_{k}", np.nan) for k in range(nst)])
            written.append(profiles_png(f"{pngprefix}_Profiles.png", res.y, res.c_mean,
                                        res.v_mean, y90, v90))
    shown = [p for p in written if Path(p).suffix not in (".vtu", ".png")]
    for p in shown:
        say(f"measuretool: wrote {p}")
    if len(shown) < len(written):
        say(f"measuretool: wrote {len(written) - len(shown)} .vtu/.png files")
    return written


def main(argv: Sequence[str] | None = None) -> int:
    """Console entry point; returns the exit status (0 ok, 2 bad request)."""
    argv = sys.argv[1:] if argv is None else list(argv)
    if not argv or argv[0] in ("-h", "-help", "--help"):
        print(USAGE, end="")
        return 0 if argv else 2
    try:
        run(parse_args(argv))
    except MeasureError as exc:
        return fail("measuretool", exc)
    except OSError as exc:
        return fail("measuretool", os_error_text(exc))
    except KeyboardInterrupt:
        print("measuretool: interrupted; the files written so far are complete, the tables "
              "(CSV, .pvd) are written at the end", file=sys.stderr)
        return 130
    except Exception as exc:  # noqa: BLE001 - the promise is one line, no traceback
        return fail("measuretool", f"{type(exc).__name__}: {exc}", 1, internal=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
