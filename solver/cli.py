"""``sphrun OUTDIR [options]``: run a case that gencase wrote into OUTDIR.

Exit status: 0 finished (or stopped by --max-steps), 1 failed (an unexpected error, e.g. a
full disk; the last good snapshot is kept), 2 bad input (one line naming the file or option),
3 diverged (the last good snapshot is kept), 130 interrupted by SIGINT and 143 by SIGTERM (a
last snapshot is written; continue with ``--restart last``). ``STEPSPH_DEBUG=1`` adds the
traceback to the one-line message.
"""

from __future__ import annotations

import argparse
import sys


def _positive(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not v > 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be > 0")
    return v


def _restart(text: str) -> str | int:
    if text == "last":
        return text
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not 'last' or a PART number") from None
    if v < 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be >= 0")
    return v


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="sphrun",
        description="Run a stepsph case (the folder gencase wrote) and write data/Part_XXXX.npz "
        "snapshots, Run.csv, Run.out and run.json.",
    )
    p.add_argument("outdir", help="folder with NAME.xml and NAME.particles.npz (gencase output)")
    p.add_argument("--tmax", type=_positive, help="TimeMax [s], overrides the case")
    p.add_argument("--tout", type=_positive, help="TimeOut [s], overrides the case")
    p.add_argument("--cfl", type=_positive, help="CFL number, overrides the case")
    p.add_argument("--dtfixed", type=_positive, help="fixed time step [s]")
    p.add_argument("--threads", type=int, default=None,
                   help="Numba threads (default: all of NUMBA_NUM_THREADS)")
    p.add_argument("--restart", type=_restart, metavar="PART|last",
                   help="continue from snapshot PART (number) or the last readable one; "
                   "later snapshots are moved to data/superseded-<time>/")
    p.add_argument("--overwrite", action="store_true",
                   help="delete an earlier run in OUTDIR (snapshots, logs) and start again")
    p.add_argument("--max-steps", type=int, default=None, help="stop after this many steps")
    p.add_argument("--quiet", action="store_true", help="no progress line")
    dev = p.add_mutually_exclusive_group()
    dev.add_argument("--gpu", dest="device", action="store_const", const="gpu",
                     help="run on the CUDA GPU (pip install \".[gpu]\"); features not on the "
                     "GPU yet are refused")
    dev.add_argument("--cpu", dest="device", action="store_const", const="cpu",
                     help="run on the CPU (the default)")
    p.set_defaults(device="cpu")
    return p


def main(argv: list[str] | None = None) -> int:
    """Console entry point."""
    args = build_parser().parse_args(argv)
    from xmlcase.cliexit import fail, os_error_text

    if args.threads is not None and args.threads < 1:
        print("sphrun: error: --threads must be >= 1", file=sys.stderr)
        return 2
    if args.max_steps is not None and args.max_steps < 0:
        print("sphrun: error: --max-steps must be >= 0", file=sys.stderr)
        return 2
    try:
        from solver.config import ConfigError
        from solver.features import FeatureError
        from solver.run import DivergenceError, RunFailed, RunInterrupted, run_case
        from solver.runfolder import RunExistsError
        from solver.runlog import RunLogError
        from solver.snapshot import SnapshotError
        from xmlcase.errors import CaseError
        from xmlcase.particleset import ParticleSetError

        overrides = {"time_max": args.tmax, "time_out": args.tout, "cflnumber": args.cfl,
                     "dt_fixed": args.dtfixed}
        run_case(args.outdir, overrides=overrides, restart=args.restart, threads=args.threads,
                 progress=None if args.quiet else sys.stderr, stream=sys.stdout,
                 max_steps=args.max_steps,
                 overwrite=args.overwrite, device=args.device)
    except RunInterrupted as exc:
        print(f"sphrun: {exc.message}", file=sys.stderr)
        return 128 + exc.signum
    except KeyboardInterrupt:  # before the run loop (reading the case, compiling)
        print("sphrun: interrupted before the run started; nothing was written",
              file=sys.stderr)
        return 130
    except DivergenceError as exc:
        print(f"sphrun: {exc}; the last good snapshot is kept", file=sys.stderr)
        return 3
    except RunFailed as exc:
        return fail("sphrun", exc, 1)
    except (ConfigError, FeatureError, SnapshotError, CaseError, ParticleSetError,
            RunExistsError,
            RunLogError, FileNotFoundError) as exc:
        return fail("sphrun", exc)
    except OSError as exc:
        return fail("sphrun", os_error_text(exc))
    except Exception as exc:  # noqa: BLE001 - the promise is one line, no traceback
        return fail("sphrun", f"{type(exc).__name__}: {exc}", 1, internal=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
