"""The particle set file: the contract between ``gencase`` and the solver.

Format ``stepsph.particleset`` version 1 (documented in ``docs/formats.md``): one uncompressed
``.npz`` archive, ``OUTDIR/NAME.particles.npz``, holding

========== ========= ======== =====================================================
key        dtype     shape    meaning
========== ========= ======== =====================================================
format     str       ()       ``"stepsph.particleset"``
version    int64     ()       format version (1)
meta       str       ()       JSON: name, dim (2 or 3), dp, h, data2d_posy, ...
pos        float64   (n, 3)   position [m]; 2-D cases lie on the plane y = data2d_posy
vel        float64   (n, 3)   initial velocity [m/s]
rho        float64   (n,)     initial density [kg/m^3]
mass       float64   (n,)     particle mass [kg]
ptype      uint8     (n,)     particle type, :class:`ParticleType`
mk         uint16    (n,)     DualSPHysics global MK (fluid mkfluid+1, bound mkbound+fluidcount+1)
idp        uint32    (n,)     unique particle id, 0..n-1 in file order
========== ========= ======== =====================================================

Optional arrays (present only when the case needs them; readers of version 1 files without
them see ``None``):

========== ========= ======== =====================================================
key        dtype     shape    meaning
========== ========= ======== =====================================================
phase      uint8     (n,)     two-phase cases only: 0 water, 1 air (boundaries 0)
zone       uint8     (n,)     cases with inout zones only: the zone index (0..15) of a
                              buffer particle (ptype 3), 255 for every other particle
========== ========= ======== =====================================================

Particles are ordered as DualSPHysics orders them: boundaries first (fixed, moving, floating),
then fluid, then the buffer particles of each inout zone (one block per zone,
``meta["inout_blocks"]``).
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from enum import IntEnum
from pathlib import Path
from typing import Any

import numpy as np

from xmlcase.fileio import UNREADABLE_NPZ, atomic_savez, unreadable_reason

FORMAT_NAME = "stepsph.particleset"
FORMAT_VERSION = 1


class ParticleType(IntEnum):
    """Particle type codes stored in ``ptype`` (file vocabulary, never renumbered)."""

    FIXED = 0  #: fixed boundary (dynamic boundary condition)
    FLUID = 1  #: fluid
    MOVING = 2  #: boundary moved by ``<motion>`` (its mkbound is an ``<objreal ref>``)
    BUFFER = 3  #: inlet/outlet buffer particle (its zone in the ``zone`` array)
    FLOATING = 4  #: boundary of a ``<floatings>`` body (the solver refuses floating bodies)


_REQUIRED = {
    "pos": (np.float64, 2),
    "vel": (np.float64, 2),
    "rho": (np.float64, 1),
    "mass": (np.float64, 1),
    "ptype": (np.uint8, 1),
    "mk": (np.uint16, 1),
    "idp": (np.uint32, 1),
}
_OPTIONAL = {"phase": (np.uint8, 1), "zone": (np.uint8, 1)}
#: ``zone`` value of particles outside every inout zone
NO_ZONE = 255


class ParticleSetError(ValueError):
    """A particle set file is missing, of another format, or inconsistent."""


@dataclass
class ParticleSet:
    """Particles of a case at t = 0, as written by ``gencase`` and read by the solver."""

    pos: np.ndarray
    vel: np.ndarray
    rho: np.ndarray
    mass: np.ndarray
    ptype: np.ndarray
    mk: np.ndarray
    idp: np.ndarray
    meta: dict[str, Any] = field(default_factory=dict)
    phase: np.ndarray | None = None
    zone: np.ndarray | None = None

    def __post_init__(self) -> None:
        for key, (dtype, ndim) in {**_REQUIRED, **_OPTIONAL}.items():
            value = getattr(self, key)
            if value is None:
                continue
            value = np.ascontiguousarray(value, dtype=dtype)
            if value.ndim != ndim or (ndim == 2 and value.shape[1] != 3):
                raise ParticleSetError(f"particle set array {key!r} has shape {value.shape}")
            setattr(self, key, value)
        n = len(self.pos)
        for key in [*_REQUIRED, *_OPTIONAL]:
            value = getattr(self, key)
            if value is not None and len(value) != n:
                raise ParticleSetError(
                    f"particle set array {key!r} has {len(value)} rows, expected {n}"
                )

    @property
    def n(self) -> int:
        """Number of particles."""
        return len(self.pos)

    def count(self, ptype: ParticleType) -> int:
        """Number of particles of one type."""
        return int(np.count_nonzero(self.ptype == ptype))


def write_particleset(path: str | os.PathLike, pset: ParticleSet) -> Path:
    """Write ``pset`` atomically to ``path`` (``.npz``)."""
    arrays: dict[str, Any] = {
        "format": np.array(FORMAT_NAME),
        "version": np.array(FORMAT_VERSION, dtype=np.int64),
        "meta": np.array(json.dumps(pset.meta, sort_keys=True)),
    }
    for key in [*_REQUIRED, *_OPTIONAL]:
        value = getattr(pset, key)
        if value is not None:
            arrays[key] = value
    return atomic_savez(path, arrays)


def read_particleset(path: str | os.PathLike) -> ParticleSet:
    """Read a particle set written by :func:`write_particleset`.

    Raises
    ------
    ParticleSetError
        If the file is missing, not a particle set, of a newer version, or incomplete.
    """
    path = Path(path)
    if not path.is_file():
        raise ParticleSetError(f"{path}: particle set file not found")
    try:
        with np.load(path, allow_pickle=False) as data:
            fmt = str(data["format"]) if "format" in data else ""
            if fmt != FORMAT_NAME:
                raise ParticleSetError(f"{path}: not a {FORMAT_NAME} file (format={fmt!r})")
            version = int(data["version"])
            if version > FORMAT_VERSION:
                raise ParticleSetError(
                    f"{path}: particle set version {version} is newer than this reader "
                    f"({FORMAT_VERSION}); upgrade stepsph"
                )
            missing = [k for k in _REQUIRED if k not in data]
            if missing:
                raise ParticleSetError(f"{path}: particle set lacks arrays {missing}")
            fields = {k: data[k] for k in _REQUIRED}
            optional = {k: data[k] for k in _OPTIONAL if k in data}
            meta = json.loads(str(data["meta"]))
            if not isinstance(meta, dict):
                raise ParticleSetError(f"{path}: particle set metadata is not a JSON object")
            try:
                return ParticleSet(meta=meta, **fields, **optional)
            except ParticleSetError as exc:
                raise ParticleSetError(f"{path}: {exc}") from None
    except ParticleSetError:
        raise
    except UNREADABLE_NPZ as exc:
        raise ParticleSetError(f"{path}: unreadable particle set ({unreadable_reason(exc)}); "
                               "run gencase again") from None
