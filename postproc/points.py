"""Measuring points: the points file (``-points FILE``) and inline definitions (``-pointsdef:``).

Points file (text, MeasureTool-like; ``#`` starts a comment, blank lines are ignored, numbers are
separated by blanks, commas or semicolons). Blocks, each opened by a keyword line:

``POINTS``
    then one ``x y z`` line per point, up to the next keyword.
``POINTSLIST``
    then three lines: begin ``x0 y0 z0``, step ``dx dy dz``, count ``n``: the n points
    x0 + k dx, k = 0..n-1 (a straight line of points).
``POINTSENDLIST``
    then three lines: begin ``x0 y0 z0``, step ``dx dy dz``, end ``x1 y1 z1``: points from the
    begin point in steps of the step vector up to the end point (included when it falls on the
    step, to within 1e-9 of a step).

Inline definition (``-pointsdef:ITEM,ITEM,...``), items:

``pt=x:y:z``
    one point.
``ptls[x=x0:dx:nx,y=y0:dy:ny,z=z0:dz:nz]``
    a grid, x0 + k dx for k < nx along each axis; an axis given as one number (``y=0``) is fixed.
``ptels[x=x0:dx:x1,y=...,z=...]``
    a grid from x0 to x1 (inclusive) in steps dx along each axis; one number fixes the axis.

Example: ``-pointsdef:ptels[x=0.5,z=0:0.01:1.2]`` is a vertical line of 121 points at x = 0.5.
Grids are ordered with z fastest, then y, then x, so each vertical line is contiguous.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import numpy as np

from postproc.errors import MeasureError
from xmlcase.fileio import read_text

_KEYWORDS = ("POINTS", "POINTSLIST", "POINTSENDLIST")
_SPLIT = re.compile(r"[\s,;]+")


def _endlist(begin: np.ndarray, step: np.ndarray, end: np.ndarray, where: str) -> np.ndarray:
    """Points begin + k step for k = 0..n with the last one not past ``end``."""
    span = end - begin
    moving = np.abs(step) > 0
    if not np.any(moving):
        raise MeasureError(f"{where}: step is zero")
    if np.any(span[moving] * step[moving] < 0):
        raise MeasureError(f"{where}: step points away from the end point")
    n = int(np.floor(np.min(span[moving] / step[moving]) + 1e-9)) + 1
    return begin[None, :] + np.arange(n)[:, None] * step[None, :]


def read_points_file(path: str | os.PathLike) -> np.ndarray:
    """Read a points file (syntax in the module docstring); returns an (n, 3) array.

    Raises
    ------
    MeasureError
        Naming the file and line of the first problem.
    """
    path = Path(path)
    if not path.is_file():
        raise MeasureError(f"{path}: points file not found")
    rows: list[tuple[int, list[str]]] = []
    for lineno, raw in enumerate(read_text(path, MeasureError).splitlines(), start=1):
        text = raw.split("#", 1)[0].strip()
        if text:
            rows.append((lineno, [t for t in _SPLIT.split(text) if t]))
    out: list[np.ndarray] = []
    i = 0
    while i < len(rows):
        lineno, tokens = rows[i]
        key = tokens[0].upper()
        if key not in _KEYWORDS:
            raise MeasureError(
                f"{path}:{lineno}: expected a block keyword {', '.join(_KEYWORDS)}, "
                f"got {tokens[0]!r}"
            )
        i += 1
        if key == "POINTS":
            while i < len(rows) and rows[i][1][0].upper() not in _KEYWORDS:
                out.append(_vector(path, *rows[i], 3)[None, :])
                i += 1
            continue
        if i + 3 > len(rows):
            raise MeasureError(f"{path}:{lineno}: {key} needs three lines (begin, step, "
                               f"{'count' if key == 'POINTSLIST' else 'end'})")
        begin = _vector(path, *rows[i], 3)
        step = _vector(path, *rows[i + 1], 3)
        if key == "POINTSLIST":
            cl, ct = rows[i + 2]
            if len(ct) != 1 or not ct[0].isdigit() or int(ct[0]) < 1:
                raise MeasureError(f"{path}:{cl}: expected a point count (a positive integer)")
            count = int(ct[0])
            out.append(begin[None, :] + np.arange(count)[:, None] * step[None, :])
        else:
            end = _vector(path, *rows[i + 2], 3)
            out.append(_endlist(begin, step, end, f"{path}:{rows[i + 2][0]}"))
        i += 3
    if not out:
        raise MeasureError(f"{path}: no points defined")
    return np.concatenate(out, axis=0)


def _vector(path: Path, lineno: int, tokens: list[str], n: int) -> np.ndarray:
    try:
        vals = [float(t) for t in tokens]
    except ValueError:
        vals = []
    if len(vals) != n:
        raise MeasureError(f"{path}:{lineno}: expected {n} numbers, got {' '.join(tokens)!r}")
    return np.array(vals, dtype=np.float64)


def _split_items(spec: str) -> list[str]:
    """Split on commas that are not inside brackets."""
    items, depth, cur = [], 0, ""
    for ch in spec:
        if ch == "[":
            depth += 1
        elif ch == "]":
            depth -= 1
        if ch == "," and depth == 0:
            items.append(cur)
            cur = ""
        else:
            cur += ch
    items.append(cur)
    return [s.strip() for s in items if s.strip()]


def parse_pointsdef(spec: str) -> np.ndarray:
    """Points of an inline definition (syntax in the module docstring); (n, 3) array."""
    out = []
    for item in _split_items(spec):
        where = f"-pointsdef item {item!r}"
        low = item.lower()
        if low.startswith("pt="):
            parts = item[3:].split(":")
            try:
                vals = [float(v) for v in parts]
            except ValueError:
                vals = []
            if len(vals) != 3:
                raise MeasureError(f"{where}: expected pt=x:y:z")
            out.append(np.array([vals]))
            continue
        m = re.fullmatch(r"(ptls|ptels)\[(.*)\]", item, flags=re.IGNORECASE)
        if not m:
            raise MeasureError(f"{where}: expected pt=x:y:z, ptls[...] or ptels[...]")
        kind = m.group(1).lower()
        axes: dict[str, np.ndarray] = {}
        for sub in m.group(2).split(","):
            if "=" not in sub:
                raise MeasureError(f"{where}: expected axis=values, got {sub!r}")
            ax, val = (s.strip().lower() for s in sub.split("=", 1))
            if ax not in ("x", "y", "z") or ax in axes:
                raise MeasureError(f"{where}: bad or repeated axis {ax!r} (use x, y, z)")
            try:
                nums = [float(v) for v in val.split(":")]
            except ValueError:
                raise MeasureError(f"{where}: {ax}={val!r} is not numeric") from None
            if len(nums) == 1:
                axes[ax] = np.array(nums)
            elif len(nums) == 3:
                a0, da, third = nums
                if kind == "ptls":
                    if third < 1 or third != int(third):
                        raise MeasureError(f"{where}: count in {ax}={val} must be an integer >= 1")
                    axes[ax] = a0 + np.arange(int(third)) * da
                else:
                    axes[ax] = _endlist(np.array([a0]), np.array([da]), np.array([third]), where)[
                        :, 0
                    ]
            else:
                last = "n" if kind == "ptls" else "v1"
                raise MeasureError(f"{where}: {ax}={val!r}: expected v or v0:step:{last}")
        for ax in ("x", "y", "z"):
            axes.setdefault(ax, np.array([0.0]))
        gx, gy, gz = np.meshgrid(axes["x"], axes["y"], axes["z"], indexing="ij")
        out.append(np.c_[gx.ravel(), gy.ravel(), gz.ravel()])
    if not out:
        raise MeasureError("-pointsdef: no points defined")
    return np.concatenate(out, axis=0)


def group_verticals(points: np.ndarray, tol: float = 1e-9) -> list[np.ndarray]:
    """Indices of the points grouped into vertical lines (same x and y), each sorted by z.

    Groups keep the order of first appearance.
    """
    pts = np.asarray(points, dtype=np.float64)
    keys: dict[tuple[float, float], list[int]] = {}
    scale = max(1.0, float(np.abs(pts[:, :2]).max()) if len(pts) else 1.0)
    for i, (x, y) in enumerate(pts[:, :2]):
        k = (round(x / (tol * scale)), round(y / (tol * scale)))
        keys.setdefault(k, []).append(i)
    return [np.array(sorted(v, key=lambda i: pts[i, 2]), dtype=np.intp) for v in keys.values()]
