"""``<casedef><motion>``: DualSPHysics' prescribed motion of boundary objects, read and checked.

The vocabulary is GenCase's (``doc/xml_format/GenCase_CaseTemplate.xml`` and ``JMotion::ReadXml``
of DualSPHysics 5.4)::

    <motion>
      <objreal ref="MKBOUND">            a real object: the boundary particles of mkbound MKBOUND
        <begin mov="ID" start="T0" [finish="T1"]/>     starts movement ID at T0 (stops by T1)
        <mvrect id="1" duration="D" [next="ID2"]> <vel x y z/> </mvrect>
        ...
      </objreal>
      <obj>                              a virtual object: moves the objects nested in it
        <begin .../> <mv... />  <objreal ref="..."> ... </objreal>
      </obj>
    </motion>

Movements: ``wait``; ``mvrect`` (``vel``), ``mvrectace`` (``ace``, optional ``velini``: without it
the velocity the previous movement ended with), ``mvrot`` (``vel ang``, ``axisp1``, ``axisp2``),
``mvrotace`` (``ace ang``, optional ``velini ang``), ``mvcir``/``mvcirace`` (as the rotations,
plus ``ref``: the object translates, without turning, with the point ``ref`` that turns about
the axis), ``mvrectsinu`` (``freq``, ``ampl``, optional ``phase``, per axis), ``mvrotsinu`` and
``mvcirsinu`` (``freq v``, ``ampl v``, optional ``phase v``; without ``phase`` the phase the
previous movement reached), ``mvrectfile`` (alias ``mvfile``; ``<file name fields fieldtime
fieldx fieldy fieldz/>``: positions over time, linear in between; GenCase reads ``mvpredef``
the same way) and ``mvrotfile`` (``<file
name/>`` of time and angle, ``axisp1``, ``axisp2``), ``mvnull``. ``duration`` < 0 makes a movement
instantaneous (applied at once as if it lasted ``-duration``); ``next`` chains movements of the
same object (a cycle repeats for ever, or until the ``begin``'s ``finish``).

Units: metres, seconds; angles in degrees unless ``anglesunits="radians"``. This module stores
every angle in radians. Rotation sense: a positive angle turns clockwise when seen from
``axisp2`` looking towards ``axisp1`` (DualSPHysics' ``JMatrix4::MatrixRot``), i.e. it is the
right-hand rotation by minus the angle about ``axisp2 - axisp1``.

Data files (``JReadDatafile``): one row per time, lines starting with ``#`` are comments, the
separator is a tab/space run, ``;`` or ``,``; at least two rows. Relative names are read from the
case file's folder (gencase copies them beside the resolved case).
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

from lxml import etree

from xmlcase.errors import CaseError, nearest
from xmlcase.xmlread import Reader

Vec3 = tuple[float, float, float]
ZERO: Vec3 = (0.0, 0.0, 0.0)

#: movement tags GenCase reads, by the element holding each one's parameters
MOVEMENTS = ("wait", "mvrect", "mvrectace", "mvrot", "mvrotace", "mvcir", "mvcirace",
             "mvrectsinu", "mvrotsinu", "mvcirsinu", "mvrectfile", "mvfile", "mvpredef",
             "mvrotfile", "mvnull")
#: other names GenCase reads as ``mvrectfile``
RECTFILE_ALIASES = ("mvfile", "mvpredef")
#: movements GenCase reads that stepsph does not implement
NOT_IMPLEMENTED = {"mvrotadvfile": "Euler-angle rotation from a file",
                   "mvpathfile": "path (position and Euler angles) from a file"}
#: data files larger than this are refused (DualSPHysics' own motion files are a few MB)
MAX_FILE_BYTES = 64 * 1024 * 1024


@dataclass(frozen=True)
class Movement:
    """One movement of an object, in SI units with angles in radians.

    ``kind`` is the tag (``mvfile`` and ``mvpredef`` are stored as ``mvrectfile``). Which
    fields matter depends on it: ``vel``/``ace`` (rectilinear, m/s and m/s^2), ``velini``
    (None: the velocity the previous movement ended with), ``angvel``, ``angace`` and
    ``angvelini`` (rotation and circular, rad/s and rad/s^2), ``axis`` (two points), ``ref``
    (circular), ``freq``/``ampl``/``phase`` (sinusoidal: per axis for ``mvrectsinu`` (m), the
    first component otherwise (rad); phase None: continue the previous movement's phase),
    ``times``/``values`` (from a file: per row the position (x, y, z), or the angle in the
    first component) and ``fields`` (which of x, y, z the file gives).
    """

    kind: str
    id: int
    duration: float
    next: int = 0
    line: int | None = None
    vel: Vec3 = ZERO
    ace: Vec3 = ZERO
    velini: Vec3 | None = None
    angvel: float = 0.0
    angace: float = 0.0
    angvelini: float | None = None
    axis: tuple[Vec3, Vec3] = (ZERO, (0.0, 1.0, 0.0))
    ref: Vec3 = ZERO
    freq: Vec3 = ZERO
    ampl: Vec3 = ZERO
    phase: Vec3 | None = None
    file: str | None = None
    times: tuple[float, ...] = ()
    values: tuple[Vec3, ...] = ()
    fields: tuple[bool, bool, bool] = (True, True, True)

    @property
    def instantaneous(self) -> bool:
        """A negative duration: applied at once (DualSPHysics' "flash" movement)."""
        return self.duration < 0


@dataclass(frozen=True)
class Event:
    """``<begin mov start finish>``: movement ``mov`` starts at ``start`` (stops by ``finish``;
    None: no limit)."""

    mov: int
    start: float
    finish: float | None = None
    line: int | None = None


@dataclass(frozen=True)
class MotionObject:
    """``<objreal ref>`` (``ref`` = mkbound) or ``<obj>`` (``ref`` None: virtual)."""

    ref: int | None
    movements: tuple[Movement, ...] = ()
    events: tuple[Event, ...] = ()
    children: tuple[MotionObject, ...] = ()
    line: int | None = None

    def movement(self, mov_id: int) -> Movement:
        """The movement with id ``mov_id`` (KeyError when absent)."""
        for m in self.movements:
            if m.id == mov_id:
                return m
        raise KeyError(mov_id)

    def walk(self) -> Iterator[MotionObject]:
        """This object and every object nested in it, parents first."""
        yield self
        for c in self.children:
            yield from c.walk()


@dataclass(frozen=True)
class Motion:
    """The parsed ``<motion>`` block: top-level objects and the data files they read."""

    objects: tuple[MotionObject, ...]
    files: tuple[Path, ...] = field(default=(), compare=False)

    @property
    def refs(self) -> tuple[int, ...]:
        """mkbound of every real object (sorted)."""
        return tuple(sorted(o.ref for top in self.objects for o in top.walk()
                            if o.ref is not None))

    def moves_anything(self) -> bool:
        """True when some real object has an event on it or on an ancestor."""
        def busy(obj: MotionObject, inherited: bool) -> bool:
            active = inherited or bool(obj.events)
            if obj.ref is not None and active:
                return True
            return any(busy(c, active) for c in obj.children)
        return any(busy(o, False) for o in self.objects)


def parse_motion(r: Reader, el: etree._Element | None) -> Motion | None:
    """Read ``<motion>`` (None when absent); raises :class:`CaseError` naming file and line."""
    if el is None:
        return None
    r.check_attrs(el, set())
    files: list[Path] = []
    objects = tuple(_parse_object(r, c, files) for c in _object_children(r, el, top=True))
    refs: dict[int, int | None] = {}
    for top in objects:
        for o in top.walk():
            if o.ref is None:
                continue
            if o.ref in refs:
                raise CaseError(f"ref={o.ref} is given to two objects (the other at line "
                                f"{refs[o.ref]})", file=r.file, line=o.line, element="objreal",
                                expected="one <objreal> per mkbound")
            refs[o.ref] = o.line
    return Motion(objects=objects, files=tuple(dict.fromkeys(files)))


def _object_children(r: Reader, el: etree._Element, *, top: bool) -> Iterator[etree._Element]:
    allowed = {"obj", "objreal"} if top else {"obj", "objreal", "begin", *MOVEMENTS}
    for c in el:
        if not isinstance(c.tag, str) or not r.is_active(c):
            continue
        if c.tag in NOT_IMPLEMENTED:
            raise r.error(c, f"<{c.tag}> ({NOT_IMPLEMENTED[c.tag]}) is not implemented by "
                          "stepsph", expected="one of " + ", ".join(MOVEMENTS))
        if c.tag not in allowed:
            raise r.error(c, f"unknown element inside <{el.tag}>",
                          expected="one of " + ", ".join(sorted(allowed)),
                          suggestion=nearest(c.tag, allowed))
        if top or c.tag in ("obj", "objreal"):
            yield c


def _parse_object(r: Reader, el: etree._Element, files: list[Path]) -> MotionObject:
    if el.tag == "objreal":
        r.check_attrs(el, {"ref", "name", "objname"})
        ref = r.get_int(el, "ref", required=True, minimum=0, maximum=65535)
    else:
        r.check_attrs(el, {"id", "name", "objname"})
        ref = None
    movements: list[Movement] = []
    events: list[Event] = []
    for c in el:
        if not isinstance(c.tag, str) or not r.is_active(c):
            continue
        if c.tag == "begin":
            r.check_attrs(c, {"mov", "start", "finish"})
            finish = r.get_float(c, "finish")
            events.append(Event(mov=r.get_int(c, "mov", required=True),  # type: ignore[arg-type]
                                start=r.get_float(c, "start", required=True),  # type: ignore
                                finish=None if finish is None or finish < 0 else finish,
                                line=c.sourceline))
        elif c.tag in MOVEMENTS:
            mv = _parse_movement(r, c, files)
            if any(m.id == mv.id for m in movements):
                raise r.error(c, f"movement id={mv.id} is used twice in this object",
                              attr="id", expected="movement ids unique within an object")
            movements.append(mv)
    children = tuple(_parse_object(r, c, files) for c in _object_children(r, el, top=False))
    ids = {m.id for m in movements}
    where = "objreal" if ref is not None else "obj"
    for m in movements:
        if m.next and m.next not in ids:
            raise CaseError(f"next={m.next} names no movement of this object", file=r.file,
                            line=m.line, element=m.kind,
                            expected="next= the id of a movement of the same object")
    for e in events:
        if e.mov not in ids:
            raise CaseError(f"mov={e.mov} names no movement of this object", file=r.file,
                            line=e.line, element="begin",
                            expected=f"mov= the id of a movement inside this <{where}>")
    _check_endless(r, movements)
    return MotionObject(ref=ref, movements=tuple(movements), events=tuple(events),
                        children=children, line=el.sourceline)


def _check_endless(r: Reader, movements: list[Movement]) -> None:
    """A ``next`` cycle of movements that take no time would never end (refused)."""
    by_id = {m.id: m for m in movements}
    for m in movements:
        seen: set[int] = set()
        cur: Movement | None = m
        while cur is not None and cur.id not in seen:
            if cur.duration > 0 and not cur.instantaneous:
                break
            seen.add(cur.id)
            cur = by_id.get(cur.next) if cur.next else None
        else:
            if cur is not None:
                raise CaseError("these movements form a next= cycle that takes no time",
                                file=r.file, line=m.line, element=m.kind,
                                expected="a positive duration in every cycle of next=")


def _angles(r: Reader, el: etree._Element) -> float:
    """Factor to radians from ``anglesunits`` (degrees by default)."""
    units = (el.get("anglesunits") or "degrees").strip()
    if units not in ("degrees", "radians"):
        raise r.error(el, f"anglesunits={units!r} is not valid", attr="anglesunits",
                      expected="degrees or radians")
    return math.pi / 180.0 if units == "degrees" else 1.0


def _vec(r: Reader, el: etree._Element, tag: str, *, required: bool = True) -> Vec3 | None:
    c = r.child(el, tag, required=required)
    if c is None:
        return None
    r.check_attrs(c, {"x", "y", "z"})
    return r.get_xyz(c)


def _scalar(r: Reader, el: etree._Element, tag: str, attr: str, *,
            required: bool = True) -> float | None:
    c = r.child(el, tag, required=required)
    if c is None:
        return None
    r.check_attrs(c, {attr})
    return r.get_float(c, attr, required=True)


def _axis(r: Reader, el: etree._Element) -> tuple[Vec3, Vec3]:
    p1 = _vec(r, el, "axisp1")
    p2 = _vec(r, el, "axisp2")
    assert p1 is not None and p2 is not None
    if p1 == p2:
        raise r.error(r.child(el, "axisp2"), "the rotation axis is invalid: axisp1 and axisp2 "
                      "are the same point", expected="two different points on the axis")
    return p1, p2


_CHILDREN = {
    "wait": set(), "mvnull": set(),
    "mvrect": {"vel"}, "mvrectace": {"ace", "velini"},
    "mvrot": {"vel", "axisp1", "axisp2"}, "mvrotace": {"ace", "velini", "axisp1", "axisp2"},
    "mvcir": {"vel", "ref", "axisp1", "axisp2"},
    "mvcirace": {"ace", "velini", "ref", "axisp1", "axisp2"},
    "mvrectsinu": {"freq", "ampl", "phase"},
    "mvrotsinu": {"freq", "ampl", "phase", "axisp1", "axisp2"},
    "mvcirsinu": {"freq", "ampl", "phase", "ref", "axisp1", "axisp2"},
    "mvrectfile": {"file"}, "mvrotfile": {"file", "axisp1", "axisp2"},
}


def _parse_movement(r: Reader, el: etree._Element, files: list[Path]) -> Movement:
    kind = "mvrectfile" if el.tag in RECTFILE_ALIASES else str(el.tag)
    if kind == "mvnull":
        r.check_attrs(el, {"id"})
    else:
        r.check_attrs(el, {"id", "duration", "next", "anglesunits"})
    for _ in r.children(el, _CHILDREN[kind]):
        pass
    mov_id = r.get_int(el, "id", required=True, minimum=1)
    assert mov_id is not None
    duration = 0.0 if kind == "mvnull" else r.get_float(el, "duration", required=True)
    assert duration is not None
    nxt = 0 if kind == "mvnull" else r.get_int(el, "next", 0, minimum=0)
    base = {"kind": kind, "id": mov_id, "duration": duration, "next": nxt or 0,
            "line": el.sourceline}
    rad = _angles(r, el)
    if kind in ("wait", "mvnull"):
        return Movement(**base)
    if kind == "mvrect":
        return Movement(**base, vel=_vec(r, el, "vel"))
    if kind == "mvrectace":
        return Movement(**base, ace=_vec(r, el, "ace"),
                        velini=_vec(r, el, "velini", required=False))
    if kind == "mvrectsinu":
        ph = _vec(r, el, "phase", required=False)
        return Movement(**base, freq=_vec(r, el, "freq"), ampl=_vec(r, el, "ampl"),
                        phase=None if ph is None else (ph[0] * rad, ph[1] * rad, ph[2] * rad))
    if kind == "mvrectfile":
        return _file_movement(r, el, base, files, rotation=False, rad=rad)
    axis = _axis(r, el)
    ref = _vec(r, el, "ref") if kind.startswith("mvcir") else ZERO
    if kind in ("mvrot", "mvcir"):
        return Movement(**base, axis=axis, ref=ref,
                        angvel=_scalar(r, el, "vel", "ang") * rad)  # type: ignore[operator]
    if kind in ("mvrotace", "mvcirace"):
        vini = _scalar(r, el, "velini", "ang", required=False)
        return Movement(**base, axis=axis, ref=ref,
                        angace=_scalar(r, el, "ace", "ang") * rad,  # type: ignore[operator]
                        angvelini=None if vini is None else vini * rad)
    if kind in ("mvrotsinu", "mvcirsinu"):
        ph = _scalar(r, el, "phase", "v", required=False)
        return Movement(**base, axis=axis, ref=ref,
                        freq=(_scalar(r, el, "freq", "v"), 0.0, 0.0),  # type: ignore[arg-type]
                        ampl=(_scalar(r, el, "ampl", "v") * rad, 0.0, 0.0),  # type: ignore
                        phase=None if ph is None else (ph * rad, 0.0, 0.0))
    assert kind == "mvrotfile"
    return _file_movement(r, el, dict(base, axis=axis), files, rotation=True, rad=rad)


def _file_movement(r: Reader, el: etree._Element, base: dict, files: list[Path], *,
                   rotation: bool, rad: float) -> Movement:
    fel = r.child(el, "file", required=True)
    assert fel is not None
    if rotation:
        r.check_attrs(fel, {"name"})
        fields, ft, fxyz = 2, 0, (1, -1, -1)
    else:
        r.check_attrs(fel, {"name", "fields", "fieldtime", "fieldx", "fieldy", "fieldz"})
        fields = r.get_int(fel, "fields", required=True, minimum=2, maximum=1000)
        ft = r.get_int(fel, "fieldtime", required=True, minimum=0)
        fxyz = tuple(r.get_int(fel, f"field{a}", -1, minimum=-1) for a in "xyz")
        assert fields is not None and ft is not None
        for name, f in (("fieldtime", ft), *zip(("fieldx", "fieldy", "fieldz"), fxyz,
                                                strict=True)):
            if f is not None and f >= fields:
                raise r.error(fel, f"{name}={f} is not below fields={fields}", attr=name,
                              expected="a column number from 0 to fields - 1")
        if all(f < 0 for f in fxyz):
            raise r.error(fel, "no position column given", expected="fieldx, fieldy or fieldz")
    name = (fel.get("name") or "").strip()
    if not name:
        raise r.error(fel, "missing file name", attr="name", expected='name="FILE"')
    path = Path(name.replace("\\", "/"))
    if not path.is_absolute():
        path = Path(r.file).parent / path
    if not path.exists():
        # GenCase does not read motion data files; DualSPHysics reads them when it runs.
        # gencase goes on (a case collected without its data files still opens) and the
        # solver refuses the movement (solver.config).
        r.warn(fel, f"motion data file {path} not found: gencase goes on, sphrun will need it")
        fields3 = (True, False, False) if rotation else tuple(f is not None and f >= 0
                                                              for f in fxyz)
        return Movement(**base, file=name, fields=fields3)  # type: ignore[arg-type]
    rows = read_datafile(path, fields, file=r.file, line=fel.sourceline)
    times = tuple(row[ft] for row in rows)
    if any(b < a for a, b in zip(times, times[1:], strict=False)):
        raise CaseError(f"{path}: times are not in increasing order", file=r.file,
                        line=fel.sourceline, element="file", expected="increasing times")
    if rotation:
        values = tuple((row[1] * rad, 0.0, 0.0) for row in rows)
    else:
        values = tuple(tuple(row[f] if f is not None and f >= 0 else 0.0 for f in fxyz)
                       for row in rows)
    files.append(path)
    fields3 = (True, False, False) if rotation else tuple(f is not None and f >= 0
                                                          for f in fxyz)
    return Movement(**base, file=name, times=times, values=values,  # type: ignore[arg-type]
                    fields=fields3)  # type: ignore[arg-type]


_SPLIT = {"\t": re.compile(r"[ \t]+"), ";": re.compile(r";"), ",": re.compile(r",")}


def read_datafile(path: Path, fields: int, *, file: Path | str | None = None,
                  line: int | None = None) -> list[tuple[float, ...]]:
    """Rows of a DualSPHysics data file (``JReadDatafile`` rules), ``fields`` numbers each.

    Errors are located at ``file``:``line``, the ``<file>`` element naming the data file.
    """
    def error(message: str, expected: str) -> CaseError:
        return CaseError(message, file=file, line=line, element="file", expected=expected)

    try:
        size = path.stat().st_size
        if size > MAX_FILE_BYTES:
            raise error(f"{path}: the file has {size:,} bytes",
                        f"at most {MAX_FILE_BYTES:,}")
        text = path.read_text(encoding="utf-8", errors="replace")
    except OSError as exc:
        raise error(f"cannot read motion data file {path} ({exc.strerror})",
                    "the file beside the case file") from None
    lines = [(i + 1, ln.strip()) for i, ln in enumerate(text.splitlines())]
    data = [(i, ln) for i, ln in lines if ln and not ln.startswith("#")]
    sample = "".join(ln for _, ln in data[:20])
    counts = {"\t": sample.count(" ") + sample.count("\t"), ";": sample.count(";"),
              ",": sample.count(",")}
    sep = max(("\t", ";", ","), key=lambda s: counts[s])  # ties: whitespace, as JReadDatafile
    rows = []
    for i, ln in data:
        parts = [p.strip() for p in _SPLIT[sep].split(ln)]
        parts = [p for p in parts if p] if sep == "\t" else parts
        if len(parts) < fields:
            raise error(f"{path}:{i}: {len(parts)} values in the row",
                        f"{fields} values per row")
        try:
            row = tuple(float(p) for p in parts[:fields])
        except ValueError:
            raise error(f"{path}:{i}: {ln[:60]!r} is not a row of numbers",
                        f"{fields} numbers per row") from None
        if not all(math.isfinite(v) for v in row):
            raise error(f"{path}:{i}: a value is not finite",
                        "finite numbers")
        rows.append(row)
    if len(rows) < 2:
        raise error(f"{path}: {len(rows)} data rows",
                    "data for at least two times")
    return rows
