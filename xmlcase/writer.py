"""Write the resolved case XML (GenCase's ``NAME.xml``).

The input tree is copied (``<constantsdef>`` unchanged, ``auto`` kept, as GenCase does), the
overrides given on the command line (``-dp:``, ``-evars:``) are written into the file, and
``<execution>`` gains ``<constants>`` (every constant with its resolved value: h, b, masses, hswl,
speedsystem, speedsound, ...) and ``<particles>`` (the MK blocks), as GenCase does.
:func:`xmlcase.load_case` reads the result back to the same model.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping, Sequence
from pathlib import Path

from lxml import etree

from xmlcase.case import Case, MkBlock
from xmlcase.fileio import atomic_write_bytes
from xmlcase.phases import phases_element


def _fmt(v: float) -> str:
    return repr(float(v))


def resolved_tree(
    case: Case, blocks: Sequence[MkBlock], *, overrides: Mapping[str, float] | None = None
) -> etree._Element:
    """The resolved XML tree of ``case`` with MK ``blocks``."""
    if case.root is None:
        raise ValueError("case has no source XML tree")
    root = copy.deepcopy(case.root)
    ctes = case.constants
    casedef = root.find("casedef")
    # overrides: -dp and -evars values become part of the resolved file
    definition = casedef.find("geometry/definition")
    definition.set("dp", _fmt(case.geometry.dp))
    for name, value in (overrides or {}).items():
        for el in root.iter("newvar", "newvarcte", "setvar"):
            if name in el.attrib:
                el.set(name, _fmt(value))
    execution = root.find("execution")
    for tag in ("constants", "particles"):
        old = execution.find(tag)
        if old is not None:
            execution.remove(old)
    const = etree.Element("constants")
    const.append(etree.Element("data2d", value="true" if case.dim == 2 else "false"))
    const.append(etree.Element("data2dposy", value=_fmt(case.data2d_posy or 0.0)))
    const.append(etree.Element("lattice", bound=str(ctes.lattice_bound),
                               fluid=str(ctes.lattice_fluid)))
    gx, gy, gz = ctes.gravity
    const.append(etree.Element("gravity", x=_fmt(gx), y=_fmt(gy), z=_fmt(gz),
                               units_comment="m/s^2"))
    for tag, value, unit in (
        ("cflnumber", ctes.cflnumber, None),
        ("gamma", ctes.gamma, None),
        ("rhop0", ctes.rhop0, "kg/m^3"),
        ("dp", case.geometry.dp, "metres (m)"),
        ("h", ctes.h, "metres (m)"),
        ("b", ctes.b, "Pascal (Pa)"),
        ("massbound", ctes.massbound, "kg"),
        ("massfluid", ctes.massfluid, "kg"),
        ("hswl", ctes.hswl, "metres (m)"),
        ("speedsystem", ctes.speedsystem, "m/s"),
        ("coefsound", ctes.coefsound, None),
        ("speedsound", ctes.speedsound, "m/s"),
    ):
        el = etree.Element(tag, value=_fmt(value))
        if unit:
            el.set("units_comment", unit)
        const.append(el)
    nb = sum(b.count for b in blocks if b.kind != "fluid")
    nbf = sum(b.count for b in blocks if b.kind == "fixed")
    np_ = sum(b.count for b in blocks)
    parts = etree.Element(
        "particles", np=str(np_), nb=str(nb), nbf=str(nbf),
        mkboundfirst=str(case.mkconfig.fluidcount + 1), mkfluidfirst="1",
    )
    for b in blocks:
        rel = "mkfluid" if b.kind == "fluid" else "mkbound"
        attrs = {rel: str(b.mkrel), "mk": str(b.mk), "begin": str(b.begin),
                 "count": str(b.count)}
        if b.zone is not None:
            attrs["inoutzone"] = str(b.zone)
        if b.kind == "moving":  # GenCase: the index of the moving block, in mk order
            attrs["refmotion"] = str(sum(1 for o in blocks if o.kind == "moving"
                                         and o.begin < b.begin))
        parts.append(etree.Element(b.kind, **attrs))
    _write_zsurf(root, case)
    _absolute_motion_files(root, case)
    old = execution.find("phases")
    if old is not None:
        execution.remove(old)
    params = execution.find("parameters")
    idx = list(execution).index(params) if params is not None else len(execution)
    execution.insert(idx, const)
    execution.insert(idx + 1, parts)
    if case.phases is not None:
        execution.insert(idx + 2, phases_element(case.phases))
    etree.indent(root, space="  ")
    return root


def _absolute_motion_files(root: etree._Element, case: Case) -> None:
    """A motion data file outside the case folder keeps being found from the output folder:
    its relative name becomes absolute (gencase copies the ones inside, under their names)."""
    motion = root.find("casedef/motion")
    if motion is None:
        return
    base = Path(case.source).parent.resolve()
    for el in motion.iter("file"):
        name = (el.get("name") or "").strip().replace("\\", "/")
        if not name or Path(name).is_absolute():
            continue
        path = (base / name).resolve()
        if not path.is_relative_to(base):
            el.set("name", str(path))


def _write_zsurf(root: etree._Element, case: Case) -> None:
    """Write the zsurf gencase computed (``imposezsurf mode 2``) into the zone's block, so
    that :func:`xmlcase.load_case` of the resolved file gives the solver the same value."""
    if case.inout is None:
        return
    inout = root.find("execution/special/inout")
    if inout is None:
        return
    zones = [z for z in inout if isinstance(z.tag, str) and z.tag == "inoutzone"
             and (z.get("active") or "true").strip().lower() not in ("false", "0", "no")]
    for zone, el in zip(case.inout.zones, zones, strict=False):
        zs = el.find("imposezsurf")
        if zs is None or zone.zsurf is None or zs.find("zsurf") is not None:
            continue
        zs.insert(0, etree.Element("zsurf", value=_fmt(zone.zsurf),
                                   comment="initial zsurf computed by gencase"))


def write_resolved(
    path: str | Path, case: Case, blocks: Sequence[MkBlock], *,
    overrides: Mapping[str, float] | None = None,
) -> Path:
    """Write the resolved case to ``path`` atomically."""
    root = resolved_tree(case, blocks, overrides=overrides)
    data = etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True)
    return atomic_write_bytes(path, data)
