"""``<geometry><commands>``: drawing commands parsed into immutable command objects.

Supported (GenCase vocabulary): ``setmkfluid``, ``setmkbound``, ``setmkvoid``, ``setdrawmode``,
``setshapemode`` (accepted, only affects ``shapeout``), ``move``, ``rotate``, ``scale``,
``matrixreset``, ``matrixstack`` (``mode="push|pop"``), ``drawbox`` (``boxfill`` solid/all/faces),
``drawpolygon``, ``drawline``/``drawlines``, ``drawpoint``/``drawpoints``, ``drawprism``,
``drawextrude``, ``drawbeach`` (a drawprism from y = 0 to the points' y), ``fillbox``,
``fillpoint``, ``shapeout``, ``runlist``, ``newvar``/``newvarcte``/``setvar``,
``setmknextbound``/``setmknextfluid``/``setmknextauto``, ``setboxlimitmode``,
``setfrdrawmode`` and the rest of :data:`SUPPORTED`; how each lands on the lattice is in
``docs/gencase-rules.md``. Every other GenCase command is refused with a clear error (see
:data:`REFUSED`).

stepsph extension: ``<fillair mk="K">`` (optionally with ``<point>`` and ``<size>``/``<endpoint>``
children) turns every node still void in the drawing box (or in that box) into fluid of the air
mkfluid K (two-phase cases, :mod:`xmlcase.phases`): "everything not bound or water". It does not
change the current mk of later drawings.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from lxml import etree

from xmlcase.errors import CaseError, nearest
from xmlcase.xmlread import Reader

Vec3 = tuple[float, float, float]

BOX_FACES = ("bottom", "top", "left", "right", "front", "back")
DRAW_MODES = ("full", "solid", "face", "wire")
FILL_MODES = ("void", "fluid", "bound", "border")
#: Most commands a case may expand to (``runlist`` repetitions included).
MAX_COMMANDS = 200_000


@dataclass(frozen=True)
class Command:
    """Base class; ``line`` is the source line for error messages (not compared)."""

    line: int | None = field(compare=False)


@dataclass(frozen=True)
class SetMk(Command):
    """``setmkfluid`` / ``setmkbound`` / ``setmkvoid``: current particle kind and mk."""

    kind: str  # "fluid" | "bound" | "void"
    mk: int


@dataclass(frozen=True)
class SetMkNext(Command):
    """``setmknextbound``/``setmknextfluid next=true|false``: the current mk of that kind one up
    (``true``) or one down (``false``); after any other kind (or none) mk 0 of that kind
    (GenCase v5.0.229)."""

    kind: str  # "bound" | "fluid"
    step: int  # +1 | -1


@dataclass(frozen=True)
class SetMkAuto(Command):
    """``setmknextauto auto=true|false``: with ``true`` every drawing after it takes the next mk
    of its kind (GenCase v5.0.229: each segment of a drawlines, each face of a drawbox in the
    order bottom, top, front, back, right, left, every other shape once; points and fills
    keep the mk)."""

    auto: bool


@dataclass(frozen=True)
class SetFreeDraw(Command):
    """``setfrdrawmode auto=true|false``: GenCase's free drawing, shapes placed off the lattice
    (stepsph: the cylinders of a 2-D case whose axis is along y, see
    :meth:`xmlcase.draw.Drawer._free_cylinder`; other shapes stay on the lattice)."""

    auto: bool


@dataclass(frozen=True)
class SetBoxLimit(Command):
    """``setboxlimitmode mode=inner|full``: which nodes of its box a ``fillbox`` may fill: the
    inner ones (GenCase's default, the box's limits excluded) or all of them (the nodes
    nearest its corners included; GenCase v5.0.229: fillbox 0..1 x 0..0.5 at dp 0.1 fills
    x 0.1..0.9, z 0.1..0.5 of a tank, 45 nodes, with full; nothing from a seed on z 0.5
    with inner)."""

    mode: str  # "inner" | "full"


@dataclass(frozen=True)
class SetDrawMode(Command):
    """``setdrawmode mode=full|solid|face|wire``."""

    mode: str


@dataclass(frozen=True)
class Transform(Command):
    """``move``, ``rotate``, ``rotateline``, ``scale``, ``matrixreset``, ``matrixstack
    push|pop``, ``matrixsave``/``matrixload`` (one saved matrix)."""

    op: str  # "move" | "rotate" | "scale" | "reset" | "push" | "pop" | "save" | "load"
    vec: Vec3 = (0.0, 0.0, 0.0)
    angle: float = 0.0
    #: a point of the rotation axis (``rotateline``); the origin for ``rotate``
    center: Vec3 = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class DrawBox(Command):
    """``drawbox``: box from ``point`` with ``size``; ``faces`` empty means solid.

    ``layers`` (``<layers vdp="0,1,2"/>``): the box is drawn once per value v, grown by v dp on
    every side (v = 0 is the box itself); an empty ``vdp`` draws it once.
    """

    point: Vec3
    size: Vec3
    faces: frozenset[str]
    layers: tuple[float, ...] = (0.0,)


@dataclass(frozen=True)
class DrawSphere(Command):
    """``drawsphere radius``: a ball (full/solid) or its surface layer (face)."""

    center: Vec3
    radius: float


@dataclass(frozen=True)
class DrawCylinder(Command):
    """``drawcylinder radius`` between two points; ``faces`` not masked of
    ``{"bottom", "top", "side"}`` (drawn as faces when any is masked or in face mode)."""

    p1: Vec3
    p2: Vec3
    radius: float
    faces: frozenset[str]


@dataclass(frozen=True)
class DrawFile(Command):
    """``drawfilestl``/``drawfilevtk``/``drawfileply``: the triangles of a mesh file (read with
    meshio), transformed by the ``<drawscale>``, ``<drawrotate>`` and ``<drawmove>`` children in
    the order written, drawn as surfaces (the layer of nodes nearest each triangle)."""

    path: Path
    steps: tuple[tuple[str, Vec3], ...]


@dataclass(frozen=True)
class Redraw(Command):
    """``redraw``/``redrawbox``/``redrawnear``/``redrawnearbox``: nodes already drawn take the
    current kind and mk.

    ``target`` (kind, mk or None) selects the nodes (``redraw mkfluid=`` / ``targettp`` and
    ``targetmk``; kind None means every node, void included); ``box`` (point, size) limits them;
    ``near`` (times, kind, mk or None) keeps only target nodes next to a border node
    (26-neighbourhood), grown ``times`` times through the nodes just redrawn.
    """

    target: tuple[str | None, int | None]
    box: tuple[Vec3, Vec3] | None
    near: tuple[int, str, int | None] | None


@dataclass(frozen=True)
class SetActive(Command):
    """``setactive drawpoints drawshapes`` (``None`` leaves a flag); ``resetdraw`` (``reset``)
    sets both back to true and the draw mode and mk to GenCase's start (solid, none chosen).
    With drawpoints false a drawing only records its shape (mDBC normals)."""

    drawpoints: bool | None
    drawshapes: bool | None
    reset: bool = False


@dataclass(frozen=True)
class DrawPolygon(Command):
    """``drawpolygon``: a planar polygon (in 2-D cases: an area of the x-z plane)."""

    points: tuple[Vec3, ...]


@dataclass(frozen=True)
class DrawLine(Command):
    """``drawline``/``drawlines``: a polyline through ``points``."""

    points: tuple[Vec3, ...]


@dataclass(frozen=True)
class DrawPoints(Command):
    """``drawpoint``/``drawpoints``: single lattice nodes nearest to each point."""

    points: tuple[Vec3, ...]


@dataclass(frozen=True)
class DrawPrism(Command):
    """``drawprism``: base polygon (first half of the points) and top (second half).

    Supported when the top is the base translated (a right or oblique prism); ``mask`` holds the
    faces not drawn: ``1`` base, ``2`` top, ``3 + k`` the side swept by base edge ``k -> k+1``
    (in the file a single number is GenCase's bit mask, bit ``f - 1`` for face ``f``, so
    ``mask="0"`` hides nothing and ``"3"`` base and top; a ``|`` list names face numbers). A
    masked prism is drawn as its remaining faces, an unmasked one solid.
    """

    points: tuple[Vec3, ...]
    mask: frozenset[int]


@dataclass(frozen=True)
class DrawExtrude(Command):
    """``drawextrude``: the polygon ``points`` swept along ``extrude`` (closed or open outline)."""

    points: tuple[Vec3, ...]
    extrude: Vec3
    closed: bool


@dataclass(frozen=True)
class Fill(Command):
    """``fillpoint``/``fillbox``: flood fill from ``seed`` through nodes of ``modes``."""

    seed: Vec3
    modes: frozenset[str]
    box: tuple[Vec3, Vec3] | None  # (point, size) for fillbox


@dataclass(frozen=True)
class FillAir(Command):
    """``fillair mk``: every void node (of ``box`` = (point, size), or of the drawing box) becomes
    fluid ``mk``."""

    mk: int
    box: tuple[Vec3, Vec3] | None


@dataclass(frozen=True)
class ShapeOut(Command):
    """``shapeout file=NAME``: export the shapes drawn after this command as VTK."""

    file: str


SUPPORTED = (
    "setmkfluid", "setmkbound", "setmkvoid", "setdrawmode", "setshapemode", "move", "rotate",
    "scale", "matrixreset", "matrixstack", "drawbox", "drawpolygon", "drawline", "drawlines",
    "drawpoint", "drawpoints", "drawprism", "drawextrude", "fillbox", "fillpoint", "shapeout",
    "runlist", "newvar", "newvarcte", "setvar", "fillair", "rotateline", "matrixsave",
    "matrixload", "drawsphere", "drawcylinder", "redraw", "redrawbox", "redrawnear",
    "redrawnearbox", "setactive", "resetdraw", "fillvoidpoint", "drawfilestl", "drawfilevtk",
    "drawfileply", "drawbeach", "setboxlimitmode", "setmknextbound", "setmknextfluid",
    "setmknextauto", "setfrdrawmode",
    *("cellsout", "pointsmkout", "printf", "setnormalinvert", "dpctessave", "varssave",
      "varsload"),
)
#: GenCase commands that change no particle: read and skipped (``cellsout``/``printf`` write
#: debug output; ``setnormalinvert`` acts on shapes for mDBC normals)
NO_PARTICLES = frozenset({"cellsout", "pointsmkout", "printf", "setnormalinvert",
                          "dpctessave", "varssave", "varsload"})
#: GenCase commands recognised but refused (not implemented by stepsph's gencase).
REFUSED = (
    "setpattern", "rotateadv", "statesave", "stateload", "drawtriangle", "drawquadri",
    "drawtrianglesstrip", "drawtrianglesfan", "drawtriangles", "drawfigure", "drawpyramid",
    "drawellipsoid", "drawwave", "drawfilevtm", "drawfilecsv", "drawbathymetry",
    "fillfigure", "fillprism", "clipdomain", "clipplane", "clipbox", "abort", "newvarstr",
)
#: Attributes GenCase ignores on every command (names for the user, comments, mDBC hints)
IGNORED_COMMAND_ATTRS = frozenset({"objname", "name", "cmt", "normallayers"})


def _points(r: Reader, el: etree._Element, minimum: int) -> tuple[Vec3, ...]:
    pts = []
    for c in r.children(el):
        if c.tag != "point":
            raise r.error(c, f"unknown element inside <{el.tag}>", expected="<point x y z/>",
                          suggestion=nearest(c.tag, ["point"]))
        r.check_attrs(c, {"x", "y", "z"})
        pts.append(r.get_xyz(c))
    if len(pts) < minimum:
        raise r.error(el, f"<{el.tag}> has {len(pts)} point(s)",
                      expected=f"at least {minimum} <point x y z/>")
    return tuple(pts)


def _layers(r: Reader, el: etree._Element) -> tuple[float, ...]:
    """``<layers vdp="0,1,2"/>``: the offsets in dp (``v*`` read as ``v``); empty -> (0,)."""
    lay = r.child(el, "layers")
    if lay is None:
        return (0.0,)
    r.check_attrs(lay, {"vdp"})
    text = (lay.get("vdp") or "").strip()
    out = []
    for part in text.split(","):
        part = part.strip().rstrip("*").strip()
        if part:
            out.append(r.parse_float(lay, "vdp", part))
    if len(out) > 1000:
        raise r.error(lay, "more than 1000 layers", expected="a short list of offsets in dp")
    return tuple(out) or (0.0,)


def _kind_mk(r: Reader, el: etree._Element, tp_attr: str, mk_attr: str
             ) -> tuple[str | None, int | None]:
    """(kind, mk) of ``targettp``/``targetmk`` style attributes (None when absent)."""
    tp = el.get(tp_attr)
    kind = None
    if tp is not None:
        kind = tp.strip().lower()
        if kind not in ("void", "bound", "fluid"):
            raise r.error(el, f"{tp_attr}={tp!r} is not a particle type", attr=tp_attr,
                          expected="void, bound or fluid",
                          suggestion=nearest(kind, ["void", "bound", "fluid"]))
    return kind, r.get_int(el, mk_attr, minimum=0)


def _face_mask(r: Reader, el: etree._Element, names: tuple) -> frozenset:
    """Faces of ``names`` left after ``mask``: a single number is a bit mask (bit k hides face
    k + 1, ``mask="0"`` hides nothing); a ``|`` list names the faces by number (1-based)."""
    text = (el.get("mask") or "").strip()
    if not text:
        return frozenset(names)
    try:
        if "|" in text:
            hidden = {int(t) - 1 for t in text.split("|") if t.strip()}
        else:
            bits = int(r.parse_float(el, "mask", text))
            hidden = {k for k in range(len(names)) if bits >> k & 1}
    except (ValueError, CaseError):
        raise r.error(el, f"mask={text!r} is not a face mask", attr="mask",
                      expected="a bit mask like 3 or face numbers like '1 | 3'") from None
    return frozenset(n for k, n in enumerate(names) if k not in hidden)


def _box_extent(r: Reader, el: etree._Element, *, negative: bool = False
                ) -> tuple[Vec3, Vec3]:
    """``<point>`` plus ``<size>`` or ``<endpoint>`` -> (point, size); with ``negative`` a
    negative size (GenCase's drawbox) spans from ``point + size`` to ``point``."""
    p = r.child(el, "point", required=True)
    assert p is not None
    r.check_attrs(p, {"x", "y", "z"})
    point = r.get_xyz(p)
    s = r.child(el, "size")
    e = r.child(el, "endpoint")
    if (s is None) == (e is None):
        raise r.error(el, f"<{el.tag}> needs exactly one of <size> or <endpoint>",
                      expected="<size x y z/> or <endpoint x y z/>")
    if s is not None:
        r.check_attrs(s, {"x", "y", "z"})
        size = r.get_xyz(s)
        node = s
    else:
        assert e is not None
        r.check_attrs(e, {"x", "y", "z"})
        end = r.get_xyz(e)
        size = (end[0] - point[0], end[1] - point[1], end[2] - point[2])
        node = e
    if negative:
        point = tuple(min(p, p + d) for p, d in zip(point, size, strict=True))  # type: ignore
        size = tuple(abs(d) for d in size)  # type: ignore[assignment]
    elif any(v < 0 for v in size):
        raise r.error(node, f"negative box size {size}", expected="size components >= 0 "
                      "(endpoint >= point)")
    return point, size


#: Largest mesh file drawfilestl & co. read (bytes)
MAX_MESH_BYTES = 256 * 1024 * 1024


def _draw_file(r: Reader, el: etree._Element) -> DrawFile:
    """``<drawfilestl file="...">``: the file, relative to the case's folder and inside it."""
    r.check_attrs(el, {"file", "autofill", "scale"})
    name = (el.get("file") or "").strip()
    rel = Path(name)
    if not name or rel.is_absolute() or ".." in rel.parts:
        raise r.error(el, f"file={name!r} is not a path inside the case's folder", attr="file",
                      expected="a mesh file name relative to the case file (no '..')")
    path = r.file.parent / rel
    if not path.is_file():
        raise r.error(el, f"mesh file {str(path)!r} not found", attr="file",
                      expected="the file next to the case file")
    if path.stat().st_size > MAX_MESH_BYTES:
        raise r.error(el, f"mesh file {name!r} is larger than {MAX_MESH_BYTES} bytes")
    if r.get_bool(el, "autofill", False):
        r.warn(el, "autofill is ignored by stepsph gencase: fill the inside with a fillpoint")
    steps: list[tuple[str, Vec3]] = []
    if el.get("scale") is not None:
        f = r.get_float(el, "scale", positive=True)
        steps.append(("scale", (f, f, f)))  # type: ignore[arg-type]
    for c in r.children(el, {"drawscale", "drawmove", "drawrotate"}):
        if c.tag == "drawrotate":
            r.check_attrs(c, {"angx", "angy", "angz"})
            steps.append(("rotate", tuple(r.get_float(c, a, 0.0)  # type: ignore[misc]
                                          for a in ("angx", "angy", "angz"))))
        else:
            r.check_attrs(c, {"x", "y", "z"})
            steps.append((c.tag[4:], r.get_xyz(c, 1.0 if c.tag == "drawscale" else 0.0)))
    return DrawFile(el.sourceline, path, tuple(steps))


def _points_of(r: Reader, el: etree._Element, count: int) -> tuple[Vec3, ...]:
    """The first ``count`` ``<point>`` children of ``el`` (other children were checked)."""
    pts = []
    for c in r.children(el):
        if c.tag == "point":
            r.check_attrs(c, {"x", "y", "z"})
            pts.append(r.get_xyz(c))
    if len(pts) != count:
        raise r.error(el, f"<{el.tag}> has {len(pts)} point(s)",
                      expected=f"{count} <point x y z/>")
    return tuple(pts)


def _boxfill_tokens(r: Reader, bf: etree._Element) -> list[str]:
    """``<boxfill>`` words; GenCase's bit expressions ``all^top`` (all but top) and
    ``bottom|top`` are read the same way (``^`` removes the faces after it)."""
    text = (bf.text or "").strip().lower()
    minus: list[str] = []
    if "^" in text:
        text, *rest = text.split("^")
        minus = [t.strip() for part in rest for t in part.split("|") if t.strip()]
    plus = [t.strip() for t in text.split("|") if t.strip()]
    if minus:
        for t in minus:
            if t not in BOX_FACES:
                raise r.error(bf, f"unknown boxfill {t!r}", expected=" | ".join(BOX_FACES),
                              suggestion=nearest(t, BOX_FACES))
        faces = set(BOX_FACES) if "all" in plus else set(plus)
        plus = sorted(faces - set(minus))
        if not plus:
            raise r.error(bf, "boxfill removes every face", expected="at least one face")
    return plus


def _fill_modes(r: Reader, el: etree._Element) -> frozenset[str]:
    m = r.child(el, "modefill", required=True)
    assert m is not None
    tokens = [t.strip().lower() for t in (m.text or "").split("|") if t.strip()]
    if not tokens:
        raise r.error(m, "empty <modefill>", expected=" | ".join(FILL_MODES))
    for t in tokens:
        if t not in FILL_MODES:
            raise r.error(m, f"unknown fill mode {t!r}", expected=" | ".join(FILL_MODES),
                          suggestion=nearest(t, FILL_MODES))
    return frozenset(tokens)


def parse_commands(
    r: Reader, el: etree._Element, lists: dict[str, etree._Element], depth: int = 0
) -> list[Command]:
    """Parse the commands of ``<mainlist>`` (or a named ``<list>``) in order."""
    if depth > 10:
        raise r.error(el, "runlist nesting deeper than 10", expected="no recursive lists")
    out: list[Command] = []
    budget = MAX_COMMANDS
    for c in r.children(el):
        tag = c.tag
        line = c.sourceline
        if tag in REFUSED:
            raise r.error(c, f"GenCase command <{tag}> is not supported by stepsph gencase",
                          expected="one of the supported commands: " + ", ".join(SUPPORTED))
        if tag not in SUPPORTED:
            raise r.error(c, "unknown drawing command", expected="a GenCase command",
                          suggestion=nearest(tag, [*SUPPORTED, *REFUSED]))
        if tag in ("newvar", "newvarcte", "setvar"):
            r.define_variables(c)
        elif tag in NO_PARTICLES:
            continue
        elif tag == "setfrdrawmode":
            r.check_attrs(c, {"auto"})
            out.append(SetFreeDraw(line, bool(r.get_bool(c, "auto", False))))
        elif tag in ("setmknextbound", "setmknextfluid"):
            r.check_attrs(c, {"next"})
            out.append(SetMkNext(line, tag[9:], 1 if r.get_bool(c, "next", True) else -1))
        elif tag == "setmknextauto":
            r.check_attrs(c, {"auto"})
            out.append(SetMkAuto(line, bool(r.get_bool(c, "auto", True))))
        elif tag == "setboxlimitmode":
            r.check_attrs(c, {"mode"})
            mode = (c.get("mode") or "").strip().lower()
            if mode not in ("inner", "full"):
                raise r.error(c, f"unknown box limit mode {mode!r}", attr="mode",
                              expected="inner or full",
                              suggestion=nearest(mode, ["inner", "full"]))
            out.append(SetBoxLimit(line, mode))
        elif tag in ("setmkfluid", "setmkbound"):
            r.check_attrs(c, {"mk", "name"})
            out.append(SetMk(line, tag[5:], r.get_int(c, "mk", required=True, minimum=0)))
        elif tag == "setmkvoid":
            r.check_attrs(c, set())
            out.append(SetMk(line, "void", 0))
        elif tag == "setdrawmode":
            r.check_attrs(c, {"mode"})
            mode = (c.get("mode") or "").strip().lower()
            if mode not in DRAW_MODES:
                raise r.error(c, f"unknown draw mode {mode!r}", attr="mode",
                              expected=" | ".join(DRAW_MODES), suggestion=nearest(mode, DRAW_MODES))
            out.append(SetDrawMode(line, mode))
        elif tag == "setshapemode":
            continue
        elif tag in ("move", "scale"):
            r.check_attrs(c, {"x", "y", "z"})
            vec = r.get_xyz(c, 0.0 if tag == "move" else 1.0)
            if tag == "scale" and any(v == 0 for v in vec):
                raise r.error(c, "zero scale factor", expected="non-zero x, y, z")
            out.append(Transform(line, tag, vec))
        elif tag == "rotate":
            r.check_attrs(c, {"ang", "x", "y", "z"})
            vec = r.get_xyz(c, 0.0)
            if vec == (0.0, 0.0, 0.0):
                raise r.error(c, "rotation axis is zero", expected="an axis x y z")
            out.append(Transform(line, "rotate", vec, r.get_float(c, "ang", required=True)))
        elif tag == "rotateline":
            r.check_attrs(c, {"ang"})
            pts = _points(r, c, 2)
            if len(pts) != 2:
                raise r.error(c, "rotateline needs exactly 2 points", expected="<point> x2")
            axis = tuple(b - a for a, b in zip(pts[0], pts[1], strict=True))
            if axis == (0.0, 0.0, 0.0):
                raise r.error(c, "rotateline points coincide", expected="two distinct points")
            out.append(Transform(line, "rotate", axis, r.get_float(c, "ang", required=True),
                                 center=pts[0]))
        elif tag in ("matrixsave", "matrixload"):
            r.check_attrs(c, set())
            out.append(Transform(line, tag[6:]))
        elif tag == "setactive":
            r.check_attrs(c, {"drawpoints", "drawshapes", "vtkout"})
            out.append(SetActive(line, *(None if c.get(a) is None else r.get_bool(c, a)
                                         for a in ("drawpoints", "drawshapes"))))
        elif tag == "resetdraw":
            r.check_attrs(c, set())
            out.append(SetActive(line, True, True, reset=True))
        elif tag == "drawsphere":
            r.check_attrs(c, {"radius"})
            for _ in r.children(c, {"point", "layers"}):
                pass
            pts = _points_of(r, c, 1)
            rad = r.get_float(c, "radius", required=True, positive=True)
            for v in _layers(r, c):
                out.append(DrawSphere(line, pts[0], rad + v * r.variables.get("Dp", 0.0)))
        elif tag == "drawcylinder":
            r.check_attrs(c, {"radius", "mask"})
            for _ in r.children(c, {"point", "layers"}):
                pass
            pts = _points_of(r, c, 2)
            rad = r.get_float(c, "radius", required=True, positive=True)
            faces = _face_mask(r, c, ("bottom", "top", "side"))
            for v in _layers(r, c):
                out.append(DrawCylinder(line, pts[0], pts[1],
                                        rad + v * r.variables.get("Dp", 0.0), faces))
        elif tag in ("redraw", "redrawbox"):
            r.check_attrs(c, {"mkfluid", "mkbound"})
            if c.get("mkfluid") is not None and c.get("mkbound") is not None:
                raise r.error(c, f"<{tag}> with both mkfluid and mkbound",
                              expected="one of mkfluid or mkbound")
            kind = "fluid" if c.get("mkfluid") is not None else (
                "bound" if c.get("mkbound") is not None else None)
            mk = r.get_int(c, f"mk{kind}", minimum=0) if kind else None
            for _ in r.children(c, {"point", "size", "endpoint"}):
                pass
            box = _box_extent(r, c, negative=True) if tag == "redrawbox" else None
            out.append(Redraw(line, (kind, mk), box, None))
        elif tag in ("redrawnear", "redrawnearbox"):
            r.check_attrs(c, {"times", "targettp", "targetmk", "bordertp", "bordermk"})
            for sub in r.children(c, {"point", "size", "endpoint", "dirfilter"}):
                if sub.tag == "dirfilter" and (sub.text or "").strip().lower() != "all":
                    r.warn(sub, "<dirfilter> other than 'all' is ignored by stepsph gencase")
            target = _kind_mk(r, c, "targettp", "targetmk")
            border = _kind_mk(r, c, "bordertp", "bordermk")
            if target[0] is None or border[0] is None:
                raise r.error(c, f"<{tag}> needs targettp and bordertp",
                              expected='targettp="void|bound|fluid" bordertp="..."')
            times = r.get_int(c, "times", 1, minimum=0, maximum=1000)
            box = _box_extent(r, c, negative=True) if tag == "redrawnearbox" else None
            out.append(Redraw(line, target, box, (times, border[0], border[1])))
        elif tag in ("drawfilestl", "drawfilevtk", "drawfileply"):
            out.append(_draw_file(r, c))
        elif tag == "matrixreset":
            r.check_attrs(c, set())
            out.append(Transform(line, "reset"))
        elif tag == "matrixstack":
            r.check_attrs(c, {"mode"})
            mode = (c.get("mode") or "").strip().lower()
            if mode not in ("push", "pop"):
                raise r.error(c, f"unknown matrixstack mode {mode!r}", attr="mode",
                              expected="push or pop")
            out.append(Transform(line, mode))
        elif tag == "drawbox":
            r.check_attrs(c, set())
            for _ in r.children(c, {"boxfill", "point", "size", "endpoint", "layers"}):
                pass
            bf = r.child(c, "boxfill")
            tokens = ["solid"] if bf is None else _boxfill_tokens(r, bf)
            if not tokens:
                raise r.error(bf, "empty <boxfill>", expected="solid, all or faces "
                              + " | ".join(BOX_FACES))
            faces: set[str] = set()
            for t in tokens:
                if t == "solid":
                    continue
                if t == "all":
                    faces.update(BOX_FACES)
                elif t in BOX_FACES:
                    faces.add(t)
                else:
                    raise r.error(bf, f"unknown boxfill {t!r}",
                                  expected="solid, all or " + " | ".join(BOX_FACES),
                                  suggestion=nearest(t, ["solid", "all", *BOX_FACES]))
            if "solid" in tokens and faces:
                raise r.error(bf, "boxfill mixes solid with faces",
                              expected="solid alone, or a list of faces")
            point, size = _box_extent(r, c, negative=True)
            out.append(DrawBox(line, point, size, frozenset(faces), _layers(r, c)))
        elif tag == "drawpolygon":
            r.check_attrs(c, set())
            out.append(DrawPolygon(line, _points(r, c, 3)))
        elif tag in ("drawline", "drawlines"):
            r.check_attrs(c, set())
            out.append(DrawLine(line, _points(r, c, 2)))
        elif tag in ("drawpoint", "drawpoints"):
            if tag == "drawpoint" and c.get("x") is not None:
                r.check_attrs(c, {"x", "y", "z"})
                out.append(DrawPoints(line, (r.get_xyz(c),)))
            else:
                r.check_attrs(c, set())
                out.append(DrawPoints(line, _points(r, c, 1)))
        elif tag == "drawprism":
            r.check_attrs(c, {"mask"})
            pts = _points(r, c, 6)
            if len(pts) % 2:
                raise r.error(c, f"drawprism has an odd number of points ({len(pts)})",
                              expected="base points followed by as many top points")
            names = tuple(range(1, len(pts) // 2 + 3))  # 1 base, 2 top, 3 + k side k
            mask = frozenset(names) - _face_mask(r, c, names)  # type: ignore[arg-type]
            out.append(DrawPrism(line, pts, mask))  # type: ignore[arg-type]
        elif tag == "drawbeach":
            # GenCase's beach: the profile (x, z) swept from y = 0 to the points' y, drawn as
            # the drawprism of base (x, 0, z) and top (x, y, z) with its face mask (GenCase
            # v5.0.229 gives the same particles for both)
            r.check_attrs(c, {"mask"})
            top = _points(r, c, 3)
            if len({p[1] for p in top}) != 1:
                raise r.error(c, "drawbeach points have different y",
                              expected="every <point> with the same y (the beach's width)")
            pts = tuple((x, 0.0, z) for x, _, z in top) + top
            names = tuple(range(1, len(top) + 3))
            mask = frozenset(names) - _face_mask(r, c, names)  # type: ignore[arg-type]
            out.append(DrawPrism(line, pts, mask))  # type: ignore[arg-type]
        elif tag == "drawextrude":
            r.check_attrs(c, {"closed"})
            ex = r.child(c, "extrude", required=True)
            assert ex is not None
            r.check_attrs(ex, {"x", "y", "z"})
            vec = r.get_xyz(ex, 0.0)
            pts = []
            for p in r.children(c, {"point", "extrude", "layers"}):
                if p.tag == "point":
                    r.check_attrs(p, {"x", "y", "z"})
                    pts.append(r.get_xyz(p))
                elif p.tag == "layers" and _layers(r, c) != (0.0,):
                    r.warn(p, "<layers> in drawextrude is read but only layer 0 is drawn")
            if len(pts) < 2:
                raise r.error(c, "drawextrude needs at least 2 points", expected="<point> x2+")
            out.append(DrawExtrude(line, tuple(pts), vec, r.get_bool(c, "closed", False)))
        elif tag == "fillvoidpoint":
            r.check_attrs(c, {"x", "y", "z"})
            out.append(Fill(line, r.get_xyz(c), frozenset({"void"}), None))
        elif tag in ("fillpoint", "fillbox"):
            r.check_attrs(c, {"x", "y", "z"} | ({"mkbound"} if tag == "fillbox" else set()))
            seed = r.get_xyz(c)
            allowed = {"modefill"} | ({"point", "size", "endpoint"} if tag == "fillbox" else set())
            for _ in r.children(c, allowed):
                pass
            modes = _fill_modes(r, c)
            box = _box_extent(r, c) if tag == "fillbox" else None
            out.append(Fill(line, seed, modes, box))
        elif tag == "fillair":
            r.check_attrs(c, {"mk"})
            for _ in r.children(c, {"point", "size", "endpoint"}):
                pass
            mk = r.get_int(c, "mk", required=True, minimum=0)
            assert mk is not None
            box = _box_extent(r, c) if r.child(c, "point") is not None else None
            out.append(FillAir(line, mk, box))
        elif tag == "shapeout":
            r.check_attrs(c, {"file", "reset"})
            name = (c.get("file") or "").strip()  # "": GenCase names the file for the case
            if any(ch in name for ch in "/\\\0") or name.startswith("."):
                raise r.error(c, f"shapeout file={name!r} is not a plain name", attr="file",
                              expected="a file name without folders")
            out.append(ShapeOut(line, name))
        elif tag == "runlist":
            r.check_attrs(c, {"name", "times"})
            name = c.get("name") or ""
            if name not in lists:
                raise r.error(c, f"runlist name {name!r} is not a defined <list>", attr="name",
                              expected="a <list name=...> inside <commands>",
                              suggestion=nearest(name, lists))
            times = r.get_int(c, "times", 1, minimum=0, maximum=10000)
            assert times is not None
            for _ in range(times):
                out.extend(parse_commands(r, lists[name], lists, depth + 1))
                if len(out) > budget:
                    raise r.error(c, f"runlist expands to more than {MAX_COMMANDS:,} commands",
                                  expected="fewer repetitions")
    return out
