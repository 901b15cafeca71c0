"""gencase: case XML -> particle set, resolved XML, summary JSON and VTK previews.

Initial density (``<rhopgradient>``) follows the inverse of Tait's equation of state
``p = B ((rho/rho0)^gamma - 1)`` (Monaghan 1994) under hydrostatic pressure
``p = rho0 |g| (H - z)``::

    rho = rho0 (1 + rho0 |g| (H - z) / B)^(1/gamma)

with ``H`` the top of the fluid in the particle's (x, y) column (``rhopgradient`` 2) or the
highest fluid particle of the case (3); ``rhopgradient`` 1 gives rho0 everywhere. Boundary
particles start at rho0, as in DualSPHysics' GenCase, unless the stepsph parameter
``BoundRhopInit`` is 1: then a boundary particle within ``2h + dp`` (horizontally) of a fluid
column gets the hydrostatic density of the nearest fluid column, never below rho0 (DBC clamps
boundary density at rho0; Crespo et al. 2007).
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from xmlcase.buffers import ZoneFill, fill_buffers
from xmlcase.case import Case, InitialRotation, MkBlock, resolve_constants
from xmlcase.draw import Drawer, DrawState
from xmlcase.errors import CaseError
from xmlcase.fileio import atomic_write_bytes, atomic_write_text
from xmlcase.inout import RhopMode
from xmlcase.lattice import BOUND, FLUID, DrawError, Lattice
from xmlcase.particleset import ParticleSet, ParticleType, write_particleset
from xmlcase.phases import PhaseKind

SAVE_CHOICES = ("vtkall", "vtkbound", "vtkfluid", "shapes")


@dataclass
class GenResult:
    """What :func:`generate` built."""

    case: Case  # with resolved constants
    pset: ParticleSet
    blocks: list[MkBlock]
    lattice: Lattice
    draw: DrawState
    timings: dict[str, float] = field(default_factory=dict)
    #: buffer particles per inout zone (empty without zones)
    fills: list[ZoneFill] = field(default_factory=list)

    def summary(self) -> dict[str, Any]:
        """The ``NAME.gencase.json`` content."""
        c = self.case.constants
        bound = self.pset.count(ParticleType.FIXED) + self.pset.count(ParticleType.MOVING)
        fluid = self.pset.count(ParticleType.FLUID)
        buffer = self.pset.count(ParticleType.BUFFER)
        mk = {str(b.mk): b.count for b in self.blocks}
        pos = self.pset.pos
        bmin = pos.min(axis=0).tolist() if self.pset.n else [0.0] * 3
        bmax = pos.max(axis=0).tolist() if self.pset.n else [0.0] * 3
        dmin, dmax = self.case.parameters.simulation_domain.resolve(tuple(bmin), tuple(bmax))
        return {
            "name": self.case.name,
            "dim": self.case.dim,
            "data2d_posy": self.case.data2d_posy,
            "total": self.pset.n,
            "bound": bound,
            "fluid": fluid,
            "buffer": buffer,
            "moving": self.pset.count(ParticleType.MOVING),
            "air": int(np.count_nonzero(self.pset.phase)) if self.pset.phase is not None else 0,
            "mk": mk,
            "blocks": [
                {"type": b.kind, "mk": b.mk, "mkrel": b.mkrel, "begin": b.begin,
                 "count": b.count, **({"zone": b.zone} if b.zone is not None else {})}
                for b in self.blocks
            ],
            "phases": meta_phases(self.case),
            "inout": [{"zone": f.zone.index, "mk": f.zone.mk, "count": len(f.pos),
                       "converted": f.converted, "removed_fluid": f.removed,
                       "zsurf": f.zone.zsurf, "velocity": f.zone.velocity}
                      for f in self.fills],
            "dp": self.case.geometry.dp,
            "h": c.h,
            "c0": c.speedsound,
            "b": c.b,
            "hswl": c.hswl,
            "speedsystem": c.speedsystem,
            "rhop0": c.rhop0,
            "gamma": c.gamma,
            "mass_fluid": c.massfluid,
            "mass_bound": c.massbound,
            "bbox_min": bmin,
            "bbox_max": bmax,
            "domain_min": list(dmin),
            "domain_max": list(dmax),
            "timings_s": self.timings,
            "warnings": list(self.case.warnings),
        }


#: GenCase's particle order: fixed, moving, floating boundaries, then fluid (buffers last)
BLOCK_ORDER = ((BOUND, "fixed"), (BOUND, "moving"), (BOUND, "floating"), (FLUID, "fluid"))
_PTYPE = {"fixed": ParticleType.FIXED, "moving": ParticleType.MOVING,
          "floating": ParticleType.FLOATING, "fluid": ParticleType.FLUID}


def _bound_kind(case: Case, mkbound: int) -> str:
    """``moving`` for an mkbound a ``<motion><objreal ref>`` moves, ``floating`` for one of
    ``<floatings>``, else ``fixed``."""
    if mkbound in case.moving_mkbounds:
        return "moving"
    if mkbound in case.floating_mkbounds:
        return "floating"
    return "fixed"


def _check_block_mks(case: Case, blocks: list[MkBlock], warnings: list[str]) -> None:
    """A floating body must have particles (GenCase refuses an empty one); a motion whose
    mkbound draws nothing only warns (the motion then moves nothing)."""
    drawn = {b.mkrel for b in blocks if b.kind != "fluid"}
    for mk in sorted(case.floating_mkbounds - drawn):
        raise CaseError(f"floating mkbound={mk} has no particles", file=case.source,
                        element="floating", expected="a floating body drawn with "
                        f'<setmkbound mk="{mk}"/>')
    missing = sorted(case.moving_mkbounds - drawn)
    if missing:
        warnings.append(f"{case.source}: <motion> moves mkbound {missing}, which has no "
                        "particles")


def _tait_inplace(out: np.ndarray, depth: np.ndarray, rho0: float, g: float, b: float,
                  gamma: float) -> None:
    """Hydrostatic density from Tait's EOS into ``out``: ``rho0 (1 + rho0 g depth / B)^(1/gamma)``
    (in place: gencase handles millions of particles, temporaries cost page faults)."""
    np.multiply(depth, rho0 * g / b, out=out)
    out += 1.0
    np.power(out, 1.0 / gamma, out=out)
    out *= rho0


def _rotate_about_axis(pos: np.ndarray, sel: np.ndarray, rot: InitialRotation) -> None:
    """Turn ``pos[sel]`` by ``rot.angle`` degrees about the axis p1 -> p2 (Rodrigues'
    rotation), clockwise seen from p2 for a positive angle as GenCase's ``rotate`` (GenCase
    v5.0.229: RotatedBox's mkbound 3, angle -40 about +z, lands on the positions of its
    output)."""
    p1 = np.asarray(rot.p1, dtype=np.float64)
    k = np.asarray(rot.p2, dtype=np.float64) - p1
    k /= np.linalg.norm(k)
    t = -np.radians(rot.angle)
    q = pos[sel] - p1
    q = (q * np.cos(t) + np.cross(k, q) * np.sin(t)
         + np.outer(q @ k, k) * (1 - np.cos(t)))
    pos[sel] = q + p1


def generate(case: Case) -> GenResult:
    """Build the particles of ``case`` (raises :class:`CaseError` on drawing problems)."""
    t0 = time.perf_counter()
    ctes = case.constants
    gen_warnings: list[str] = []
    if ctes.lattice_bound != 1 or ctes.lattice_fluid != 1:
        # GenCase v5.0.229 places the cubic lattice for lattice 2 too (same counts)
        gen_warnings.append(f"{case.source}: <lattice> 2 is placed as lattice 1, as GenCase "
                            "v5.0 does")
    geo = case.geometry
    try:
        lat = Lattice.from_box(geo.dp, geo.pointmin, geo.pointmax, geo.pointref, case.dim)
        draw = Drawer(lat, geo.pointmin, geo.pointmax).run(case.commands)
    except DrawError as exc:
        msg = str(exc)
        line = None
        if msg.startswith("line "):
            head, _, msg = msg.partition(": ")
            try:
                line = int(head.split()[1])
            except ValueError:
                line = None
        raise CaseError(msg, file=case.source, line=line, element="mainlist") from None
    fills: list[ZoneFill] = []
    if case.inout is not None:
        _check_zone_mks(case, lat)
        air = case.phases.air_mkfluids if case.phases is not None else frozenset()
        inout, fills = fill_buffers(lat, case.inout, air)
        case = dataclasses.replace(case, inout=inout)
    t_draw = time.perf_counter()

    gen_warnings.extend(draw.warnings)
    # particles: boundaries first, then fluid; one contiguous block per mk, grid order inside
    mkc = case.mkconfig
    block_idx: list[np.ndarray] = []
    blocks: list[MkBlock] = []
    # particles of free drawings (off the lattice) end their mk's block
    free: dict[tuple[int, int], list[np.ndarray]] = {}
    for group in draw.free:
        if len(group.pos):
            free.setdefault((group.state, group.mk), []).append(group.pos)
    free_pos = {key: np.concatenate(v) for key, v in free.items()}
    block_free: list[np.ndarray | None] = []
    begin = 0
    for state, kind in BLOCK_ORDER:
        smask = lat.state == state
        present = np.nonzero(np.bincount(lat.mk[smask], minlength=1))[0]
        if not smask.any():
            present = np.zeros(0, dtype=np.int64)
        extra = [mk for st_, mk in free_pos if st_ == state]
        if extra:
            present = np.union1d(present, extra).astype(np.int64)
        if not len(present):
            continue
        for mkrel in present:
            mkrel = int(mkrel)
            if state == BOUND and _bound_kind(case, mkrel) != kind:
                continue
            limit = mkc.fluidcount if state == FLUID else mkc.boundcount
            if mkrel >= limit:
                raise CaseError(
                    f"mk{'fluid' if state == FLUID else 'bound'}={mkrel} is outside "
                    f"<mkconfig> ({'fluidcount' if state == FLUID else 'boundcount'}={limit})",
                    file=case.source, element="mkconfig",
                    expected=f"mk values below {limit}")
            sel = smask if len(present) == 1 else smask & (lat.mk == mkrel)
            idx = np.flatnonzero(sel)
            fpos = free_pos.get((state, mkrel))
            block_idx.append(idx)
            block_free.append(fpos)
            count = len(idx) + (0 if fpos is None else len(fpos))
            gmk = mkc.global_mk("fluid" if state == FLUID else "bound", mkrel)
            blocks.append(MkBlock(kind=kind, mk=gmk, mkrel=mkrel, begin=begin, count=count))
            begin += count
        del smask
    _check_block_mks(case, blocks, gen_warnings)
    for f in fills:
        if len(f.pos):
            blocks.append(MkBlock(kind="fluid", mk=f.zone.mk, mkrel=f.zone.mkfluid, begin=begin,
                                  count=len(f.pos), zone=f.zone.index))
            begin += len(f.pos)
    n = begin
    if n == 0:
        raise CaseError("the case generates no particles", file=case.source,
                        element="mainlist", expected="drawings inside pointmin..pointmax")
    nbound = sum(b.count for b in blocks if b.kind != "fluid")

    # constants from the fluid's z-extent (read off the lattice: no particle arrays needed)
    nx, ny, nz = lat.shape
    xc, yc, zc = (lat.axis_coords(ax) for ax in range(3))
    fluid_mask = lat.state == FLUID
    air_mask = None
    air_mks = case.phases.air_mkfluids if case.phases is not None else frozenset()
    if air_mks:
        # hswl, c0 and the water's hydrostatic columns come from the water alone
        air_mask = fluid_mask & np.isin(lat.mk, list(air_mks))
        fluid_mask &= ~air_mask
    has = fluid_mask.any(axis=2)  # (nx, ny) columns holding (water) fluid
    zrows = np.nonzero(fluid_mask.any(axis=(0, 1)))[0]
    info = {"fluid_zmin": float(zc[zrows[0]]) if len(zrows) else None,
            "fluid_zmax": float(zc[zrows[-1]]) if len(zrows) else None}
    bz = [f.pos[:, 2] for f in fills if len(f.pos) and f.zone.mkfluid not in air_mks]
    if bz:  # buffer particles are fluid for hswl, as DualSPHysics counts inout fluid
        bmin, bmax = min(float(b.min()) for b in bz), max(float(b.max()) for b in bz)
        info["fluid_zmin"] = bmin if info["fluid_zmin"] is None else min(info["fluid_zmin"], bmin)
        info["fluid_zmax"] = bmax if info["fluid_zmax"] is None else max(info["fluid_zmax"], bmax)
    case = resolve_constants(case, info)
    ctes = case.constants
    if not any(case.constants.gravity) and case.constants_def is not None and (
            case.constants_def.speedsound is None):
        gen_warnings.append(f"{case.source}: gravity is 0, so the automatic speed of sound "
                            "(from sqrt(g hswl)) comes out 0: give <speedsound value=... "
                            'auto="false"/>')
    if not ctes.speedsound or ctes.speedsound <= 0:
        # GenCase writes such a case; the solver refuses c0 = 0 when it runs it
        gen_warnings.append(f"{case.source}: the speed of sound resolves to 0 (no fluid height "
                            'and no speedsound): give <speedsound value="..." auto="false"/>')
    g = abs(ctes.gravity[2])
    phase_of: dict[int, Any] = {}
    if case.phases is not None:
        case = dataclasses.replace(case, phases=case.phases.resolve(
            dp=case.geometry.dp, dim=case.dim, water_c0=ctes.speedsound, water_b=ctes.b,
            h=ctes.h, water_rhop0=ctes.rhop0))
        phase_of = {p.mkfluid: p for p in case.phases.air}
    has_air = air_mask is not None and bool(air_mask.any())
    hydro = ctes.rhopgradient in (2, 3) and (len(zrows) > 0 or has_air) and g > 0
    col_top = near_top = near_ok = p_lat = None
    if hydro:
        top_idx = nz - 1 - np.argmax(fluid_mask[:, :, ::-1], axis=2)
        col_top = np.where(has, zc[top_idx], np.nan)
        if ctes.rhopgradient == 3 and len(zrows):
            col_top = np.where(has, zc[zrows[-1]], np.nan)
        if has_air:
            p_lat = _column_pressure(lat, case, g, air_mask)
        col_top = col_top.ravel()  # per column index ix * ny + iy
        if case.parameters.bound_rhop_init == 1 and nbound:
            from scipy import ndimage  # only this option needs it (0.3 s import)

            dist, (ni, nj) = ndimage.distance_transform_edt(~has, return_indices=True,
                                                            sampling=(lat.dp, lat.dp))
            near_top = col_top.reshape(nx, ny)[ni, nj].ravel()
            near_ok = (dist <= 2.0 * ctes.h + lat.dp).ravel() & np.isfinite(near_top)
    del fluid_mask

    pos = np.empty((n, 3), dtype=np.float64)
    rho = np.full(n, ctes.rhop0, dtype=np.float64)
    ptype = np.full(n, ParticleType.FLUID, dtype=np.uint8)
    for blk in blocks:
        ptype[blk.begin:blk.begin + blk.count] = _PTYPE[blk.kind]
    mk = np.empty(n, dtype=np.uint16)
    big = max((b.count for b in blocks if b.zone is None), default=1)
    ibuf = np.empty(big, dtype=np.int64)  # reused scratch: fewer fresh pages per block
    fbuf = np.empty(big, dtype=np.float64)
    for blk, idx, fpos in zip(blocks, block_idx, block_free, strict=False):  # buffers after
        mk[blk.begin:blk.begin + blk.count] = blk.mk
        m = len(idx)
        sl = slice(blk.begin, blk.begin + m)
        if fpos is not None:  # free particles: their positions, rho0
            pos[blk.begin + m:blk.begin + blk.count] = fpos
        col, fb = ibuf[:m], fbuf[:m]
        pidx = idx.copy() if p_lat is not None and blk.kind == "fluid" else None
        np.floor_divide(idx, nz, out=col)  # column index ix * ny + iy
        np.remainder(idx, nz, out=idx)  # idx becomes iz
        np.take(zc, idx, out=fb)
        pos[sl, 2] = fb
        if ny == 1:
            pos[sl, 1] = yc[0]
            np.take(xc, col, out=fb)
            pos[sl, 0] = fb
        else:
            np.floor_divide(col, ny, out=idx)  # ix
            np.take(xc, idx, out=fb)
            pos[sl, 0] = fb
            np.remainder(col, ny, out=idx)  # iy
            np.take(yc, idx, out=fb)
            pos[sl, 1] = fb
        if not hydro:
            continue
        r = rho[sl]
        if p_lat is not None and blk.kind == "fluid":
            # two-phase: the pressure of the fluid above the node, through the phase's EOS
            ph = phase_of.get(blk.mkrel)
            np.take(p_lat, pidx, out=fb)
            if ph is None:
                _tait_inplace(r, fb, ctes.rhop0, 1.0 / ctes.rhop0, ctes.b, ctes.gamma)
            else:
                _tait_inplace(r, fb, ph.rhop0, 1.0 / ph.rhop0, ph.b, ph.gamma)
        elif blk.kind == "fluid":
            np.take(col_top, col, out=fb)
            np.subtract(fb, pos[sl, 2], out=fb)  # depth below the column's top particle
            _tait_inplace(r, fb, ctes.rhop0, g, ctes.b, ctes.gamma)
        elif near_top is not None:
            np.take(near_top, col, out=fb)
            np.subtract(fb, pos[sl, 2], out=fb)
            fb[~near_ok[col]] = 0.0  # no fluid column within reach: rho0
            np.maximum(fb, 0.0, out=fb)  # above the water: rho0 (DBC clamps at rho0)
            _tait_inplace(r, fb, ctes.rhop0, g, ctes.b, ctes.gamma)
    del block_idx
    phase_arr = None
    if phase_of:
        phase_arr = np.zeros(n, dtype=np.uint8)
        for blk in blocks:
            # buffers of a zone with an air mkfluid are air too
            ph = phase_of.get(blk.mkrel) if blk.kind == "fluid" else None
            if ph is None:
                continue
            phase_arr[blk.begin:blk.begin + blk.count] = PhaseKind.AIR
            if not hydro:
                rho[blk.begin:blk.begin + blk.count] = ph.rhop0
    vel = np.zeros((n, 3), dtype=np.float64)
    for iv in case.initials:
        if isinstance(iv, InitialRotation):
            _rotate_about_axis(pos, mk == mkc.global_mk(iv.kind, iv.mk), iv)
            continue
        gmk = mkc.global_mk("fluid", iv.mkfluid)
        vel[mk == gmk] = iv.velocity
    zone_arr = None
    if case.inout is not None:
        zone_arr = np.full(n, 255, dtype=np.uint8)
        for blk, f in zip([b for b in blocks if b.zone is not None],
                          [f for f in fills if len(f.pos)], strict=True):
            sl = slice(blk.begin, blk.begin + blk.count)
            z = f.zone
            pos[sl] = f.pos
            mk[sl] = z.mk
            ptype[sl] = ParticleType.BUFFER
            zone_arr[sl] = z.index
            vel[sl] = z.velocity_vector
            if z.mkfluid in phase_of:  # an air buffer starts at the air's rho0
                rho[sl] = phase_of[z.mkfluid].rhop0
            elif z.rhop_mode != RhopMode.FIXED and z.zsurf is not None:
                # hydrostatic (mode 1), or the starting value of an extrapolated density (2)
                rho[sl] = z.hydrostatic_density(f.pos[:, 2], ctes.rhop0, g, ctes.b, ctes.gamma)
            else:
                rho[sl] = ctes.rhop0
    mass = np.full(n, ctes.massfluid, dtype=np.float64)
    mass[:nbound] = ctes.massbound
    for blk in blocks:
        ph = phase_of.get(blk.mkrel) if blk.kind == "fluid" else None
        if ph is not None:
            mass[blk.begin:blk.begin + blk.count] = ph.mass  # rho0_air dp^dim
    meta = {
        "name": case.name,
        "dim": case.dim,
        "dp": case.geometry.dp,
        "h": ctes.h,
        "data2d_posy": case.data2d_posy,
        "rhop0": ctes.rhop0,
        "gamma": ctes.gamma,
        "b": ctes.b,
        "c0": ctes.speedsound,
        "gravity": list(ctes.gravity),
        "mass_bound": ctes.massbound,
        "mass_fluid": ctes.massfluid,
        "mkconfig": {"boundcount": mkc.boundcount, "fluidcount": mkc.fluidcount},
        "mk_blocks": [{"type": b.kind, "mk": b.mk, "mkrel": b.mkrel, "begin": b.begin,
                       "count": b.count} for b in blocks],
        "rhopgradient": ctes.rhopgradient,
        "bound_rhop_init": case.parameters.bound_rhop_init,
        "case_xml": f"{case.name}.xml",
    }
    if case.phases is not None:
        meta["phases"] = meta_phases(case)
        meta["two_phase_chi"] = case.phases.chi
        meta["two_phase_beta"] = case.phases.beta
    if case.inout is not None:
        meta["inout_blocks"] = [{"zone": b.zone, "mk": b.mk, "begin": b.begin, "count": b.count}
                                for b in blocks if b.zone is not None]
    pset = ParticleSet(pos=pos, vel=vel, rho=rho, mass=mass, ptype=ptype, mk=mk,
                       idp=np.arange(n, dtype=np.uint32), meta=meta, zone=zone_arr,
                       phase=phase_arr)
    t_end = time.perf_counter()
    if gen_warnings:
        case = dataclasses.replace(case, warnings=(*case.warnings, *gen_warnings))
    return GenResult(case=case, pset=pset, blocks=blocks, lattice=lat, draw=draw,
                     timings={"draw": t_draw - t0, "particles": t_end - t_draw}, fills=fills)


def _column_pressure(lat: Lattice, case: Case, g: float, air_mask: np.ndarray) -> np.ndarray:
    """Hydrostatic pressure of a two-phase case at every node (flat, lattice order):
    ``p_k = g dp sum_{j above k} rho0_j`` over the fluid nodes above node k in its column
    (water rho0 or the air phase's rho0; void and boundary nodes carry no weight), so the top
    fluid node has p = 0, air under water (a bubble) carries the water above it and water under
    air the air's weight. gencase turns it into density with each phase's Tait EOS."""
    assert case.phases is not None
    w = np.where(lat.state == FLUID, case.constants.rhop0, 0.0)
    for ph in case.phases.air:
        w[air_mask & (lat.mk == ph.mkfluid)] = ph.rhop0
    above = np.cumsum(w[:, :, ::-1], axis=2)[:, :, ::-1] - w  # sum over the nodes above
    above *= g * lat.dp
    return above.ravel()


def meta_phases(case: Case) -> list[dict[str, Any]] | None:
    """The resolved air phases as JSON-ready dicts (None for a single-phase case)."""
    if case.phases is None:
        return None
    return [{"mkfluid": p.mkfluid, "mk": p.mk, "type": p.kind.name.lower(), "rhop0": p.rhop0,
             "gamma": p.gamma, "c0": p.speedsound, "b": p.b, "mass": p.mass}
            for p in case.phases.phases]


def _check_zone_mks(case: Case, lat: Lattice) -> None:
    """A zone's buffer mk must not also be drawn as ordinary fluid."""
    assert case.inout is not None
    used = set(np.unique(lat.mk[lat.state == FLUID]).tolist())
    for z in case.inout.zones:
        if z.mkfluid in used:
            raise CaseError(
                f"inout zone {z.index} uses mkfluid={z.mkfluid} for its buffer, but the "
                f"drawing also makes ordinary fluid with mkfluid={z.mkfluid}", file=case.source,
                line=z.line, element="inoutzone",
                expected='another <inoutzone mkfluid="..."> (stepsph extension) or another '
                         "setmkfluid in the drawing")


def write_outputs(
    res: GenResult, outdir: str | Path, *, save: set[str] | None = None,
    overrides: Mapping[str, float] | None = None,
) -> dict[str, Path]:
    """Write ``NAME.xml``, ``NAME.particles.npz``, ``NAME.gencase.json``, the ``NAME.out`` log
    and the VTK previews chosen by ``save`` (default all)."""
    from xmlcase.vtkout import preview_arrays, write_points_vtk, write_shapes_vtk
    from xmlcase.writer import write_resolved

    save = set(SAVE_CHOICES) if save is None else save
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    name = res.case.name
    out: dict[str, Path] = {}
    t0 = time.perf_counter()
    out["xml"] = write_resolved(outdir / f"{name}.xml", res.case, res.blocks, overrides=overrides)
    if res.case.motion is not None:
        # motion data files go beside the resolved case, where its relative names point
        _copy_motion_files(res.case, outdir)
    out["particles"] = write_particleset(outdir / f"{name}.particles.npz", res.pset)
    t1 = time.perf_counter()
    p = res.pset
    nb = p.count(ParticleType.FIXED) + p.count(ParticleType.MOVING)
    arrays = preview_arrays(p) if save & {"vtkall", "vtkbound", "vtkfluid"} else {}
    for key, suffix, sel in (("vtkall", "All", slice(None)), ("vtkbound", "Bound", slice(0, nb)),
                             ("vtkfluid", "Fluid", slice(nb, None))):
        if key in save:
            out[f"vtk_{suffix.lower()}"] = write_points_vtk(
                outdir / f"{name}_{suffix}.vtk", p, sel, arrays)
    if "shapes" in save:
        for sname, shapes in res.draw.shapes.items():
            # shapeout file="": GenCase names the shapes file after the case
            fname = f"{name}__{sname}_Actual.vtk" if sname else f"{name}_Actual.vtk"
            path = write_shapes_vtk(outdir / fname, shapes)
            if path is not None:
                out[f"shape_{sname}"] = path
    t2 = time.perf_counter()
    res.timings["write_data"] = t1 - t0
    res.timings["write_vtk"] = t2 - t1
    summary = res.summary()
    out["json"] = atomic_write_text(outdir / f"{name}.gencase.json",
                                    json.dumps(summary, indent=2) + "\n")
    # the log GenCase users look for (CaseX.out): the printed summary plus warnings
    log = [format_summary(summary), *(f"warning: {w}" for w in res.case.warnings)]
    out["log"] = atomic_write_text(outdir / f"{name}.out", "\n".join(log) + "\n")
    return out


def _copy_motion_files(case: Case, outdir: Path) -> None:
    """Copy the data files of ``<motion>`` movements (``mvrectfile``/``mvrotfile``) whose
    names are relative into ``outdir`` under the same relative name."""
    assert case.motion is not None
    base = Path(case.source).parent.resolve()
    for src in case.motion.files:
        try:
            rel = src.resolve().relative_to(base)
        except ValueError:
            continue  # outside the case folder (absolute or ../): read from where it is
        dst = outdir / rel
        if dst.resolve() == src.resolve():
            continue
        dst.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_bytes(dst, src.read_bytes())


def format_summary(summary: Mapping[str, Any]) -> str:
    """Human-readable gencase report (counts per MK and type, dp, h, c0, B, masses)."""
    lines = [f"Case {summary['name']} ({summary['dim']}-D)"]
    for b in summary["blocks"]:
        kind = "Fluid" if b["type"] == "fluid" else "Bound"
        rel = "mkfluid" if b["type"] == "fluid" else "mkbound"
        extra = f" (inout zone {b['zone']} buffer)" if "zone" in b else ""
        extra += " (moving)" if b["type"] == "moving" else ""
        lines.append(f"  {kind:5s} MK={b['mk']:<5d} ({rel}={b['mkrel']}): {b['count']:,} "
                     f"particles{extra}")
    buf = summary.get("buffer", 0)
    lines.append(f"  Total {summary['total']:,} = bound {summary['bound']:,} + fluid "
                 f"{summary['fluid']:,}" + (f" + buffer {buf:,}" if buf else ""))
    for ph in summary.get("phases") or []:
        lines.append(f"  Air   MK={ph['mk']:<5d} (mkfluid={ph['mkfluid']}): rho0={ph['rhop0']:g} "
                     f"gamma={ph['gamma']:g} c0={ph['c0']:.6g} m/s B={ph['b']:.6g} Pa "
                     f"mass={ph['mass']:.6g} kg")
    lines.append(f"  dp={summary['dp']:g} m  h={summary['h']:.7g} m  hswl={summary['hswl']:.6g} m "
                 f" speedsystem={summary['speedsystem']:.6g} m/s")
    lines.append(f"  c0={summary['c0']:.6g} m/s  B={summary['b']:.7g} Pa  "
                 f"mass_fluid={summary['mass_fluid']:.6g} kg  mass_bound="
                 f"{summary['mass_bound']:.6g} kg")
    if not math.isclose(summary["total"], summary["bound"] + summary["fluid"] + buf):
        lines.append("  (other particle types present)")
    return "\n".join(lines)
