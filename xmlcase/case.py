"""The case model and :func:`load_case`: parse and validate a ``*_Def.xml`` or a resolved XML.

A *definition* file (``NAME_Def.xml``) may leave constants ``auto``; gencase resolves them and
writes the resolved file ``NAME.xml`` (see :mod:`xmlcase.writer`), which holds the same
``<casedef>`` (``auto`` kept, as GenCase does, so it can be regenerated at another dp) plus
``<execution><constants>`` with every constant's value and ``<execution><particles>`` (the MK
blocks). Loading a resolved file gives fully resolved ``case.constants``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

from lxml import etree

from xmlcase import constants as _ctes
from xmlcase.commands import Command, FillAir, parse_commands
from xmlcase.constants import Constants
from xmlcase.errors import CaseError
from xmlcase.inout import InOut, parse_inout, validate_inout
from xmlcase.parameters import Parameters, parse_parameters
from xmlcase.phases import Phases, parse_phases, parse_resolved_phases
from xmlcase.xmlread import Reader, parse_bytes, parse_file

Vec3 = tuple[float, float, float]

#: Largest lattice gencase will allocate (nodes of the pointmin..pointmax box).
MAX_NODES = 400_000_000


@dataclass(frozen=True)
class Geometry:
    """``<geometry><definition>``: spacing and drawing box."""

    dp: float
    pointmin: Vec3
    pointmax: Vec3
    pointref: Vec3 | None = None

    @property
    def origin(self) -> Vec3:
        """Lattice origin: ``pointref`` if given, else ``pointmin``."""
        return self.pointref if self.pointref is not None else self.pointmin


@dataclass(frozen=True)
class MkConfig:
    """``<mkconfig boundcount fluidcount>``: the MK numbering space."""

    boundcount: int = 240
    fluidcount: int = 9

    def global_mk(self, kind: str, mk: int) -> int:
        """DualSPHysics global MK: fluid ``mk + 1``, bound ``mk + fluidcount + 1``."""
        return mk + 1 if kind == "fluid" else mk + self.fluidcount + 1


@dataclass(frozen=True)
class InitialVelocity:
    """``<initials><velocity mkfluid x y z/>``: uniform initial velocity of one mkfluid."""

    mkfluid: int
    velocity: Vec3


@dataclass(frozen=True)
class MkBlock:
    """One ``<execution><particles>`` block of a resolved case."""

    kind: str  # "fixed" | "fluid"
    mk: int  # global MK
    mkrel: int  # mkbound / mkfluid
    begin: int
    count: int
    #: inout zone index for a block of buffer particles (``inoutzone`` in the XML), else None
    zone: int | None = None


@dataclass(frozen=True)
class Case:
    """A parsed, validated case."""

    name: str
    source: Path
    dim: int
    data2d_posy: float | None
    geometry: Geometry
    constants: Constants
    mkconfig: MkConfig
    commands: tuple[Command, ...]
    initials: tuple[InitialVelocity, ...]
    parameters: Parameters
    special: etree._Element | None = field(default=None, compare=False, repr=False)
    particles: tuple[MkBlock, ...] = ()
    variables: Mapping[str, float] = field(default_factory=dict, compare=False)
    warnings: tuple[str, ...] = ()
    root: etree._Element | None = field(default=None, compare=False, repr=False)
    #: constants as written in ``<constantsdef>`` (``auto`` kept): what gencase resolves from
    constants_def: Constants | None = field(default=None, compare=False, repr=False)
    #: inlet/outlet zones of ``<special><inout>`` (None when absent; :mod:`xmlcase.inout`)
    inout: InOut | None = None
    #: air phases of a two-phase case (None when single-phase; :mod:`xmlcase.phases`)
    phases: Phases | None = None

    @property
    def resolved(self) -> bool:
        """True when every constant has a value (a gencase output file)."""
        return self.constants.is_resolved

    @property
    def special_xml(self) -> str | None:
        """``<execution><special>`` as an XML string (None when absent)."""
        if self.special is None:
            return None
        return etree.tostring(self.special, encoding="unicode")


def case_name(path: str | Path) -> str:
    """NAME of a case file: its stem without a trailing ``_Def``."""
    stem = Path(path).name
    if stem.lower().endswith(".xml"):
        stem = stem[:-4]
    return stem[:-4] if stem.endswith("_Def") else stem


def load_case(
    path: str | Path,
    *,
    dp: float | None = None,
    variables: Mapping[str, float] | None = None,
    text: bytes | None = None,
) -> Case:
    """Parse and validate a case file.

    Parameters
    ----------
    path
        ``NAME_Def.xml`` or a resolved ``NAME.xml``.
    dp
        Override of ``<definition dp>`` (gencase ``-dp:``).
    variables
        User variables overriding ``<newvar>`` values (gencase ``-evars:``).
    text
        File contents (when already in memory); ``path`` is then only used in messages.

    Raises
    ------
    CaseError
        On any problem, naming the file, line, element and what was expected.
    """
    path = Path(path)
    root = parse_file(path) if text is None else parse_bytes(text, path)
    ext = dict(variables or {})
    r = Reader(path, variables=dict(ext), external=frozenset(ext))
    if root.tag != "case":
        raise r.error(root, "root element is not <case>", expected="<case> as the root element")
    r.check_attrs(root, {"app", "date"})
    for _ in r.children(root, {"casedef", "execution"}):
        pass
    casedef = _required(r, root, "casedef")
    execution = _required(r, root, "execution")

    allowed_casedef = {"constantsdef", "mkconfig", "geometry", "initials", "predefinition",
                       "floatings", "motion", "normals", "properties", "phases"}
    for c in r.children(casedef, allowed_casedef):
        if c.tag in ("floatings", "motion", "normals", "properties"):
            raise r.error(c, f"<{c.tag}> is not supported by stepsph",
                          expected="fixed boundaries and fluid only (remove the block)")
    for pre in [r.child(casedef, "predefinition")]:
        if pre is not None:
            for c in r.children(pre, {"newvar", "newvarcte", "setvar"}):
                r.define_variables(c)

    ctes_def = _ctes.parse_constants(r, r.child(casedef, "constantsdef"))
    ctes = ctes_def
    mkconfig = _parse_mkconfig(r, r.child(casedef, "mkconfig"))
    geo_el = _required(r, casedef, "geometry")
    geometry, commands = _parse_geometry(r, geo_el, dp)
    dim = 2 if geometry.pointmin[1] == geometry.pointmax[1] else 3
    initials = _parse_initials(r, r.child(casedef, "initials"), mkconfig)

    allowed_exec = {"special", "parameters", "particles", "constants", "phases"}
    for _ in r.children(execution, allowed_exec):
        pass
    special = r.child(execution, "special")
    params = parse_parameters(r, r.child(execution, "parameters"), execution)
    inout, zones_el = parse_inout(r, special, dim=dim, posy=geometry.pointmin[1],
                                  fluidcount=mkconfig.fluidcount)
    if inout is not None:
        sd = params.simulation_domain
        validate_inout(r, inout, zones_el, dp=geometry.dp, dim=dim, pointmin=geometry.pointmin,
                       pointmax=geometry.pointmax,
                       domain_abs=([d.absolute for d in sd.posmin],
                                   [d.absolute for d in sd.posmax]))

    phases = parse_phases(r, r.child(casedef, "phases"), fluidcount=mkconfig.fluidcount,
                          chi=params.two_phase_chi, beta=params.two_phase_beta)
    res_ph = r.child(execution, "phases")
    if res_ph is not None:
        phases = parse_resolved_phases(r, res_ph, phases)
    _check_phase_use(r, phases, inout, commands)

    particles: tuple[MkBlock, ...] = ()
    resolved_el = r.child(execution, "constants")
    if resolved_el is not None:
        ctes = _parse_resolved_constants(r, resolved_el, ctes)
    parts_el = r.child(execution, "particles")
    if parts_el is not None:
        particles = _parse_particles(r, parts_el)
    return Case(
        name=case_name(path),
        source=path,
        dim=dim,
        data2d_posy=geometry.pointmin[1] if dim == 2 else None,
        geometry=geometry,
        constants=ctes,
        mkconfig=mkconfig,
        commands=tuple(commands),
        initials=initials,
        parameters=params,
        special=special,
        particles=particles,
        variables=dict(r.variables),
        warnings=tuple(r.warnings),
        root=root,
        constants_def=ctes_def,
        inout=inout,
        phases=phases,
    )


def _check_phase_use(r: Reader, phases: Phases | None, inout: InOut | None,
                     commands: list[Command]) -> None:
    """``fillair`` needs an air mk; inout buffers are water."""
    air = phases.air_mkfluids if phases is not None else frozenset()
    for c in commands:
        if isinstance(c, FillAir) and c.mk not in air:
            raise CaseError(f"<fillair mk={c.mk}>: mkfluid {c.mk} is not an air phase",
                            file=r.file, line=c.line, element="fillair",
                            expected='<casedef><phases><phase mkfluid="' + str(c.mk)
                            + '" type="air"/></phases>')


def with_constants(case: Case, constants: Constants) -> Case:
    """A copy of ``case`` with other constants."""
    return dataclasses.replace(case, constants=constants)


def resolve_constants(case: Case, pset_info: Any) -> Case:
    """Resolve every ``auto`` constant of ``case`` from the generated particles.

    ``pset_info`` is a :class:`xmlcase.particleset.ParticleSet` or a mapping with
    ``fluid_zmin`` and ``fluid_zmax`` (``None`` when there is no fluid).
    """
    if isinstance(pset_info, Mapping):
        zmin, zmax = pset_info.get("fluid_zmin"), pset_info.get("fluid_zmax")
    else:
        import numpy as np

        from xmlcase.particleset import ParticleType

        fz = pset_info.pos[pset_info.ptype == ParticleType.FLUID, 2]
        zmin, zmax = (float(np.min(fz)), float(np.max(fz))) if len(fz) else (None, None)
    # resolve from <constantsdef>: values of an earlier resolution (<execution><constants>)
    # would be stale after a -dp: change
    base = case.constants_def if case.constants_def is not None else case.constants
    ctes = _ctes.resolve(base, dp=case.geometry.dp, dim=case.dim,
                         fluid_zmin=zmin, fluid_zmax=zmax)
    return with_constants(case, ctes)


# --------------------------------------------------------------------------------------------


def _required(r: Reader, parent: etree._Element, tag: str) -> etree._Element:
    """The single child ``tag`` of ``parent``; a CaseError naming both if it is missing."""
    el = r.child(parent, tag, required=True)
    if el is None:  # child(required=True) raises first; kept for python -O and type checkers
        raise r.error(parent, f"missing required element <{tag}>", expected=f"<{tag}>")
    return el


_T = TypeVar("_T")


def _value(r: Reader, el: etree._Element, attr: str, value: _T | None) -> _T:
    """A required attribute's parsed value; a CaseError naming it if there is none."""
    if value is None:
        raise r.error(el, f"missing attribute {attr!r}", expected=f'{attr}="..."')
    return value


def _parse_mkconfig(r: Reader, el: etree._Element | None) -> MkConfig:
    if el is None:
        return MkConfig()
    r.check_attrs(el, {"boundcount", "fluidcount"})
    for c in r.children(el, {"mkorientfluid", "mkorientbound"}):
        r.warn(c, f"<{c.tag}> is ignored by stepsph")
    bc = _value(r, el, "boundcount", r.get_int(el, "boundcount", 240, minimum=0, maximum=65000))
    fc = _value(r, el, "fluidcount", r.get_int(el, "fluidcount", 9, minimum=0, maximum=65000))
    if bc + fc + 1 > 65535:
        raise r.error(el, "boundcount + fluidcount exceeds the 16-bit MK space",
                      expected="boundcount + fluidcount < 65535")
    return MkConfig(bc, fc)


def _parse_geometry(
    r: Reader, el: etree._Element, dp_override: float | None
) -> tuple[Geometry, list[Command]]:
    r.check_attrs(el, set())
    for _ in r.children(el, {"definition", "commands", "predefinition"}):
        pass
    pre = r.child(el, "predefinition")
    if pre is not None:
        for c in r.children(pre, {"newvar", "newvarcte", "setvar"}):
            r.define_variables(c)
    d = _required(r, el, "definition")
    r.check_attrs(d, {"dp", "units"})
    dp = _value(r, d, "dp", r.get_float(d, "dp", required=True, positive=True))
    if dp_override is not None:
        if not dp_override > 0:
            raise CaseError(f"-dp:{dp_override} must be > 0", file=r.file, element="definition",
                            expected="a positive spacing")
        dp = float(dp_override)
    pts: dict[str, Vec3] = {}
    for c in r.children(d, {"pointref", "pointmin", "pointmax"}):
        r.check_attrs(c, {"x", "y", "z"})
        if c.tag in pts:
            raise r.error(c, f"<{c.tag}> given more than once")
        pts[c.tag] = r.get_xyz(c)
    for need in ("pointmin", "pointmax"):
        if need not in pts:
            raise r.error(d, f"missing required element <{need}>", expected=f"<{need} x y z/>")
    pmin, pmax = pts["pointmin"], pts["pointmax"]
    for i, a in enumerate("xyz"):
        if pmax[i] < pmin[i] or (a != "y" and pmax[i] == pmin[i]):
            raise r.error(d, f"empty domain: pointmax.{a}={pmax[i]} is not above "
                          f"pointmin.{a}={pmin[i]}",
                          expected="pointmax > pointmin in x and z (y equal for a 2-D case)")
    ext = [int((pmax[i] - pmin[i]) / dp) + 1 for i in range(3)]
    nodes = ext[0] * ext[1] * ext[2]
    if nodes > MAX_NODES:
        raise r.error(d, f"the drawing box holds {nodes:,} lattice nodes at dp={dp:g}",
                      expected=f"at most {MAX_NODES:,} (shrink pointmin/pointmax or raise dp)")
    geometry = Geometry(dp=dp, pointmin=pmin, pointmax=pmax, pointref=pts.get("pointref"))
    cmds_el = _required(r, el, "commands")
    lists: dict[str, etree._Element] = {}
    for c in r.children(cmds_el, {"mainlist", "list"}):
        if c.tag == "list":
            name = c.get("name")
            if not name:
                raise r.error(c, "<list> without a name", attr="name", expected='name="..."')
            lists[name] = c
    main = _required(r, cmds_el, "mainlist")
    return geometry, parse_commands(r, main, lists)


def _parse_initials(
    r: Reader, el: etree._Element | None, mkconfig: MkConfig
) -> tuple[InitialVelocity, ...]:
    if el is None:
        return ()
    out = []
    for c in r.children(el, {"velocity"}):
        r.check_attrs(c, {"mkfluid", "x", "y", "z"})
        mk = _value(r, c, "mkfluid", r.get_int(c, "mkfluid", required=True, minimum=0,
                                                maximum=mkconfig.fluidcount - 1))
        out.append(InitialVelocity(mk, r.get_xyz(c, 0.0)))
    return tuple(out)


_RESOLVED_KEYS = {"data2d", "data2dposy", "lattice", "gravity", "cflnumber", "gamma", "rhop0",
                  "dp", "h", "b", "massbound", "massfluid", "hswl", "speedsystem", "coefsound",
                  "speedsound", "coefh", "hdp", "rhopgradient", "eps"}
_CASEDEF_ONLY = ("data2d", "data2dposy", "dp", "lattice", "gravity", "rhopgradient", "eps")


def _parse_resolved_constants(r: Reader, el: etree._Element, ctes: Constants) -> Constants:
    vals: dict[str, Any] = {}
    for c in r.children(el, _RESOLVED_KEYS):
        if c.tag in _CASEDEF_ONLY:
            continue  # these come from <casedef>
        r.check_attrs(c, {"value", "units"})
        vals[c.tag] = r.get_float(c, "value", required=True, nonnegative=True)
    out = dataclasses.replace(ctes, **vals)
    if out.speedsound is None and out.b is not None:
        # a DualSPHysics GenCase output lists b but not c0: c0 = sqrt(gamma B / rho0)
        # (JSph::ConfigConstants1, dualsphysics.md §3)
        out = dataclasses.replace(out, speedsound=(out.gamma * out.b / out.rhop0) ** 0.5)
    return out


def _parse_particles(r: Reader, el: etree._Element) -> tuple[MkBlock, ...]:
    out = []
    for c in r.children(el, {"fixed", "fluid", "moving", "floating"}):
        if c.tag not in ("fixed", "fluid"):
            raise r.error(c, f"<{c.tag}> particles are not supported by stepsph")
        rel = "mkfluid" if c.tag == "fluid" else "mkbound"
        r.check_attrs(c, {rel, "mk", "begin", "count", "property"}
                      | ({"inoutzone"} if c.tag == "fluid" else set()))
        out.append(MkBlock(
            kind=c.tag,
            mk=r.get_int(c, "mk", required=True, minimum=0),  # type: ignore[arg-type]
            mkrel=r.get_int(c, rel, required=True, minimum=0),  # type: ignore[arg-type]
            begin=r.get_int(c, "begin", required=True, minimum=0),  # type: ignore[arg-type]
            count=r.get_int(c, "count", required=True, minimum=0),  # type: ignore[arg-type]
            zone=r.get_int(c, "inoutzone", minimum=0, maximum=15),
        ))
    return tuple(out)
