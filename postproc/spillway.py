"""Spillway analysis of a run: profiles at the step edges, sections 1-1 and 2-2, averages.

The geometry comes from a small JSON file (``measuretool OUTDIR -spillway FILE``)::

    {
      "edges": [[x, z], ...],        step edges (outer corners), top to bottom [m] (required)
      "ymax": 0.3, "dy": 0.002,      profile length normal to the pseudo-bottom and spacing [m]
      "y": 0.0,                      3-D runs: the plane y of the profiles and sections [m]
      "q": 0.058,                    unit discharge for dc, Vc [m^2/s]; default: measured q2
      "crest_z": 0.6,                weir crest elevation [m] (needed for E1)
      "section1": {"x": -0.3, "zbed": 0.0, "ztop": 1.0},   vertical upstream of the weir
      "section2": {"x": 2.5, "zbed": -0.9, "length": 0.3}, normal to the chute at its foot
      "datum_z": -0.9,               bed level at section 2-2 (default section2.zbed)
      "steady": [t0, t1]             averaging window [s]; default: detected from q2 (or q1)
    }

Section 2-2 starts at (x, zbed) on the chute bed and runs along the pseudo-bottom normal
(``alpha_deg`` in section2 overrides the slope; ``band``, default 1 m, is how far on either
side of it particles are matched for q2p); h2 is the clear-water depth along it and v2 the
mean velocity q2/h2. Section 1-1 is vertical; its surface level is zbed + clear-water depth.

``measuretool`` writes (``;``-separated, one header row):

* ``PREFIX_Spillway.csv``: one row per snapshot: Part, Time [s], Y90_k, V90_k per step edge k
  (0 = first edge in the file), and with the sections q1, h1, v1, zs1, q2, h2, v2, E2, H1, E1,
  eta [%] and V12 [m^2], the water volume between sections 1-1 and 2-2 (particles, not
  interpolated), and q2p, the discharge through section 2-2 counted by particle since the
  snapshot before (:func:`postproc.hydraulics.crossing_flux`: the time integral of the flux,
  where q2 is one snapshot's interpolated flux) (lengths m, velocities m/s, discharges
  m^2/s);
* ``PREFIX_SpillwaySummary.csv``: per quantity the mean, standard deviation and sample count
  over the steady window (t_start, t_end), the standard error of the mean by batch means
  (``sem``, over ``batches`` batches; :func:`postproc.hydraulics.batch_mean_error`), Y90/dc
  and V90/Vc in ``normalised``, plus
  ``dV12/dt`` (the storage rate: least-squares slope of V12 over the window, over q in
  ``normalised``) and the q, dc and Vc used; ``Y90p_k`` and ``V90p_k`` are Y90 and V90 of
  the time-mean profile of edge k over the window, the quantity a phase-detection probe
  measures (:func:`postproc.hydraulics.mean_profile_y90`; ``std`` NaN, ``sem`` by batches),
  where the ``Y90_k`` row is the mean of the snapshots' own Y90;
* ``PREFIX_SpillwayProfiles.csv``: long table Part, Time, step, y [m], C [-], V [m/s].
"""

from __future__ import annotations

import json
import math
import os
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from postproc.errors import MeasureError
from postproc.hydraulics import (
    G,
    SectionParticles,
    batch_mean_error,
    critical_depth,
    critical_velocity,
    crossing_flux,
    dissipation_rate,
    energy_downstream,
    energy_upstream,
    line_points,
    mean_profile_y90,
    profile,
    pseudo_bottom,
    section_discharge,
    section_particles,
    steady_window,
    time_average,
    water_volume_between,
    y90_v90,
)
from solver.snapshot import Snapshot
from xmlcase.fileio import read_text


@dataclass
class SpillwaySpec:
    """Geometry and options of a spillway analysis (see module docstring)."""

    edges: np.ndarray
    ymax: float = 0.3
    dy: float = 0.002
    y_plane: float = 0.0
    q: float | None = None
    crest_z: float | None = None
    section1: dict[str, float] | None = None
    section2: dict[str, float] | None = None
    datum_z: float | None = None
    steady: tuple[float, float] | None = None
    extra: dict[str, Any] = field(default_factory=dict)

    @classmethod
    def load(cls, path: str | os.PathLike) -> SpillwaySpec:
        """Read a spillway JSON file; errors name the file and key."""
        path = Path(path)
        if not path.is_file():
            raise MeasureError(f"{path}: spillway file not found")
        try:
            raw = json.loads(read_text(path, MeasureError))
        except json.JSONDecodeError as exc:
            raise MeasureError(f"{path}:{exc.lineno}: invalid JSON ({exc.msg})") from None
        if not isinstance(raw, dict) or "edges" not in raw:
            raise MeasureError(f"{path}: expected an object with 'edges': [[x, z], ...]")
        known = {"edges", "ymax", "dy", "y", "q", "crest_z", "section1", "section2", "datum_z",
                 "steady"}
        unknown = sorted(set(raw) - known)
        if unknown:
            raise MeasureError(f"{path}: unknown key(s) {unknown}; expected {sorted(known)}")
        try:
            edges = np.asarray(raw["edges"], dtype=np.float64)
            spec = cls(
                edges=edges,
                ymax=float(raw.get("ymax", 0.3)),
                dy=float(raw.get("dy", 0.002)),
                y_plane=float(raw.get("y", 0.0)),
                q=None if raw.get("q") is None else float(raw["q"]),
                crest_z=None if raw.get("crest_z") is None else float(raw["crest_z"]),
                section1=_section(raw.get("section1"), ("x", "zbed", "ztop"), path, "section1"),
                section2=_section(raw.get("section2"), ("x", "zbed", "length"), path, "section2"),
                datum_z=None if raw.get("datum_z") is None else float(raw["datum_z"]),
                steady=None if raw.get("steady") is None else tuple(map(float, raw["steady"])),
            )
        except (TypeError, ValueError) as exc:
            raise MeasureError(f"{path}: bad value ({exc})") from None
        if edges.ndim != 2 or edges.shape[1] != 2 or len(edges) < 2:
            raise MeasureError(f"{path}: 'edges' must be at least two [x, z] pairs")
        if spec.dy <= 0 or spec.ymax <= spec.dy:
            raise MeasureError(f"{path}: need 0 < dy < ymax")
        return spec


def _section(raw, required, path, name):
    if raw is None:
        return None
    if not isinstance(raw, dict) or any(k not in raw for k in required):
        raise MeasureError(f"{path}: '{name}' needs keys {list(required)}")
    return {k: float(v) for k, v in raw.items()}


@dataclass
class SnapshotHydraulics:
    """Results of one snapshot: scalars per name, and C, V profiles per step."""

    time: float
    part: int
    scalars: dict[str, float]
    y: np.ndarray
    c: np.ndarray  #: (nsteps, ny)
    v: np.ndarray  #: (nsteps, ny)
    g: float = G  #: gravity magnitude of the run [m/s^2]
    #: the water particles near section 2-2, for the discharge counted by particle
    section2_particles: SectionParticles | None = None


def measuring_lines(spec: SpillwaySpec) -> dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """The lines sampled in each snapshot: name -> (s, points (n, 3), velocity direction (x, z)).

    ``step_k`` for each edge (s = y along the pseudo-bottom normal, velocity along the tangent),
    ``section1`` (vertical, s = height above its bed, velocity along x) and ``section2``
    (normal to the chute, velocity along it).
    """
    pb = pseudo_bottom(spec.edges)
    y = np.arange(0.0, spec.ymax + 0.5 * spec.dy, spec.dy)
    lines = {}
    for k, edge in enumerate(spec.edges):
        lines[f"step_{k}"] = (y, line_points(edge, pb.normal, y, spec.y_plane), pb.tangent)
    if spec.section1 is not None:
        s1 = spec.section1
        z = np.arange(0.0, s1["ztop"] - s1["zbed"] + 0.5 * spec.dy, spec.dy)
        lines["section1"] = (z, line_points((s1["x"], s1["zbed"]), (0.0, 1.0), z, spec.y_plane),
                             np.array([1.0, 0.0]))
    if spec.section2 is not None:
        s2 = spec.section2
        alpha = section2_alpha(spec)
        n = np.array([math.sin(alpha), math.cos(alpha)])
        t = np.array([math.cos(alpha), -math.sin(alpha)])
        s = np.arange(0.0, s2["length"] + 0.5 * spec.dy, spec.dy)
        lines["section2"] = (s, line_points((s2["x"], s2["zbed"]), n, s, spec.y_plane), t)
    return lines


def section2_alpha(spec: SpillwaySpec) -> float:
    """Chute angle at section 2-2 [rad]: ``section2.alpha_deg`` or the pseudo-bottom slope."""
    if spec.section2 is not None and "alpha_deg" in spec.section2:
        return math.radians(spec.section2["alpha_deg"])
    return pseudo_bottom(spec.edges).alpha


def analyse_snapshot(snap: Snapshot, spec: SpillwaySpec, part: int = 0) -> SnapshotHydraulics:
    """Profiles at every step edge, sections 1-1 and 2-2, and the energies of one snapshot.

    All lines are interpolated in one call (one neighbour search per snapshot).
    """
    g = _gravity(snap)
    lines = measuring_lines(spec)
    pts = np.concatenate([v[1] for v in lines.values()])
    dirs = np.concatenate([np.tile(v[2], (len(v[0]), 1)) for v in lines.values()])
    c_flat, v_flat = profile(snap, pts, dirs)
    split = np.cumsum([len(v[0]) for v in lines.values()])[:-1]
    c_of = dict(zip(lines, np.split(c_flat, split), strict=True))
    v_of = dict(zip(lines, np.split(v_flat, split), strict=True))
    nsteps = len(spec.edges)
    y = lines["step_0"][0]
    c_all = np.stack([c_of[f"step_{k}"] for k in range(nsteps)])
    v_all = np.stack([v_of[f"step_{k}"] for k in range(nsteps)])
    scalars: dict[str, float] = {}
    for k in range(nsteps):
        y90, v90 = y90_v90(y, c_all[k], v_all[k])
        scalars[f"Y90_{k}"] = y90
        scalars[f"V90_{k}"] = v90
    if "section1" in lines:
        q1, h1 = section_discharge(lines["section1"][0], c_of["section1"], v_of["section1"])
        scalars.update(q1=q1, h1=h1, v1=q1 / h1 if h1 > 0 else math.nan)
        scalars["zs1"] = spec.section1["zbed"] + h1
    if "section2" in lines:
        q2, h2 = section_discharge(lines["section2"][0], c_of["section2"], v_of["section2"])
        v2 = q2 / h2 if h2 > 0 else math.nan
        alpha = section2_alpha(spec)
        scalars.update(q2=q2, h2=h2, v2=v2, E2=energy_downstream(h2, v2, alpha, g))
    if "section1" in lines and "section2" in lines:
        scalars["V12"] = water_volume_between(snap, spec.section1["x"], spec.section2["x"])
    if "section1" in lines and "section2" in lines and spec.crest_z is not None:
        datum = spec.datum_z if spec.datum_z is not None else spec.section2["zbed"]
        e1 = energy_upstream(spec.crest_z, datum, scalars["zs1"], scalars["v1"], g)
        scalars["H1"] = e1 - (spec.crest_z - datum)
        scalars["E1"] = e1
        scalars["eta"] = dissipation_rate(e1, scalars["E2"])
    crossing = None
    if spec.section2 is not None:
        alpha = section2_alpha(spec)
        crossing = section_particles(
            snap, (spec.section2["x"], spec.section2["zbed"]),
            along=np.array([math.sin(alpha), math.cos(alpha)]),
            downstream=np.array([math.cos(alpha), -math.sin(alpha)]),
            band=spec.section2.get("band", SECTION2_BAND))
    return SnapshotHydraulics(snap.time, part, scalars, y, c_all, v_all, g, crossing)


#: half-width [m] of the band around section 2-2 whose particles are kept for the discharge
#: counted by particle (``section2.band`` overrides it): more than the farthest a particle
#: moves between two snapshots
SECTION2_BAND = 1.0


def _gravity(snap: Snapshot) -> float:
    gvec = snap.meta.get("gravity")
    if gvec is None:
        return G
    return float(np.linalg.norm(np.asarray(gvec, dtype=np.float64))) or G


@dataclass
class SpillwayResult:
    """A series' results: per-snapshot table, steady window, averages, mean profiles."""

    table: pd.DataFrame
    window: tuple[float, float]
    summary: pd.DataFrame
    y: np.ndarray
    c_mean: np.ndarray
    v_mean: np.ndarray
    profiles: pd.DataFrame


def analyse_series(results: list[SnapshotHydraulics], spec: SpillwaySpec) -> SpillwayResult:
    """Tabulate, find or apply the steady window, average with standard deviations and the
    standard errors of the means (batch means, :func:`postproc.hydraulics.batch_mean_error`)."""
    if not results:
        raise MeasureError("spillway: no snapshot analysed")
    rows = [{"Part": r.part, "Time [s]": r.time, **r.scalars} for r in results]
    if spec.section2 is not None and all(r.section2_particles is not None for r in results):
        # q2p: the discharge through section 2-2 counted by particle since the snapshot before
        order = sorted(range(len(results)), key=lambda i: results[i].time)
        for i in order:
            rows[i]["q2p"] = math.nan
        for prev, cur in zip(order[:-1], order[1:], strict=True):
            rows[cur]["q2p"] = crossing_flux(results[prev].section2_particles,
                                             results[cur].section2_particles,
                                             spec.section2["length"])
    table = pd.DataFrame(rows)
    t = table["Time [s]"].to_numpy()
    if spec.steady is not None:
        window = spec.steady
    else:
        key = "q2" if "q2" in table else ("q1" if "q1" in table else None)
        if key is None:
            y90cols = [c for c in table.columns if c.startswith("Y90_")]
            series = table[y90cols].mean(axis=1).to_numpy()
        else:
            series = table[key].to_numpy()
        window = steady_window(t, series)
    sel = (t >= window[0] - 1e-9) & (t <= window[1] + 1e-9)
    if not np.any(sel):
        raise MeasureError(f"spillway: no snapshot in the steady window {window}")
    q = spec.q
    if q is None:
        q = time_average(t, table["q2"].to_numpy(), window)[0] if "q2" in table else None
    dc = critical_depth(q, results[0].g) if q else math.nan
    vc = critical_velocity(q, results[0].g) if q else math.nan
    summary_rows = []
    for col in table.columns[2:]:
        mean, std, n = time_average(t, table[col].to_numpy(), window)
        sem, batches = batch_mean_error(t, table[col].to_numpy(), window)
        row = {"quantity": col, "mean": mean, "std": std, "n": n, "sem": sem,
               "batches": batches}
        if col.startswith("Y90_"):
            row.update(normalised=mean / dc, norm_std=std / dc, norm_by="dc")
        elif col.startswith("V90_"):
            row.update(normalised=mean / vc, norm_std=std / vc, norm_by="Vc")
        summary_rows.append(row)
    # Y90 and V90 of the time-mean profiles, as a probe measures them (mean_profile_y90)
    t_snap = np.array([r.time for r in results])
    y_prof = results[0].y
    for k in range(results[0].c.shape[0]):
        y90, v90, y90_se, v90_se, b = mean_profile_y90(
            t_snap, y_prof, np.stack([r.c[k] for r in results]),
            np.stack([r.v[k] for r in results]), window)
        n_win = int(sel.sum())
        summary_rows.append({"quantity": f"Y90p_{k}", "mean": y90, "std": math.nan, "n": n_win,
                             "sem": y90_se, "batches": b, "normalised": y90 / dc,
                             "norm_std": math.nan, "norm_by": "dc"})
        summary_rows.append({"quantity": f"V90p_{k}", "mean": v90, "std": math.nan, "n": n_win,
                             "sem": v90_se, "batches": b, "normalised": v90 / vc,
                             "norm_std": math.nan, "norm_by": "Vc"})
    if "V12" in table and sel.sum() >= 2:
        # storage rate between the sections (least-squares slope of V12 over the window): the
        # flow is steady when it is small against q (q1 - q2 = dV12/dt)
        rate = float(np.polyfit(t[sel], table["V12"].to_numpy()[sel], 1)[0])
        row = {"quantity": "dV12/dt", "mean": rate, "std": 0.0, "n": int(sel.sum()),
               "sem": math.nan, "batches": 0}
        if q:
            row.update(normalised=rate / q, norm_std=0.0, norm_by="q")
        summary_rows.append(row)
    summary_rows.append({"quantity": "q_ref", "mean": q, "std": 0.0, "n": 0})
    summary_rows.append({"quantity": "dc", "mean": dc, "std": 0.0, "n": 0})
    summary_rows.append({"quantity": "Vc", "mean": vc, "std": 0.0, "n": 0})
    summary = pd.DataFrame(summary_rows)
    summary.insert(0, "t_end [s]", window[1])
    summary.insert(0, "t_start [s]", window[0])
    idx = np.flatnonzero(sel)
    with warnings.catch_warnings():
        # all-NaN columns (dry samples above the flow) are expected: keep them NaN quietly
        warnings.simplefilter("ignore", RuntimeWarning)
        c_mean = np.nanmean(np.stack([results[i].c for i in idx]), axis=0)
        v_mean = np.nanmean(np.stack([results[i].v for i in idx]), axis=0)
    y = results[0].y
    prof_rows = []
    for r in results:
        for k in range(r.c.shape[0]):
            prof_rows.append(pd.DataFrame({"Part": r.part, "Time [s]": r.time, "step": k,
                                           "y [m]": r.y, "C [-]": r.c[k], "V [m/s]": r.v[k]}))
    profiles = pd.concat(prof_rows, ignore_index=True)
    return SpillwayResult(table, (float(window[0]), float(window[1])), summary, y, c_mean,
                          v_mean, profiles)

