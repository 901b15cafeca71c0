"""The case model and :func:`load_case`: parse and validate a ``*_Def.xml`` or a resolved XML.

A *definition* file (``NAME_Def.xml``) may leave constants ``auto``; gencase resolves them and
writes the resolved file ``NAME.xml`` (see :mod:`xmlcase.writer`), which holds the same
``<casedef>`` (``auto`` kept, as GenCase does, so it can be regenerated at another dp) plus
``<execution><constants>`` with every constant's value and ``<execution><particles>`` (the MK
blocks). Loading a resolved file gives fully resolved ``case.constants``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

from lxml import etree

from xmlcase import constants as _ctes
from xmlcase.commands import Command, FillAir, parse_commands
from xmlcase.constants import Constants
from xmlcase.errors import CaseError, nearest
from xmlcase.inout import InOut, parse_inout, validate_inout
from xmlcase.motion import Motion, parse_motion
from xmlcase.parameters import Parameters, parse_parameters
from xmlcase.phases import (
    Phases,
    parse_liquid_gas_properties,
    parse_phases,
    parse_resolved_phases,
)
from xmlcase.xmlread import REPAIRED_ATTR, Reader, parse_bytes, parse_file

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
class InitialRotation:
    """``<initials><rotateaxis mkbound|mkfluid angle anglesunits>`` with ``<axisp1>`` and
    ``<axisp2>``: GenCase turns the particles of that mk, once drawn, by ``angle`` degrees
    about the axis p1 -> p2 (clockwise seen from p2, as its ``rotate``)."""

    kind: str  # "bound" | "fluid"
    mk: int
    angle: float  # degrees
    p1: Vec3
    p2: Vec3


@dataclass(frozen=True)
class MkBlock:
    """One ``<execution><particles>`` block of a resolved case."""

    kind: str  # "fixed" | "moving" | "floating" | "fluid" (GenCase's order in the file)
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
    initials: tuple[InitialVelocity | InitialRotation, ...]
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
    #: mkbound values a ``<motion><objreal ref>`` moves: particles of type MOVING (2)
    moving_mkbounds: frozenset[int] = frozenset()
    #: mkbound values of ``<floatings><floating mkbound>``: particles of type FLOATING (4)
    floating_mkbounds: frozenset[int] = frozenset()
    #: blocks read and passed unchanged into the resolved XML without a stepsph model
    #: (``motion``, ``floatings``, ``normals``, ``properties``, ``initials/<other>``,
    #: ``inout`` by particles): the solver refuses or runs them, gencase only keeps them
    passthrough: tuple[str, ...] = ()
    #: prescribed motion of boundary objects (None without ``<motion>``; :mod:`xmlcase.motion`)
    motion: Motion | None = None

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
    repaired = root.attrib.pop(REPAIRED_ATTR, None)
    if repaired:
        r.warn(root, f"read as GenCase reads it: {repaired}")
    if root.tag != "case":
        raise r.error(root, "root element is not <case>", expected="<case> as the root element")
    r.check_attrs(root, {"app", "date"})
    for _ in r.children(root, {"casedef", "execution"}):
        pass
    casedef = _required(r, root, "casedef")
    execution = _required(r, root, "execution")

    allowed_casedef = {"constantsdef", "mkconfig", "geometry", "initials", "predefinition",
                       "floatings", "motion", "normals", "properties", "phases"}
    passthrough: list[str] = []
    for c in r.children(casedef, allowed_casedef):
        if c.tag in PASSTHROUGH_BLOCKS:
            # read and written unchanged into the resolved XML; the solver decides what it runs
            passthrough.append(c.tag)
    moving = _motion_mkbounds(r, r.child(casedef, "motion"))
    floating = _floating_mkbounds(r, r.child(casedef, "floatings"))
    both = moving & floating
    if both:
        raise r.error(r.child(casedef, "floatings"),
                      f"mkbound {min(both)} is both moved by <motion> and floating",
                      expected="a floating body that no <motion><objreal ref> moves")
    for pre in [r.child(casedef, "predefinition")]:
        if pre is not None:
            for c in r.children(pre, {"newvar", "newvarcte", "setvar"}):
                r.define_variables(c)

    ctes_def = _ctes.parse_constants(r, r.child(casedef, "constantsdef"))
    ctes = ctes_def
    mkconfig = _parse_mkconfig(r, r.child(casedef, "mkconfig"))
    geo_el = _required(r, casedef, "geometry")
    geometry, commands = _parse_geometry(r, geo_el, dp, ctes_def)
    dim = 2 if geometry.pointmin[1] == geometry.pointmax[1] else 3
    initials = _parse_initials(r, r.child(casedef, "initials"), mkconfig, passthrough)
    motion = parse_motion(r, r.child(casedef, "motion"))

    allowed_exec = {"special", "parameters", "particles", "constants", "phases", "motion"}
    for _ in r.children(execution, allowed_exec):
        pass
    special = r.child(execution, "special")
    params = parse_parameters(r, r.child(execution, "parameters"), execution)
    if _inout_by_particles(r, special):
        passthrough.append("inout")
        r.warn(special, "<inout> zones given as <particles mkfluid> are read and passed on "
               "unchanged (stepsph's gencase builds line and box zones only)")
        inout, zones_el = None, []
    else:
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
    props_el = r.child(casedef, "properties")
    gas = parse_liquid_gas_properties(r, props_el, fluidcount=mkconfig.fluidcount,
                                      flow_type=params.flow_type,
                                      mp_coefficient=params.mp_coefficient)
    if gas is not None:
        if phases is not None:
            raise r.error(props_el, "gas phases given twice (<properties> and <phases>)",
                          expected="one of DualSPHysics' <properties> or stepsph's <phases>")
        phases = gas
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
        moving_mkbounds=frozenset(moving),
        floating_mkbounds=frozenset(floating),
        passthrough=tuple(passthrough),
        motion=motion,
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


def predefined_variables(geometry: Geometry, ctes: Constants) -> dict[str, float]:
    """GenCase's predefined expression variables (its ``List of available variables``):
    ``Dp``, ``Gravity_x/y/z``, ``Rhop0``, ``PosMin_x/y/z``, ``PosMax_x/y/z``, ``Data2D``,
    ``Data2DPosy``, ``H``, ``MassBound``, ``MassFluid``."""
    dp = geometry.dp
    pmin, pmax = geometry.pointmin, geometry.pointmax
    dim = 2 if pmin[1] == pmax[1] else 3
    out = {"Dp": dp, "Rhop0": ctes.rhop0, "Data2D": float(dim == 2),
           "Data2DPosy": pmin[1] if dim == 2 else 0.0}
    for i, a in enumerate("xyz"):
        out[f"Gravity_{a}"] = ctes.gravity[i]
        out[f"PosMin_{a}"] = pmin[i]
        out[f"PosMax_{a}"] = pmax[i]
    resolved = _ctes.resolve(ctes, dp=dp, dim=dim, fluid_zmin=None, fluid_zmax=None)
    out["H"] = float(resolved.h)  # type: ignore[arg-type]
    out["MassBound"] = float(resolved.massbound)  # type: ignore[arg-type]
    out["MassFluid"] = float(resolved.massfluid)  # type: ignore[arg-type]
    return out


def _parse_geometry(
    r: Reader, el: etree._Element, dp_override: float | None, ctes: Constants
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
    r.variables.setdefault("Dp", dp)  # GenCase: pointmin/pointmax may use Dp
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
    for name, value in predefined_variables(geometry, ctes).items():
        if name not in r.variables:  # a user variable of the same name wins
            r.variables[name] = value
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


#: ``<casedef>`` blocks that place no particles: read, kept unchanged in the resolved XML
PASSTHROUGH_BLOCKS = ("motion", "floatings", "normals", "properties")


def parse_mk_list(r: Reader, el: etree._Element, attr: str) -> set[int]:
    """An mk list as GenCase writes it: ``3``, ``1,4`` or ``2-5`` (ranges inclusive)."""
    text = (el.get(attr) or "").strip()
    out: set[int] = set()
    for part in text.replace(" ", "").split(","):
        lo, sep, hi = part.partition("-")
        try:
            a = int(r.parse_float(el, attr, lo))
            b = int(r.parse_float(el, attr, hi)) if sep else a
        except CaseError:
            raise r.error(el, f"{attr}={text!r} is not an mk list", attr=attr,
                          expected="an mk, a list 1,4 or a range 2-5") from None
        if a < 0 or b < a or b - a > 65535:
            raise r.error(el, f"{attr}={text!r} is not an mk list", attr=attr,
                          expected="non-negative mk values, ranges low-high")
        out.update(range(a, b + 1))
    return out


def _mk_refs(r: Reader, elements: list[etree._Element], attr: str, what: str) -> set[int]:
    """The union of the mk lists in ``attr`` of ``elements`` (each must have it)."""
    out: set[int] = set()
    for el in elements:
        if el.get(attr) is None:
            raise r.error(el, f"<{el.tag}> without {attr}", attr=attr,
                          expected=f'{attr}="<mkbound of the {what}>"')
        out |= parse_mk_list(r, el, attr)
    return out


def _motion_mkbounds(r: Reader, el: etree._Element | None) -> set[int]:
    """mkbound values moved by ``<motion>``: the ``ref`` of every active ``<objreal>``.

    Only this is read here; the motion itself is :mod:`xmlcase.motion`'s.
    """
    if el is None:
        return set()
    objs = [o for o in el.iter("objreal")
            if all(r.is_active(a) for a in [o, *o.iterancestors()]
                   if a is not el and isinstance(a.tag, str))]
    return _mk_refs(r, objs, "ref", "moved boundary")


def _floating_mkbounds(r: Reader, el: etree._Element | None) -> set[int]:
    """mkbound values of the floating bodies of ``<floatings>``."""
    if el is None:
        return set()
    return _mk_refs(r, [f for f in r.children(el) if f.tag == "floating"], "mkbound",
                    "floating body")


def _inout_by_particles(r: Reader, special: etree._Element | None) -> bool:
    """True when an inlet zone is given as ``<zone2d/3d><particles mkfluid>`` (GenCase turns
    drawn fluid into the zone's buffer; stepsph passes such an ``<inout>`` on unchanged)."""
    if special is None:
        return False
    inout = r.child(special, "inout")
    if inout is None:
        return False
    for zone in r.children(inout):
        for z in zone:
            if isinstance(z.tag, str) and z.tag in ("zone2d", "zone3d") and r.is_active(z):
                if any(isinstance(c.tag, str) and c.tag == "particles" and r.is_active(c)
                       for c in z):
                    return True
    return False


def _parse_initials(
    r: Reader, el: etree._Element | None, mkconfig: MkConfig, passthrough: list[str]
) -> tuple[InitialVelocity | InitialRotation, ...]:
    if el is None:
        return ()
    out: list[InitialVelocity | InitialRotation] = []
    for c in r.children(el):
        if c.tag == "rotateaxis":
            out.append(_parse_rotateaxis(r, c, mkconfig))
            continue
        if c.tag != "velocity":
            # moverandom, densitydepth, boundnormal_*: kept unchanged in the resolved XML
            passthrough.append(f"initials/{c.tag}")
            r.warn(c, f"<initials><{c.tag}> is passed on unchanged (gencase applies only "
                   "<velocity> and <rotateaxis>)")
            continue
        r.check_attrs(c, {"mkfluid", "x", "y", "z"})
        mk = _value(r, c, "mkfluid", r.get_int(c, "mkfluid", required=True, minimum=0,
                                                maximum=mkconfig.fluidcount - 1))
        out.append(InitialVelocity(mk, r.get_xyz(c, 0.0)))
    return tuple(out)


def _parse_rotateaxis(r: Reader, c: etree._Element, mkconfig: MkConfig) -> InitialRotation:
    r.check_attrs(c, {"mkbound", "mkfluid", "angle", "anglesunits"})
    if (c.get("mkbound") is None) == (c.get("mkfluid") is None):
        raise r.error(c, "<rotateaxis> needs one of mkbound or mkfluid",
                      expected='mkbound="K" or mkfluid="K"')
    kind = "bound" if c.get("mkbound") is not None else "fluid"
    top = mkconfig.boundcount if kind == "bound" else mkconfig.fluidcount
    mk = r.get_int(c, f"mk{kind}", required=True, minimum=0, maximum=top - 1)
    angle = r.get_float(c, "angle", required=True)
    units = (c.get("anglesunits") or "degrees").strip().lower()
    if units not in ("degrees", "radians"):
        raise r.error(c, f"anglesunits={units!r}", attr="anglesunits",
                      expected="degrees or radians", suggestion=nearest(units, ["degrees",
                                                                                "radians"]))
    if units == "radians":
        angle = math.degrees(angle)
    pts = []
    for name in ("axisp1", "axisp2"):
        p = r.child(c, name, required=True)
        assert p is not None
        r.check_attrs(p, {"x", "y", "z"})
        pts.append(r.get_xyz(p))
    for _ in r.children(c, {"axisp1", "axisp2"}):
        pass
    if pts[0] == pts[1]:
        raise r.error(c, "<rotateaxis> axis points coincide", expected="two distinct points")
    return InitialRotation(kind, mk, angle, pts[0], pts[1])  # type: ignore[arg-type]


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
    for c in r.children(el, {"fixed", "fluid", "moving", "floating", "_summary"}):
        rel = "mkfluid" if c.tag == "fluid" else "mkbound"
        r.check_attrs(c, {rel, "mk", "begin", "count", "property"}
                      | ({"inoutzone"} if c.tag == "fluid" else set())
                      | ({"refmotion"} if c.tag == "moving" else set()))
        out.append(MkBlock(
            kind=c.tag,
            mk=r.get_int(c, "mk", required=True, minimum=0),  # type: ignore[arg-type]
            mkrel=r.get_int(c, rel, required=True, minimum=0),  # type: ignore[arg-type]
            begin=r.get_int(c, "begin", required=True, minimum=0),  # type: ignore[arg-type]
            count=r.get_int(c, "count", required=True, minimum=0),  # type: ignore[arg-type]
            zone=r.get_int(c, "inoutzone", minimum=0, maximum=15),
        ))
    return tuple(out)
