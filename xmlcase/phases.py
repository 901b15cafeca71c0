"""Air-water two-phase cases: ``<casedef><phases>`` typed into :class:`Phases` (stepsph extension).

DualSPHysics' air-water build (DualSPHysics4.0-LiquidGas, Mokos et al. 2015) ships no XML
example in the sources available here (``shared/reference/dualsphysics.md`` §3), so stepsph
defines this vocabulary::

    <casedef>
      <phases>
        <phase mkfluid="0" type="water" />     <!-- optional: water uses <constantsdef> -->
        <phase mkfluid="1" type="air" rhop0="1.18" gamma="1.4" speedsound="auto" />
      </phases>
    </casedef>
    <execution><parameters>
      <parameter key="TwoPhaseChi" value="..." />   <!-- background pressure chi [Pa] -->
      <parameter key="TwoPhaseBeta" value="..." />  <!-- cohesion coefficient beta [Pa m^6/kg^2] -->
    </parameters></execution>

A fluid mk not listed is water. Air defaults: rhop0 1.18 kg/m^3, gamma 1.4 (Mokos et al. 2015),
speedsound ``auto`` = the speed that gives the air the water's Tait coefficient, ``c0_air =
sqrt(gamma_air B_water / rhop0_air)`` (equal B in both phases, Colagrossi & Landrini 2003, as
recalled: the paper's text was not available here; about 13 times the water's c0): with the water's
c0 instead, B_air is 0.6 % of B_water and the air next to the water surface is crushed by the
surface row's pressure (rho g dp/2) in a few steps (measured: 30 % compression, air particles
excluded for density). Give a value to override (the time step follows the fastest c0). Resolved
per phase (gencase, written to ``<execution><phases>`` of the resolved XML and read back by
:func:`xmlcase.load_case`):

* ``b = c0^2 rho0 / gamma`` (Tait, Monaghan 1994), the phase's EOS
  ``p = b ((rho/rho0)^gamma - 1) + chi - beta rho^2`` (air; Colagrossi & Landrini 2003, Mokos et
  al. 2015; method.md §1) and ``p = b ((rho/rho0)^gamma - 1) + chi`` (water);
* ``mass = rho0 dp^dim`` (the particles sit on the same lattice, so per-phase mass carries the
  density ratio).

gencase writes the particle-set array ``phase`` (0 water and boundaries, 1 air) only for a case
with an air phase, each air particle with the air mass, and with ``rhopgradient`` 2 or 3 every
fluid node at the hydrostatic pressure of the fluid above it in its column,
``p = g dp sum rho0_j`` (water and air with their own rho0), turned into density by the node's
phase EOS, ``rho = rho0 (1 + p / b)^(1/gamma)``: air under air only is hydrostatic under its own
EOS, water carries the air above it, a bubble the water above it. Air regions are drawn with
any drawing command under ``setmkfluid`` of an air mk, or with ``<fillair mk="..."/>`` (every
still-void node of the drawing box, or of its ``<point>``/``<size>`` box).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from enum import IntEnum

from lxml import etree

from xmlcase.errors import nearest
from xmlcase.xmlread import Reader

AIR_RHOP0 = 1.18
AIR_GAMMA = 1.4


class PhaseKind(IntEnum):
    """Phase codes (the values of the particle set's ``phase`` array)."""

    WATER = 0
    AIR = 1


@dataclass(frozen=True)
class Phase:
    """One declared phase (``b``, ``mass`` and an auto speedsound: :meth:`Phases.resolve`)."""

    mkfluid: int
    kind: PhaseKind
    rhop0: float
    gamma: float
    speedsound: float | None = None
    speedsound_auto: bool = True
    b: float | None = None
    mass: float | None = None

    @property
    def mk(self) -> int:
        """Global MK (fluid: mkfluid + 1)."""
        return self.mkfluid + 1


@dataclass(frozen=True)
class Phases:
    """The air phases of a two-phase case plus the model coefficients chi and beta."""

    phases: tuple[Phase, ...]
    chi: float = 0.0
    beta: float = 0.0
    #: DualSPHysics' ``MPCoefficient`` (liquid-gas ``<properties>``); with it :meth:`resolve`
    #: sets ``beta = 1.5 MPCoefficient h g rho0_water / rho0_gas`` (g = 9.81)
    mp_coefficient: float = 0.0

    @property
    def air(self) -> tuple[Phase, ...]:
        """The air phases."""
        return tuple(p for p in self.phases if p.kind == PhaseKind.AIR)

    @property
    def air_mkfluids(self) -> frozenset[int]:
        """mkfluid values of the air phases."""
        return frozenset(p.mkfluid for p in self.air)

    def of_mkfluid(self, mkfluid: int) -> Phase | None:
        """The declared phase of ``mkfluid`` (None: undeclared, i.e. water)."""
        for p in self.phases:
            if p.mkfluid == mkfluid:
                return p
        return None

    def resolve(self, *, dp: float, dim: int, water_c0: float,
                water_b: float | None = None, h: float | None = None,
                water_rhop0: float = 1000.0) -> Phases:
        """Fill speedsound, ``b = c0^2 rho0 / gamma`` and ``mass = rho0 dp^dim``.

        An auto speedsound is ``sqrt(gamma B_water / rho0)`` (equal B, Colagrossi & Landrini
        2003) when ``water_b`` is given, else ``water_c0``. With an ``mp_coefficient``,
        ``beta`` follows from it and ``h`` (DualSPHysics' liquid-gas cohesion).
        """
        out = []
        for p in self.phases:
            if not p.speedsound_auto:
                c0 = p.speedsound
            elif water_b is not None:
                c0 = math.sqrt(p.gamma * water_b / p.rhop0)
            else:
                c0 = water_c0
            assert c0 is not None
            out.append(replace(p, speedsound=float(c0), b=float(c0 * c0 * p.rhop0 / p.gamma),
                               mass=float(p.rhop0 * dp**dim)))
        beta = self.beta
        if self.mp_coefficient > 0.0 and h is not None:
            beta = 1.5 * self.mp_coefficient * h * 9.81 * water_rhop0 / out[0].rhop0
        return replace(self, phases=tuple(out), beta=beta)


_TYPES = ("water", "air")


def parse_phases(r: Reader, el: etree._Element | None, *, fluidcount: int, chi: float,
                 beta: float) -> Phases | None:
    """Parse ``<casedef><phases>`` (None when absent or without an air phase)."""
    if el is None:
        return None
    r.check_attrs(el, set())
    out: list[Phase] = []
    for c in r.children(el, {"phase"}):
        r.check_attrs(c, {"mkfluid", "type", "rhop0", "gamma", "speedsound"})
        mk = r.get_int(c, "mkfluid", required=True, minimum=0, maximum=fluidcount - 1)
        assert mk is not None
        kind = (c.get("type") or "").strip().lower()
        if kind not in _TYPES:
            raise r.error(c, f"phase type={c.get('type')!r} is not known",
                          expected="water or air", suggestion=nearest(kind, _TYPES))
        if any(p.mkfluid == mk for p in out):
            raise r.error(c, f"mkfluid={mk} is given two phases", expected="one <phase> per mk")
        if kind == "water":
            extra = [a for a in ("rhop0", "gamma", "speedsound") if c.get(a) is not None]
            if extra:
                raise r.error(c, f"a water phase takes {extra[0]} from <constantsdef>",
                              expected='<phase mkfluid="..." type="water"/> without properties')
            continue  # water is the default phase of every mk
        rho = r.get_float(c, "rhop0", AIR_RHOP0, positive=True)
        gamma = r.get_float(c, "gamma", AIR_GAMMA, positive=True)
        text = (c.get("speedsound") or "auto").strip().lower()
        auto = text == "auto"
        c0 = None if auto else r.get_float(c, "speedsound", positive=True)
        assert rho is not None and gamma is not None
        out.append(Phase(mkfluid=mk, kind=PhaseKind.AIR, rhop0=rho, gamma=gamma, speedsound=c0,
                         speedsound_auto=auto))
    if not out:
        r.warn(el, "<phases> declares no air phase: the case is single-phase")
        return None
    return Phases(phases=tuple(out), chi=chi, beta=beta)


def parse_resolved_phases(r: Reader, el: etree._Element, phases: Phases | None) -> Phases | None:
    """Read ``<execution><phases>`` (gencase output) values into ``phases``."""
    if phases is None:
        raise r.error(el, "resolved <phases> without <casedef><phases>",
                      expected="the <casedef><phases> block gencase resolved")
    r.check_attrs(el, {"chi", "beta"})
    vals = {}
    for c in r.children(el, {"phase"}):
        r.check_attrs(c, {"mkfluid", "mk", "type", "rhop0", "gamma", "speedsound", "b",
                          "massfluid"})
        mk = r.get_int(c, "mkfluid", required=True, minimum=0)
        vals[mk] = (r.get_float(c, "speedsound", required=True, positive=True),
                    r.get_float(c, "b", required=True, positive=True),
                    r.get_float(c, "massfluid", required=True, positive=True))
    out = []
    for p in phases.phases:
        if p.mkfluid not in vals:
            raise r.error(el, f"resolved <phases> lacks mkfluid={p.mkfluid}",
                          expected="one <phase> per air phase")
        c0, b, m = vals[p.mkfluid]
        out.append(replace(p, speedsound=c0, b=b, mass=m))
    # chi and beta as resolved (beta may come from DualSPHysics' MPCoefficient and h)
    chi = r.get_float(el, "chi", phases.chi, nonnegative=True)
    beta = r.get_float(el, "beta", phases.beta, nonnegative=True)
    return replace(phases, phases=tuple(out), chi=chi, beta=beta)


def phases_element(phases: Phases) -> etree._Element:
    """``<execution><phases>`` with every resolved value (written by gencase)."""
    el = etree.Element("phases", chi=repr(float(phases.chi)), beta=repr(float(phases.beta)),
                       comment="resolved by gencase (stepsph two-phase extension)")
    for p in phases.phases:
        el.append(etree.Element(
            "phase", mkfluid=str(p.mkfluid), mk=str(p.mk), type=p.kind.name.lower(),
            rhop0=repr(float(p.rhop0)), gamma=repr(float(p.gamma)),
            speedsound=repr(float(p.speedsound or 0.0)), b=repr(float(p.b or 0.0)),
            massfluid=repr(float(p.mass or 0.0))))
    return el


#: ``<property>`` values of DualSPHysics' liquid-gas build, as attributes or as
#: ``<name value="..."/>`` children
_PROPERTY_KEYS = ("rhop0", "gamma", "cs0", "visco", "phasetype")


def _property_values(r: Reader, prop: etree._Element) -> dict[str, float]:
    """The liquid-gas values of one ``<property>`` (attribute or ``<key value=""/>`` child).

    Other attributes and children (Chrono materials: Young_Modulus, ...) are not this model's
    and are left to the blocks that use them.
    """
    vals: dict[str, float] = {}
    for key in _PROPERTY_KEYS:
        if prop.get(key) is not None:
            vals[key] = r.get_float(prop, key, required=True)
    for c in prop:
        if isinstance(c.tag, str) and c.tag in _PROPERTY_KEYS and r.is_active(c):
            vals[c.tag] = r.get_float(c, "value", required=True)
    return vals


def parse_liquid_gas_properties(r: Reader, el: etree._Element | None, *, fluidcount: int,
                                flow_type: int, mp_coefficient: float) -> Phases | None:
    """DualSPHysics' liquid-gas ``<casedef><properties>`` as :class:`Phases` (or None).

    The vocabulary of DualSPHysics 4.0 LiquidGas (``shared/reference/dualsphysics.md`` s. 6)::

        <properties>
          <links><link mkfluid="1" property="air"/></links>
          <property name="air" rhop0="1.18" gamma="1.4" cs0="343.28" visco="0.05"
                    phasetype="1"/>          <!-- or <rhop0 value="1.18"/> children -->
        </properties>

    with ``FlowType`` 2 and ``MPCoefficient`` in ``<parameters>``. A linked property of
    ``phasetype`` 1 (gas) makes its fluid mk an air phase with that ``rhop0``, ``gamma`` and
    ``cs0`` (the phase's own speed of sound); ``phasetype`` 0 (liquid) is the water of
    ``<constantsdef>``. DualSPHysics' gas cohesion ``p -= a rho^2`` with
    ``a = 1.5 MPCoefficient h g rho0_water / rho0_gas`` (g = 9.81) is this model's
    ``beta`` (``TwoPhaseBeta``, set by :meth:`Phases.resolve` once h is known); its extra
    gas-gas pair cohesion force and per-phase ``visco`` are not modelled (a warning says so).
    ``properties`` blocks without a gas phase (e.g. Chrono materials) give None.
    """
    if el is None:
        return None
    props: dict[str, tuple[etree._Element, dict[str, float]]] = {}
    links: list[tuple[etree._Element, int, str]] = []
    # Only links and properties are read; other children (Chrono's <propertyfile>, ...)
    # belong to blocks this model does not run, and pass through unchanged.
    for c in el:
        if not isinstance(c.tag, str) or not r.is_active(c):
            continue
        if c.tag == "property":
            name = (c.get("name") or "").strip()
            props[name] = (c, _property_values(r, c))
        elif c.tag == "links":
            for link in c:
                if not isinstance(link.tag, str) or link.tag != "link":
                    continue
                if link.get("mkfluid") is None:
                    continue  # mkbound links name materials of boundaries (Chrono, floatings)
                links.append((link, r.get_int(link, "mkfluid", required=True, minimum=0,
                                              maximum=fluidcount - 1),
                              (link.get("property") or "").strip()))
    out: list[Phase] = []
    for link, mk, name in links:
        if name not in props:
            raise r.error(link, f"link to property {name!r}, which is not defined",
                          expected="a <property name=...> of the same <properties>",
                          suggestion=nearest(name, list(props)))
        prop, vals = props[name]
        phasetype = int(vals.get("phasetype", 0))
        if phasetype not in (0, 1):
            raise r.error(prop, f"phasetype={phasetype} is not known",
                          expected="0 (liquid) or 1 (gas)")
        if phasetype == 0:
            continue
        for key in ("rhop0", "gamma", "cs0"):
            if key not in vals:
                raise r.error(prop, f"gas property {name!r} lacks {key}",
                              expected=f"{key}=... (DualSPHysics liquid-gas)")
        out.append(Phase(mkfluid=mk, kind=PhaseKind.AIR, rhop0=vals["rhop0"],
                         gamma=vals["gamma"], speedsound=vals["cs0"], speedsound_auto=False))
        if "visco" in vals:
            r.warn(prop, f"property {name!r}: per-phase visco={vals['visco']:g} is not "
                   "modelled; the global Visco applies to every pair")
    if not out:
        if flow_type == 2:
            r.warn(el, "FlowType 2 (multiphase) without a gas property linked to a mkfluid: "
                   "the case is single-phase")
        return None
    if flow_type != 2:
        r.warn(el, f"gas properties given with FlowType {flow_type}: DualSPHysics needs "
               "FlowType 2; run as two-phase")
    if mp_coefficient > 0.0:
        r.warn(el, f"MPCoefficient {mp_coefficient:g}: the gas cohesion enters the EOS as beta "
               "(DualSPHysics' extra gas-gas pair force is not modelled)")
    return Phases(phases=tuple(out), mp_coefficient=float(mp_coefficient))
