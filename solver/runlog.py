"""The run's logs: ``Run.csv``, ``data/PartOut.csv`` and ``Run.out``, appended as a run goes.

A long run appends one row per snapshot instead of rewriting the tables (which costs O(rows)
per snapshot); a restart cuts the tables back to the restart point once (:func:`trim_logs`).
"""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

from xmlcase.fileio import atomic_write_text, read_text

RUN_CSV_HEADER = ["part", "time", "steps", "dt", "particles", "particles_out", "wall_s"]
PARTOUT_HEADER = ["time", "idp", "x", "y", "z", "vx", "vy", "vz", "rho", "reason"]


class RunLogError(ValueError):
    """Run.csv or data/PartOut.csv of a run to continue cannot be read (names file and line)."""


@dataclass
class RunLog:
    """Run.csv rows, PartOut.csv rows and the text log, appended to their files.

    Rows and lines wait in memory until :meth:`flush` appends them (one write per file, so a
    long run costs the same per snapshot at its end as at its start); the files are only
    rewritten, atomically, when a restart cuts them back (:func:`trim_logs`).
    """

    outdir: Path
    rows: list[list[Any]] = field(default_factory=list)
    partout: list[list[Any]] = field(default_factory=list)
    lines: list[str] = field(default_factory=list)
    stream: TextIO | None = None
    #: Run.csv columns after RUN_CSV_HEADER (inlet/outlet zones: solver.inflow.csv_header)
    extra_header: list[str] = field(default_factory=list)

    def log(self, msg: str) -> None:
        self.lines.append(msg)
        if self.stream is not None:
            print(msg, file=self.stream, flush=True)

    def flush(self) -> None:
        """Append the waiting rows and lines to Run.csv, data/PartOut.csv and Run.out."""
        _append_csv(self.outdir / "Run.csv", RUN_CSV_HEADER + self.extra_header, self.rows)
        if self.partout:
            _append_csv(self.outdir / "data" / "PartOut.csv", PARTOUT_HEADER, self.partout)
        if self.lines:
            _append_text(self.outdir / "Run.out", "".join(f"{ln}\n" for ln in self.lines))
        self.rows.clear()
        self.partout.clear()
        self.lines.clear()


def _append_text(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "a", encoding="utf-8") as fh:
        fh.write(text)


def _csv_text(header: list[str] | None, rows: list[list[Any]]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    if header is not None:
        w.writerow(header)
    w.writerows(rows)
    return buf.getvalue()


def _append_csv(path: Path, header: list[str], rows: list[list[Any]]) -> None:
    """Append ``rows`` to the CSV ``path``, with ``header`` first if the file is new."""
    new = not path.is_file() or path.stat().st_size == 0
    if rows or new:
        _append_text(path, _csv_text(header if new else None, rows))


def _read_csv_rows(path: Path) -> list[tuple[int, list[str]]]:
    """(line number, row) of a CSV after its header; a last line without its newline (a write
    cut short by a kill) is dropped."""
    text = read_text(path, RunLogError)
    lines = text.split("\n")
    if lines and lines[-1] != "":
        lines = lines[:-1]
    rows = []
    for lineno, row in enumerate(csv.reader(lines[1:]), start=2):
        if row:
            rows.append((lineno, row))
    return rows


def trim_logs(outdir: Path, part: int, t_part: float) -> None:
    """Cut Run.csv back to the rows up to ``part`` and PartOut.csv to the rows up to
    ``t_part`` (atomic rewrites, once per restart); Run.out is a history and kept whole.

    Raises
    ------
    RunLogError
        A row that is not a Run.csv / PartOut.csv row (e.g. a hand-edited file).
    """
    for path, expected, keep, what in (
        (outdir / "Run.csv", RUN_CSV_HEADER, lambda row: int(row[0]) <= part, "part number"),
        (outdir / "data" / "PartOut.csv", PARTOUT_HEADER, lambda row: float(row[0]) <= t_part,
         "time"),
    ):
        if not path.is_file():
            continue
        text = path.read_text(encoding="utf-8", errors="replace")
        if "\n" not in text:  # not even the header was written whole (killed at once):
            atomic_write_text(path, "")  # the next append writes the header (zone columns too)
            continue
        first = text.split("\n", 1)[0]
        head = next(csv.reader([first]), [])
        if head[:len(expected)] != expected:
            raise RunLogError(f"{path}:1: {first[:60]!r} is not the {path.name} header "
                              f"({','.join(expected)}); restore the file or delete it")
        kept = []
        for lineno, row in _read_csv_rows(path):
            try:
                ok = keep(row)
            except (ValueError, IndexError):
                raise RunLogError(f"{path}:{lineno}: expected a {what} in the first column, "
                                  f"got {(row[0] if row else '')!r}; restore the file or "
                                  "delete it") from None
            if ok:
                kept.append(row)
        atomic_write_text(path, _csv_text(head, kept))
