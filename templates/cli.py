"""``stepsph``: case templates from the command line.

``stepsph list``
    the templates and their parameters.
``stepsph demo [-o OUTDIR] [--dp X] [--tmax S] [--threads N] [--set key=value ...]``
    the main job: the UQ chute run Q22 end to end and its report (:mod:`templates.study.demo`).
``stepsph sweep SWEEP [options]``
    the parametric study on Dask (:mod:`templates.study`; ``stepsph sweep -h``).
``stepsph optimum TABLE.csv [-o OUT]``
    Akima optimum of eta(N) per (q, alpha) (:mod:`postproc.optimum`).
``stepsph render NAME -o OUTDIR [--set key=value ...]``
    write ``OUTDIR/<CaseName>_Def.xml`` (then run ``gencase OUTDIR/<CaseName>_Def.xml OUT``);
    the spillway templates also write ``OUTDIR/<CaseName>_Spillway.json`` for
    ``measuretool OUT -spillway FILE``. The paths are printed, the case XML last.

Exit status 2 (one clear message) for an unknown template or a bad parameter.
"""

from __future__ import annotations

import argparse
import sys

import templates


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="stepsph", description="stepsph case templates")
    sub = p.add_subparsers(dest="cmd", required=True)
    sub.add_parser("list", help="list templates and their parameters")
    sub.add_parser("demo", help="run the UQ chute Q22 end to end with a report (stepsph demo -h)")
    sub.add_parser("sweep", help="run a parametric study on Dask (stepsph sweep -h)")
    sub.add_parser("optimum", help="optimal step count from a sweep table (stepsph optimum -h)")
    r = sub.add_parser("render", help="render a template to OUTDIR/<CaseName>_Def.xml")
    r.add_argument("name", help="template name (see `stepsph list`)")
    r.add_argument("-o", "--outdir", required=True, help="output folder")
    r.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE",
                   help="template parameter (repeatable)")
    return p


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``stepsph`` console script."""
    argv = sys.argv[1:] if argv is None else list(argv)
    # The study commands have their own option parsers; import them only when asked for.
    if argv and argv[0] == "demo":
        from templates.study.demo import main_demo

        return main_demo(argv[1:])
    if argv and argv[0] == "sweep":
        from templates.study.cli import main_sweep

        return main_sweep(argv[1:])
    if argv and argv[0] == "optimum":
        from postproc.optimum_cli import main_optimum

        return main_optimum(argv[1:])
    args = _parser().parse_args(argv)
    try:
        if args.cmd == "list":
            for name in templates.list_templates():
                tpl = templates.get_template(name)
                print(f"{name}: {tpl.description} (writes {tpl.case_name}_Def.xml)")
                for prm in tpl.params.values():
                    print(f"    {prm.describe()}")
            return 0
        params = {}
        for item in args.sets:
            key, eq, value = item.partition("=")
            if not eq or not key.strip():
                raise templates.TemplateError(f"--set {item!r} is not KEY=VALUE")
            params[key.strip()] = value
        paths = templates.write_all(args.name, args.outdir, **params)
    except templates.TemplateError as exc:
        print(f"stepsph: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"stepsph: error: {exc.filename or ''}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("stepsph: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # noqa: BLE001 - the promise is one line, no traceback
        from xmlcase.cliexit import fail

        return fail("stepsph", f"{type(exc).__name__}: {exc}", 1, internal=True)
    for key, path in paths.items():
        if key != "xml":
            print(path)
    print(paths["xml"])
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
