"""``gencase CASE.xml OUTDIR [options]``: DualSPHysics' GenCase habits.

Options (DualSPHysics spelling ``-opt:value``; ``--opt value`` / ``--opt=value`` also work):

``-dp:X``
    particle spacing overriding ``<definition dp>``.
``-save:LIST``
    outputs besides the XML/particles/JSON, e.g. ``-save:all``, ``-save:-all,+vtkfluid``;
    items ``vtkall``, ``vtkbound``, ``vtkfluid``, ``shapes`` (``shapeout`` files). Default all.
``-evars:A=1:B=2``
    user variables overriding ``<newvar>`` values.
``-createdirs:0/1``
    1 (default) creates OUTDIR and its parents; 0 requires OUTDIR's parent to exist.
``-threads:1``
    generation is single-threaded: ``-threads:1`` is accepted, other counts are refused.

Exit status: 0 on success, 2 for a bad case file or bad option (one clear message, no
traceback; ``STEPSPH_DEBUG=1`` adds it), 1 for an unexpected internal error.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from xmlcase.cliexit import fail, os_error_text
from xmlcase.errors import CaseError
from xmlcase.gencase import SAVE_CHOICES, format_summary, generate, write_outputs

USAGE = "usage: gencase CASE[.xml] OUTDIR [-dp:X] [-save:all|-all,+vtkfluid,...] [-evars:A=1:B=2]"


class UsageError(ValueError):
    """A bad command line."""


def _parse_save(text: str, current: set[str]) -> set[str]:
    out = set(current)
    for tok in [t.strip() for t in text.split(",") if t.strip()]:
        sign = "+"
        if tok[0] in "+-":
            sign, tok = tok[0], tok[1:]
        items = set(SAVE_CHOICES) if tok.lower() == "all" else {tok.lower()}
        bad = items - set(SAVE_CHOICES)
        if bad:
            raise UsageError(f"-save: unknown item {sorted(bad)[0]!r}; expected all or "
                             + ", ".join(SAVE_CHOICES))
        out = out | items if sign == "+" else out - items
    return out


def parse_args(argv: list[str]) -> dict:
    """Parse gencase's command line into a dict (raises :class:`UsageError`)."""
    pos: list[str] = []
    opts: dict = {"dp": None, "save": set(SAVE_CHOICES), "evars": {}, "createdirs": True}
    it = iter(argv)
    for arg in it:
        if arg in ("-h", "--help", "-help"):
            raise SystemExit(print(__doc__ or USAGE) or 0)
        if not arg.startswith("-") or arg == "-":
            pos.append(arg)
            continue
        body = arg.lstrip("-")
        if ":" in body:
            key, _, value = body.partition(":")
        elif "=" in body:
            key, _, value = body.partition("=")
        elif arg.startswith("--"):
            key = body
            value = next(it, None)
            if value is None:
                raise UsageError(f"option {arg} needs a value")
        else:
            key, value = body, ""
        key = key.lower()
        if key == "dp":
            try:
                opts["dp"] = float(value)
            except ValueError:
                raise UsageError(f"-dp:{value} is not a number") from None
            if not opts["dp"] > 0:
                raise UsageError(f"-dp:{value} must be > 0")
        elif key == "save":
            opts["save"] = _parse_save(value, opts["save"])
        elif key == "evars":
            for item in [v for v in value.replace(",", ":").split(":") if v]:
                name, eq, val = item.partition("=")
                if not eq or not name.isidentifier():
                    raise UsageError(f"-evars: {item!r} is not NAME=value")
                try:
                    opts["evars"][name] = float(val)
                except ValueError:
                    raise UsageError(f"-evars: {name}={val!r} is not a number") from None
        elif key == "createdirs":
            if value not in ("0", "1"):
                raise UsageError(f"-createdirs:{value}: expected 0 or 1")
            opts["createdirs"] = value == "1"
        elif key == "threads":
            if value.strip() != "1":
                raise UsageError(f"-threads:{value}: gencase generates on one thread; give "
                                 "-threads:1 or leave the option out")
        else:
            raise UsageError(f"unknown option {arg}; {USAGE}")
    if len(pos) != 2:
        raise UsageError(USAGE)
    opts["case"], opts["outdir"] = pos
    return opts


def _case_path(text: str) -> Path:
    p = Path(text)
    if p.suffix.lower() != ".xml" and not p.is_file():
        for cand in (p.with_name(p.name + ".xml"), p.with_name(p.name + "_Def.xml")):
            if cand.is_file():
                return cand
    return p


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``gencase`` console script."""
    from xmlcase.case import load_case

    argv = sys.argv[1:] if argv is None else argv
    try:
        opts = parse_args(argv)
        parent = Path(opts["outdir"]).absolute().parent
        if not opts["createdirs"] and not parent.is_dir():
            raise UsageError(f"{parent}: folder not found, and -createdirs:0 forbids creating "
                             "it")
        t0 = time.perf_counter()
        case = load_case(_case_path(opts["case"]), dp=opts["dp"], variables=opts["evars"])
        for w in case.warnings:
            print(f"gencase: warning: {w}", file=sys.stderr)
        res = generate(case)
        out = write_outputs(res, opts["outdir"], save=opts["save"], overrides=opts["evars"])
        wall = time.perf_counter() - t0
    except (UsageError, CaseError) as exc:
        return fail("gencase", exc)
    except OSError as exc:
        return fail("gencase", os_error_text(exc))
    except KeyboardInterrupt:
        print("gencase: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # noqa: BLE001 - the promise is: no traceback
        return fail("gencase", f"{type(exc).__name__}: {exc}", 1, internal=True)
    print(format_summary(res.summary()))
    n = res.pset.n
    print(f"  wrote {len(out)} files to {opts['outdir']} in {wall:.3f} s "
          f"({n / wall / 1e6:.2f} M particles/s)")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
