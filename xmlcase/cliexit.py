"""How every command-line tool ends on an error: one line, an exit status, no traceback.

Bad input (a file, an option) exits 2; an unexpected internal error exits 1; SIGINT 130 and
SIGTERM 143 (128 + the signal number). ``STEPSPH_DEBUG=1`` in the environment adds the
traceback to the one-line message.
"""

from __future__ import annotations

import os
import sys
import traceback

BAD_INPUT = 2
INTERNAL = 1


def debug() -> bool:
    """True if ``STEPSPH_DEBUG`` asks for tracebacks."""
    return os.environ.get("STEPSPH_DEBUG", "") not in ("", "0")


def one_line(text: object) -> str:
    """``text`` on one line (newlines of a wrapped message folded to spaces)."""
    return " ".join(str(text).split())


def fail(prog: str, message: object, status: int = BAD_INPUT, *, internal: bool = False) -> int:
    """Print ``prog: error: message`` (one line) to stderr and return ``status``.

    Called from an ``except`` block; with ``STEPSPH_DEBUG`` the traceback comes first.
    ``internal`` says the error is a bug or an environment problem rather than bad input.
    """
    if debug():
        traceback.print_exc(file=sys.stderr)
    hint = "" if debug() or not internal else " (set STEPSPH_DEBUG=1 for a traceback)"
    kind = "internal error" if internal else "error"
    print(f"{prog}: {kind}: {one_line(message)}{hint}", file=sys.stderr, flush=True)
    return status


def os_error_text(exc: OSError) -> str:
    """``file: reason`` of an OSError (the file first, as the other messages do)."""
    reason = exc.strerror or str(exc)
    return f"{exc.filename}: {reason}" if exc.filename else reason
