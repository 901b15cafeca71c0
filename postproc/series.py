"""Lazy access to a run's snapshot series (``OUTDIR/data/Part_XXXX.npz``).

Snapshots are read through :mod:`solver.snapshot` only, one at a time, when asked for; the
times of all outputs are read once (the ``time`` entry alone, which ``np.load`` reads without
touching the particle arrays).
"""

from __future__ import annotations

import os
import re
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from postproc.errors import MeasureError
from solver.snapshot import Snapshot, SnapshotError, list_snapshots, read_snapshot
from xmlcase.fileio import UNREADABLE_NPZ, unreadable_reason

_PART_RE = re.compile(r"Part_(\d+)\.npz$")


def find_data_dir(outdir: str | os.PathLike) -> Path:
    """The folder holding the snapshots: ``OUTDIR/data`` or, failing that, ``OUTDIR`` itself."""
    outdir = Path(outdir)
    if not outdir.is_dir():
        raise MeasureError(f"{outdir}: run directory not found")
    for cand in (outdir / "data", outdir):
        if cand.is_dir() and list_snapshots(cand):
            return cand
    raise MeasureError(
        f"{outdir}: no snapshots (expected {outdir / 'data'}/Part_XXXX.npz written by sphrun)"
    )


class SnapshotSeries:
    """The snapshots of one run, read lazily.

    Parameters
    ----------
    outdir : path
        Run folder (with ``data/``) or the data folder itself.

    Examples
    --------
    >>> series = SnapshotSeries("run").select(tmin=0.5)   # doctest: +SKIP
    >>> for snap in series: ...                            # doctest: +SKIP
    """

    def __init__(self, outdir: str | os.PathLike, _paths: list[Path] | None = None,
                 _times: np.ndarray | None = None, skip_corrupt: bool = False) -> None:
        #: leave unreadable snapshots out (their time is NaN) instead of raising
        self.skip_corrupt = skip_corrupt
        if _paths is None:
            self.data_dir = find_data_dir(outdir)
            self.paths = list_snapshots(self.data_dir)
        else:
            self.data_dir = Path(outdir)
            self.paths = list(_paths)
        self._times = _times

    @property
    def parts(self) -> np.ndarray:
        """Output numbers (XXXX of Part_XXXX.npz)."""
        return np.array([int(_PART_RE.search(p.name).group(1)) for p in self.paths], dtype=int)

    @property
    def times(self) -> np.ndarray:
        """Simulated time of each snapshot [s]."""
        if self._times is None:
            times = []
            for p in self.paths:
                try:
                    with np.load(p, allow_pickle=False) as data:
                        times.append(float(data["time"]))
                except UNREADABLE_NPZ as exc:
                    if not self.skip_corrupt:
                        raise MeasureError(f"{p}: unreadable snapshot ({unreadable_reason(exc)})"
                                           "; -corrupt:skip leaves such snapshots out"
                                           ) from None
                    times.append(np.nan)
            self._times = np.array(times, dtype=np.float64)
        return self._times

    def __len__(self) -> int:
        return len(self.paths)

    def __getitem__(self, i: int) -> Snapshot:
        try:
            return read_snapshot(self.paths[i])
        except SnapshotError as exc:
            raise MeasureError(f"{exc}; -corrupt:skip leaves such snapshots out") from None

    def __iter__(self) -> Iterator[Snapshot]:
        for i in range(len(self)):
            yield self[i]

    def select(
        self,
        first: int | None = None,
        last: int | None = None,
        tmin: float | None = None,
        tmax: float | None = None,
    ) -> SnapshotSeries:
        """Sub-series by output number (``first``..``last``, inclusive) and time range.

        Raises
        ------
        MeasureError
            If nothing is left.
        """
        parts = self.parts
        keep = np.ones(len(self), dtype=bool)
        if first is not None:
            keep &= parts >= first
        if last is not None:
            keep &= parts <= last
        if tmin is not None or tmax is not None:
            t = self.times
            eps = 1e-9 * max(1.0, float(np.abs(t).max()) if len(t) else 1.0)
            if tmin is not None:
                keep &= t >= tmin - eps
            if tmax is not None:
                keep &= t <= tmax + eps
        if not np.any(keep):
            have = (
                f"parts {parts.min()}..{parts.max()}, "
                f"t = {self.times.min():g}..{self.times.max():g} s"
                if len(self)
                else "no snapshots"
            )
            raise MeasureError(
                f"no snapshot in the requested range (first={first}, last={last}, tmin={tmin}, "
                f"tmax={tmax}); {self.data_dir} has {have}"
            )
        idx = np.flatnonzero(keep)
        times = None if self._times is None else self._times[idx]
        return SnapshotSeries(self.data_dir, [self.paths[i] for i in idx], times,
                              skip_corrupt=self.skip_corrupt)
