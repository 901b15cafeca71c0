"""Run the drawing commands of a case on its :class:`~xmlcase.lattice.Lattice`.

The drawing state follows GenCase: the current kind/mk (``setmkfluid``, ``setmkbound``,
``setmkvoid``), the draw mode (``full``, ``solid``, ``face``, ``wire``) and the transform matrix
(``move``, ``rotate`` in degrees about an axis through the origin, ``scale``, ``matrixreset``,
``matrixstack push/pop``), applied to the shape's own coordinates as in OpenGL: the last
transform written acts first on the shape.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from xmlcase.commands import (
    Command,
    DrawBox,
    DrawCylinder,
    DrawExtrude,
    DrawFile,
    DrawLine,
    DrawPoints,
    DrawPolygon,
    DrawPrism,
    DrawSphere,
    Fill,
    FillAir,
    Redraw,
    SetActive,
    SetBoxLimit,
    SetDrawMode,
    SetFreeDraw,
    SetMk,
    SetMkAuto,
    SetMkNext,
    ShapeOut,
    Transform,
)
from xmlcase.lattice import (
    BOUND,
    FLUID,
    LINE_REACH,
    TOL,
    VOID,
    DrawError,
    Lattice,
    polygon_frame,
    select_faces,
    select_line,
    select_prism_inside,
)

_STATE = {"fluid": FLUID, "bound": BOUND, "void": VOID}
_FACE_AXIS = {"left": (0, 0), "right": (0, 1), "front": (1, 0), "back": (1, 1),
              "bottom": (2, 0), "top": (2, 1)}
#: the order GenCase draws a box's faces in (the later wins shared nodes; with setmknextauto
#: each takes the next mk): GenCase v5.0.229
_FACE_ORDER = ("bottom", "top", "front", "back", "right", "left")


@dataclass
class Shapes:
    """Outlines of the shapes drawn after a ``shapeout`` (exported as VTK)."""

    points: list[np.ndarray] = field(default_factory=list)
    cells: dict[str, list[np.ndarray]] = field(default_factory=dict)
    n: int = 0

    def add(self, pts: np.ndarray, kind: str, conn: np.ndarray) -> None:
        self.points.append(np.asarray(pts, dtype=np.float64))
        self.cells.setdefault(kind, []).append(np.asarray(conn, dtype=np.int64) + self.n)
        self.n += len(pts)


#: Free drawing (``setfrdrawmode``): a lattice particle this close to a free particle gives
#: way to the one drawn later (GenCase v5.0.229: removed at <= 0.735 dp, kept at >= 0.752 dp)
FREE_CLEARANCE = 0.75


@dataclass
class FreeParticles:
    """Particles placed off the lattice by a free drawing: positions (m, 3), kind and mk."""

    pos: np.ndarray
    state: int
    mk: int


@dataclass
class DrawState:
    """Mutable drawing state while the command list runs."""

    state: int = VOID
    mk: int = 0
    #: GenCase's default draw mode is solid (nodes strictly inside a shape; "full" adds the
    #: surface layer): a box 0..0.9 at dp 0.1 gives nodes 0.1..0.8 without setdrawmode
    #: (GenCase v5.0.229)
    mode: str = "solid"
    matrix: np.ndarray = field(default_factory=lambda: np.eye(4))
    stack: list[np.ndarray] = field(default_factory=list)
    shapeout: str | None = None
    shapes: dict[str, Shapes] = field(default_factory=dict)
    counts: list[tuple[int | None, str, int]] = field(default_factory=list)
    has_mk: bool = False
    #: ``setactive drawpoints``: false while a drawing only describes shapes (mDBC normals)
    drawpoints: bool = True
    saved: np.ndarray | None = None  # matrixsave
    #: ``setmknextauto``: every drawing takes the next mk
    auto_mk: bool = False
    #: ``setboxlimitmode``: "inner" (a fillbox fills its box's inner nodes) or "full"
    box_limit: str = "inner"
    #: ``setfrdrawmode``: shapes placed off the lattice, and the particles so placed
    free_draw: bool = False
    free: list[FreeParticles] = field(default_factory=list)
    #: notes for the user (a fill that reached the drawing box limits, ignored commands, ...)
    warnings: list[str] = field(default_factory=list)


def _rotation(angle_deg: float, axis: tuple[float, float, float]) -> np.ndarray:
    """4x4 rotation by ``angle_deg`` about ``axis`` (Rodrigues' formula)."""
    a = np.asarray(axis, dtype=np.float64)
    a = a / np.linalg.norm(a)
    t = math.radians(angle_deg)
    c, s = math.cos(t), math.sin(t)
    x, y, z = a
    r = np.array([
        [c + x * x * (1 - c), x * y * (1 - c) - z * s, x * z * (1 - c) + y * s],
        [y * x * (1 - c) + z * s, c + y * y * (1 - c), y * z * (1 - c) - x * s],
        [z * x * (1 - c) - y * s, z * y * (1 - c) + x * s, c + z * z * (1 - c)],
    ])
    r[np.abs(r) < 1e-15] = 0.0
    m = np.eye(4)
    m[:3, :3] = r
    return m


def _apply(m: np.ndarray, pts) -> np.ndarray:
    p = np.asarray(pts, dtype=np.float64).reshape(-1, 3)
    return p @ m[:3, :3].T + m[:3, 3]


def _mesh_triangles(cmd: DrawFile) -> np.ndarray:
    """(n, 3, 3) triangles of ``cmd``'s file (polygons fanned into triangles), transformed."""
    import warnings

    import meshio  # only drawfile* needs it

    try:
        with warnings.catch_warnings():  # meshio's binary-STL size probe overflows on ASCII
            warnings.simplefilter("ignore", RuntimeWarning)
            mesh = meshio.read(cmd.path)
    except Exception as exc:  # meshio raises many types for a bad file
        raise DrawError(f"cannot read mesh file {cmd.path.name}: {exc}") from None
    pts = np.asarray(mesh.points, dtype=np.float64)
    if pts.shape[1] == 2:
        pts = np.column_stack([pts, np.zeros(len(pts))])
    tris = []
    for block in mesh.cells:
        conn = np.asarray(block.data)
        if block.type in ("triangle", "quad", "polygon") and conn.ndim == 2 and conn.shape[1] >= 3:
            for k in range(1, conn.shape[1] - 1):
                tris.append(conn[:, [0, k, k + 1]])
    if not tris:
        raise DrawError(f"mesh file {cmd.path.name} holds no triangles")
    tri = pts[np.concatenate(tris)]
    flat = tri.reshape(-1, 3)
    # GenCase scales, then turns, then moves, whatever the order of the children (v5.0.229:
    # drawmove before or after drawscale/drawrotate places a cube at the same nodes)
    for want in ("scale", "rotate", "move"):
        for op, vec in cmd.steps:
            if op != want:
                continue
            if op == "scale":
                flat = flat * np.asarray(vec)
            elif op == "move":
                flat = flat + np.asarray(vec)
            else:
                # counter-clockwise (unlike <rotate>) about y, then x, then z, in degrees
                # (GenCase v5.0.229: a cube turned angx 30, angy 20, angz 10)
                for ax in (1, 0, 2):
                    if vec[ax]:
                        flat = _apply(_rotation(vec[ax], tuple(np.eye(3)[ax])), flat)
    return flat.reshape(-1, 3, 3)


def _is_axis_aligned(m: np.ndarray) -> bool:
    r = m[:3, :3]
    return bool(np.all(r[~np.eye(3, dtype=bool)] == 0) and np.all(np.diag(r) > 0))


class Drawer:
    """Executes commands on a lattice."""

    def __init__(
        self, lat: Lattice, pointmin: tuple[float, float, float] | None = None,
        pointmax: tuple[float, float, float] | None = None,
    ) -> None:
        self.lat = lat
        self.st = DrawState()
        self.box = None if pointmin is None or pointmax is None else (
            np.asarray(pointmin, dtype=np.float64), np.asarray(pointmax, dtype=np.float64))

    def _check_inside(self, pts: np.ndarray, what: str) -> None:
        """A shape entirely outside the drawing box is an error (it would draw nothing)."""
        if self.box is None:
            return
        lo, hi = self.box
        tol = 0.5 * self.lat.dp
        a, b = pts.min(axis=0), pts.max(axis=0)
        outside = [ax for ax in range(3) if b[ax] < lo[ax] - tol or a[ax] > hi[ax] + tol]
        if outside:
            axes = ", ".join("xyz"[ax] for ax in outside)
            extent = ", ".join(f"{'xyz'[ax]} {a[ax]:g}..{b[ax]:g}" for ax in outside)
            raise DrawError(
                f"{what} lies outside the drawing box pointmin..pointmax along {axes} "
                f"({extent}; box {', '.join(f'{lo[i]:g}..{hi[i]:g}' for i in range(3))})"
                + (" -- a 2-D case draws only on the plane y = pointmin.y"
                   if self.lat.dim == 2 and 1 in outside else ""))

    # -- public ------------------------------------------------------------------------------
    def run(self, commands: list[Command] | tuple[Command, ...]) -> DrawState:
        """Run every command in order; raises :class:`DrawError` with the command's line."""
        for cmd in commands:
            try:
                self._one(cmd)
            except DrawError as exc:
                raise DrawError(f"line {cmd.line}: {exc}") from None
        self._settle_free()
        return self.st

    # -- dispatch ----------------------------------------------------------------------------
    def _one(self, cmd: Command) -> None:
        st = self.st
        if isinstance(cmd, SetMk):
            st.state, st.mk, st.has_mk = _STATE[cmd.kind], cmd.mk, True
        elif isinstance(cmd, SetMkNext):
            if st.has_mk and st.state == _STATE[cmd.kind]:
                if st.mk + cmd.step < 0:
                    raise DrawError(f"setmknext{cmd.kind} next=false below mk{cmd.kind} 0")
                st.mk += cmd.step
            else:
                st.state, st.mk = _STATE[cmd.kind], 0
            st.has_mk = True
        elif isinstance(cmd, SetMkAuto):
            st.auto_mk = cmd.auto
        elif isinstance(cmd, SetBoxLimit):
            st.box_limit = cmd.mode
        elif isinstance(cmd, SetFreeDraw):
            st.free_draw = cmd.auto
        elif isinstance(cmd, SetDrawMode):
            st.mode = cmd.mode
        elif isinstance(cmd, Transform):
            self._transform(cmd)
        elif isinstance(cmd, FillAir):
            self._fill_air(cmd)
        elif isinstance(cmd, ShapeOut):
            st.shapeout = cmd.file
            st.shapes.setdefault(cmd.file, Shapes())
        elif isinstance(cmd, SetActive):
            if cmd.drawpoints is not None:
                st.drawpoints = cmd.drawpoints
            if cmd.reset:  # resetdraw: GenCase's defaults again (solid mode, no mk chosen)
                st.mode, st.has_mk, st.state, st.mk = "solid", False, VOID, 0
        elif not st.drawpoints:
            return  # setactive drawpoints="false": the shape makes no particle
        else:
            if not st.has_mk:
                raise DrawError(f"{type(cmd).__name__} before any setmkfluid/setmkbound/"
                                "setmkvoid")
            if st.free_draw and not isinstance(cmd, (DrawCylinder, DrawPoints, Fill, Redraw)):
                st.warnings.append(f"line {cmd.line}: setfrdrawmode: {type(cmd).__name__} is "
                                   "drawn on the lattice (stepsph places only the cylinders "
                                   "of a 2-D case off it)")
            if isinstance(cmd, DrawBox):
                self._box(cmd)
            elif isinstance(cmd, DrawPolygon):
                self._polygon(cmd)
                self._advance()
            elif isinstance(cmd, DrawLine):
                pts = _apply(st.matrix, cmd.points)
                self._check_inside(pts, "drawline")
                for a, b in zip(pts[:-1], pts[1:], strict=True):
                    self._sel(select_line(self.lat, a, b))
                    self._advance()
                self._shape(pts, "line", np.stack([np.arange(len(pts) - 1),
                                                   np.arange(1, len(pts))], axis=1))
            elif isinstance(cmd, DrawPoints):
                pts = _apply(st.matrix, cmd.points)
                self._check_inside(pts, "drawpoints")
                for p in pts:
                    idx = [self.lat.layer_index(ax, p[ax]) for ax in range(3)]
                    if all(i is not None for i in idx):
                        self.lat.assign(tuple(idx), st.state, st.mk)
                self._shape(pts, "vertex", np.arange(len(pts))[:, None])
            elif isinstance(cmd, DrawPrism):
                self._prism(cmd)
                self._advance()
            elif isinstance(cmd, DrawExtrude):
                self._extrude(cmd)
                self._advance()
            elif isinstance(cmd, Fill):
                self._fill(cmd)
            elif isinstance(cmd, DrawSphere):
                self._sphere(cmd)
                self._advance()
            elif isinstance(cmd, DrawCylinder):
                if not (st.free_draw and self._free_cylinder(cmd)):
                    self._cylinder(cmd)
                self._advance()
            elif isinstance(cmd, Redraw):
                self._redraw(cmd)
            elif isinstance(cmd, DrawFile):
                self._mesh(cmd)
                self._advance()
            else:  # pragma: no cover - parse_commands only yields the types above
                raise DrawError(f"unsupported command {cmd!r}")

    def _transform(self, cmd: Transform) -> None:
        st = self.st
        if cmd.op == "move":
            t = np.eye(4)
            t[:3, 3] = cmd.vec
            st.matrix = st.matrix @ t
        elif cmd.op == "scale":
            st.matrix = st.matrix @ np.diag([*cmd.vec, 1.0])
        elif cmd.op == "rotate":
            # GenCase turns a positive angle clockwise seen from the tip of the axis (v5.0.229:
            # rotate ang=40 about +z takes the x axis to (cos 40, -sin 40, 0))
            rot = _rotation(-cmd.angle, cmd.vec)
            if cmd.center != (0.0, 0.0, 0.0):  # rotateline: about an axis through center
                t, back = np.eye(4), np.eye(4)
                t[:3, 3] = cmd.center
                back[:3, 3] = [-v for v in cmd.center]
                rot = t @ rot @ back
            st.matrix = st.matrix @ rot
        elif cmd.op == "save":
            st.saved = st.matrix.copy()
        elif cmd.op == "load":
            if st.saved is None:
                raise DrawError("matrixload without a matrixsave before it")
            st.matrix = st.saved.copy()
        elif cmd.op == "reset":
            st.matrix = np.eye(4)
        elif cmd.op == "push":
            st.stack.append(st.matrix.copy())
        elif cmd.op == "pop":
            if not st.stack:
                raise DrawError("matrixstack pop without a matching push")
            st.matrix = st.stack.pop()

    # -- helpers -----------------------------------------------------------------------------
    def _advance(self) -> None:
        """``setmknextauto``: the drawing just made moves the mk on by one."""
        if self.st.auto_mk and self.st.state != VOID:
            self.st.mk += 1

    def _sel(self, sel) -> None:
        if sel is not None:
            block, mask = sel
            self.lat.assign_mask(block, mask, self.st.state, self.st.mk)

    def _shape(self, pts: np.ndarray, kind: str, conn: np.ndarray) -> None:
        if self.st.shapeout is not None:
            self.st.shapes[self.st.shapeout].add(pts, kind, conn)

    # -- primitives --------------------------------------------------------------------------
    def _box(self, cmd: DrawBox) -> None:
        for v in cmd.layers:
            self._box_layer(cmd, v * self.lat.dp)

    def _box_layer(self, cmd: DrawBox, grow: float) -> None:
        st, lat = self.st, self.lat
        p0 = np.asarray(cmd.point, dtype=np.float64).copy()
        size = np.asarray(cmd.size, dtype=np.float64).copy()
        if grow:
            # a layer grows the box outwards on the sides of its drawn faces only (every side
            # of a solid box): GenCase v5.0.229, 2-D bottom|left|right 1 x 1 at dp 0.1 with
            # vdp 0,1,2 gives 31 + 35 + 39 nodes
            for f, (ax, side) in _FACE_AXIS.items():
                if cmd.faces and f not in cmd.faces:
                    continue
                if lat.dim == 2 and ax == 1:
                    continue
                size[ax] += grow
                if side == 0:
                    p0[ax] -= grow
        if np.any(size < 0):
            return  # a negative layer larger than the box: nothing left to draw
        corners_local = np.array([[p0[0] + size[0] * (c >> 0 & 1), p0[1] + size[1] * (c >> 1 & 1),
                                   p0[2] + size[2] * (c >> 2 & 1)] for c in range(8)])
        corners = _apply(st.matrix, corners_local)
        self._check_inside(corners, "drawbox")
        hexa = np.array([[0, 1, 3, 2, 4, 5, 7, 6]])
        self._shape(corners, "hexahedron", hexa)
        faces = set(cmd.faces)
        solid = not faces
        if st.mode == "wire":
            edges = set()
            face_list = faces or set(_FACE_AXIS)
            for f in face_list:
                ax, side = _FACE_AXIS[f]
                cs = [c for c in range(8) if (c >> ax & 1) == side]
                # the 4 corners of a face: connect those differing in one bit
                for a in cs:
                    for b in cs:
                        if a < b and bin(a ^ b).count("1") == 1:
                            edges.add((a, b))
            for a, b in sorted(edges):
                self._sel(select_line(lat, corners[a], corners[b]))
            self._advance()
            return
        if st.mode == "face" and solid:
            faces = set(_FACE_AXIS)
            solid = False
        if _is_axis_aligned(st.matrix):
            lo, hi = corners.min(axis=0), corners.max(axis=0)
            ranges = [lat.nearest_range(ax, lo[ax], hi[ax]) for ax in range(3)]
            if solid and st.mode == "solid":
                # solid mode: full minus the surface layer, one node in from each side
                ranges = [lat.inner_range(ax, lo[ax], hi[ax]) for ax in range(3)]
            if solid:
                if all(r1 > r0 for r0, r1 in ranges):
                    lat.assign(tuple(slice(r0, r1) for r0, r1 in ranges), st.state, st.mk)
                self._advance()
                return
            for f in _FACE_ORDER:
                if f not in faces:
                    continue
                ax, side = _FACE_AXIS[f]
                layer = lat.layer_index(ax, hi[ax] if side else lo[ax])
                idx = [slice(r0, r1) for r0, r1 in ranges]
                if layer is not None:
                    idx[ax] = slice(layer, layer + 1)
                    if all(s.stop > s.start for s in idx):
                        lat.assign(tuple(idx), st.state, st.mk)
                self._advance()
            return
        # general (rotated) box: test nodes in the local frame
        inv = np.linalg.inv(st.matrix)
        half = 0.5 * lat.dp
        block = lat.bbox_block(corners, half)
        if block is None:
            return
        pts = lat.block_points(block)
        shape = pts.shape[:-1]
        q = _apply(inv, pts.reshape(-1, 3))
        scale = np.linalg.norm(st.matrix[:3, :3], axis=0)  # world length of local unit axes
        tol = TOL * lat.dp / scale
        lo_l, hi_l = p0, p0 + size
        inside = np.all((q >= lo_l - tol) & (q <= hi_l + tol), axis=1).reshape(shape)
        if solid and st.mode == "solid":
            # GenCase's solid mode of a rotated box is not reproduced (it keeps fewer nodes
            # than these): the nodes inside the box
            self.lat.assign_mask(block, inside, st.state, st.mk)
            self._advance()
            return
        # the faces (all six for a full box): each face a planar quad drawn as two triangles
        # by select_faces; full mode adds the nodes inside (GenCase v5.0.229: a box
        # 1 x 0.3 x 0.2 at dp 0.1 turned 40 degrees about z gives 135 nodes)
        if solid:
            self.lat.assign_mask(block, inside, st.state, st.mk)
        for f in _FACE_ORDER:
            if solid or f in faces:
                ax, side = _FACE_AXIS[f]
                b1, b2 = (1 << a for a in range(3) if a != ax)
                c0 = side << ax
                quad = corners[[c0, c0 | b1, c0 | b1 | b2, c0 | b2]]
                self._sel(select_faces(lat, np.stack([quad[[0, 1, 2]], quad[[0, 2, 3]]])))
                if not solid:
                    self._advance()
        if solid:
            self._advance()

    def _round_shape(self, pts: np.ndarray, radius: float) -> tuple[np.ndarray, float, float]:
        """GenCase's round shapes sit on the lattice: the points go to their nearest nodes (the
        y of a 2-D case kept), the radius to a whole number of dp for the surface layer; the
        solid keeps the radius as given. Returns (points, surface radius, solid radius)."""
        lat = self.lat
        snapped = lat.origin + np.floor((pts - lat.origin) / lat.dp + 0.5) * lat.dp
        if lat.dim == 2:
            snapped[:, 1] = pts[:, 1]
        return snapped, math.floor(radius / lat.dp + 0.5) * lat.dp, radius

    def _sphere(self, cmd: DrawSphere) -> None:
        """Ball (solid: ``|p - c| <= r``), its surface layer (face: ``| |p - c| - R | < 0.6
        dp``) or both (full: ``|p - c| < R + 0.6 dp``), with the centre ``c`` on its nearest
        node and ``R`` the radius rounded to whole dp (GenCase v5.0.229: centre 0.509, radius
        0.486 at dp 0.02 gives 8810 face, 62525 full and 60245 solid nodes)."""
        lat = self.lat
        c0 = _apply(self.st.matrix, [cmd.center])[0]
        scale = float(np.cbrt(abs(np.linalg.det(self.st.matrix[:3, :3]))))
        self._check_inside(np.stack([c0 - cmd.radius * scale, c0 + cmd.radius * scale]),
                           "drawsphere")
        cs, rad, solid_rad = self._round_shape(c0[None, :], cmd.radius * scale)
        c = cs[0]
        reach = LINE_REACH * lat.dp
        ext = max(rad, solid_rad) + reach
        block = lat.bbox_block(np.stack([c - ext, c + ext]), 0.0)
        if block is None:
            return
        d = np.linalg.norm(lat.block_points(block) - c, axis=-1)
        if self.st.mode == "face":
            mask = np.abs(d - rad) < reach
        elif self.st.mode == "full":
            mask = (d < rad + reach) | (d <= solid_rad * (1 + TOL))
        else:
            mask = d <= solid_rad * (1 + TOL)
        lat.assign_mask(block, mask, self.st.state, self.st.mk)

    def _cylinder(self, cmd: DrawCylinder) -> None:
        """Solid cylinder (full/solid, nothing masked) or its faces, with the axis ends on their
        nearest nodes and the radius R rounded to whole dp for the surfaces, as
        :meth:`_sphere`: the side is the layer ``|radial - R| < 0.6 dp`` between the ends, a
        cap the disc ``radial <= radius`` within 0.6 dp of its end plane; full mode is the
        solid and its surface layer (GenCase v5.0.229: radius 5 dp, length 10 dp gives 1067
        full, 518 face nodes and 457 without the bottom)."""
        lat = self.lat
        ends0 = _apply(self.st.matrix, [cmd.p1, cmd.p2])
        scale = float(np.linalg.norm(self.st.matrix[:3, 0]))
        r0 = cmd.radius * scale
        self._check_inside(np.concatenate([ends0 - r0, ends0 + r0]), "drawcylinder")
        (p1, p2), rad, solid_rad = self._round_shape(ends0, r0)
        axis = p2 - p1
        length = float(np.linalg.norm(axis))
        if length == 0:
            raise DrawError("drawcylinder: the two points coincide")
        ea = axis / length
        reach = LINE_REACH * lat.dp
        ext = max(rad, solid_rad) + reach
        block = lat.bbox_block(np.stack([p1 - ext, p1 + ext, p2 - ext, p2 + ext]), 0.0)
        if block is None:
            return
        q = lat.block_points(block) - p1
        t = q @ ea
        radial = np.linalg.norm(q - t[..., None] * ea, axis=-1)
        along = (t >= 0) & (t <= length)
        solid = self.st.mode in ("full", "solid") and len(cmd.faces) == 3
        mask = np.zeros(t.shape, dtype=bool)
        if solid:
            mask |= along & (radial <= solid_rad * (1 + TOL))
            if self.st.mode == "solid":
                lat.assign_mask(block, mask, self.st.state, self.st.mk)
                return
        if solid or "side" in cmd.faces:
            mask |= along & (np.abs(radial - rad) < reach)
        for face, t0 in (("bottom", 0.0), ("top", length)):
            if solid or face in cmd.faces:
                mask |= (np.abs(t - t0) < reach) & (radial <= solid_rad * (1 + TOL))
        lat.assign_mask(block, mask, self.st.state, self.st.mk)

    def _free_cylinder(self, cmd: DrawCylinder) -> bool:
        """Free drawing of a cylinder across a 2-D case (its axis along y): concentric rings
        off the lattice, as GenCase (v5.0.229, DualSPHysics' Turek-Hron cases): ``N`` = the
        radius in whole dp, ring ``k = 1..N`` (face mode: ``N`` only, solid mode ``1..N-1``)
        of radius ``R k / N`` with ``ceil(2 pi rho / dp)`` particles, the first on +z of the
        centre, none at the centre; the lattice particles within :data:`FREE_CLEARANCE` dp
        of them are removed. False (nothing drawn)
        for any other cylinder, which is then drawn on the lattice."""
        lat, st = self.lat, self.st
        p1, p2 = _apply(st.matrix, [cmd.p1, cmd.p2])
        axis = p2 - p1
        if lat.dim != 2 or np.linalg.norm(axis[[0, 2]]) > TOL * lat.dp or axis[1] == 0:
            st.warnings.append(f"line {cmd.line}: setfrdrawmode: only a 2-D cylinder along y "
                               "is drawn off the lattice; this one is drawn on it")
            return False
        rad = cmd.radius * float(np.linalg.norm(st.matrix[:3, 0]))
        n_rings = int(math.floor(rad / lat.dp + 0.5))
        first = n_rings if st.mode == "face" else 1
        last = n_rings - 1 if st.mode == "solid" else n_rings
        pts = []
        for k in range(max(first, 1), last + 1):
            rho = rad * k / n_rings
            count = math.ceil(2 * math.pi * rho / lat.dp - 1e-9)
            ang = math.pi / 2 + 2 * math.pi * np.arange(count) / count
            pts.append(np.stack([p1[0] + rho * np.cos(ang), np.full(count, lat.origin[1]),
                                 p1[2] + rho * np.sin(ang)], axis=1))
        if not pts:
            return True
        free = np.concatenate(pts)
        self._check_inside(free, "drawcylinder")
        near = self._near_free(free)
        if near is not None:
            block, mask = near
            lat.assign_mask(block, mask, VOID, 0)
        st.free.append(FreeParticles(free, st.state, st.mk))
        return True

    def _near_free(self, free: np.ndarray):
        """(block, mask) of the lattice nodes within :data:`FREE_CLEARANCE` dp of ``free``."""
        from scipy.spatial import cKDTree  # only free drawing needs it

        lat = self.lat
        reach = FREE_CLEARANCE * lat.dp
        block = lat.bbox_block(free, reach)
        if block is None:
            return None
        p = lat.block_points(block)
        d, _ = cKDTree(free).query(p.reshape(-1, 3), distance_upper_bound=reach)
        return block, (d < reach).reshape(p.shape[:-1])

    def _settle_free(self) -> None:
        """Free particles within :data:`FREE_CLEARANCE` dp of a lattice particle drawn after
        them give way (the nodes near them were cleared when they were drawn)."""
        if not self.st.free:
            return
        from scipy.spatial import cKDTree

        lat = self.lat
        reach = FREE_CLEARANCE * lat.dp
        for group in self.st.free:
            block = lat.bbox_block(group.pos, reach)
            if block is None:
                continue
            taken = lat.state[block] != VOID
            if not taken.any():
                continue
            nodes = lat.block_points(block)[taken]
            d, _ = cKDTree(nodes).query(group.pos, distance_upper_bound=reach)
            group.pos = group.pos[~(d < reach)]

    def _mesh(self, cmd: DrawFile) -> None:
        """Triangles of a mesh file as faces (:func:`~xmlcase.lattice.select_faces`; a closed
        cube 0.02..0.52 at dp 0.1 gives the 6 x 6 x 6 shell, 152 nodes; GenCase v5.0.229)."""
        tri = _mesh_triangles(cmd)
        tri = _apply(self.st.matrix, tri.reshape(-1, 3)).reshape(-1, 3, 3)
        self._check_inside(tri.reshape(-1, 3), cmd.path.name)
        self._sel(select_faces(self.lat, tri))

    def _redraw(self, cmd: Redraw) -> None:
        """Nodes already drawn (of the target kind/mk, in the box, next to the border) take
        the current kind and mk."""
        lat = self.lat
        region = (slice(0, lat.shape[0]), slice(0, lat.shape[1]), slice(0, lat.shape[2]))
        if cmd.box is not None:
            # the box's inner nodes (GenCase v5.0.229: redrawbox 0..1 x 0..0.5 at dp 0.1 takes
            # x 0.1..0.9, z 0.1..0.4)
            p0 = np.asarray(cmd.box[0], dtype=np.float64)
            corners = _apply(self.st.matrix, [p0, p0 + np.asarray(cmd.box[1])])
            lo, hi = corners.min(axis=0), corners.max(axis=0)
            region = tuple(slice(*lat.inner_range(ax, lo[ax], hi[ax])) for ax in range(3))
        kind, mk = cmd.target
        sub_s, sub_m = lat.state[region], lat.mk[region]
        if kind is None:
            # <redraw/> takes every node; <redrawbox> without mk only the void ones
            # (GenCase v5.0.229)
            target = np.ones(sub_s.shape, dtype=bool) if cmd.box is None else sub_s == VOID
        else:
            target = sub_s == _STATE[kind]
        if mk is not None:
            target &= sub_m == mk
        if cmd.near is None:
            lat.assign_mask(region, target, self.st.state, self.st.mk)
            return
        from scipy import ndimage  # imported here: only redrawnear needs it

        times, bkind, bmk = cmd.near
        struct = ndimage.generate_binary_structure(3, 3)
        for _ in range(times):
            # the border is read afresh: redrawn nodes extend it only when they match it
            border = sub_s == _STATE[bkind]
            if bmk is not None:
                border &= sub_m == bmk
            grow = ndimage.binary_dilation(border, structure=struct) & target
            if not grow.any():
                break
            lat.assign_mask(region, grow, self.st.state, self.st.mk)
            target &= ~grow

    def _polygon(self, cmd: DrawPolygon) -> None:
        pts = _apply(self.st.matrix, cmd.points)
        self._check_inside(pts, "drawpolygon")
        n = len(pts)
        tri = np.array([[0, i, i + 1] for i in range(1, n - 1)])
        self._shape(pts, "triangle", tri)
        if self.st.mode == "wire":
            for i in range(n):
                self._sel(select_line(self.lat, pts[i], pts[(i + 1) % n]))
            return
        # GenCase's polygon: a face (corners snapped, nodes within 0.6 dp; in a 2-D case the
        # area on the plane)
        self._sel(select_faces(self.lat, polys=[pts]))

    def _prism(self, cmd: DrawPrism) -> None:
        pts = _apply(self.st.matrix, cmd.points)
        self._check_inside(pts, "drawprism")
        m = len(pts) // 2
        base, top = pts[:m], pts[m:]
        vec = top[0] - base[0]
        if not np.allclose(top - base, vec, atol=TOL * self.lat.dp * 10):
            raise DrawError("drawprism: only prisms whose top polygon is the base polygon "
                            "translated are supported")
        quads = [[k, (k + 1) % m, m + (k + 1) % m, m + k] for k in range(m)]
        tris = [[0, i, i + 1] for i in range(1, m - 1)]
        tris += [[m, m + i, m + i + 1] for i in range(1, m - 1)]
        tris += [[q[0], q[1], q[2]] for q in quads] + [[q[0], q[2], q[3]] for q in quads]
        self._shape(pts, "triangle", np.array(tris))
        if self.st.mode == "wire":
            for k in range(m):
                for a, b in ((k, (k + 1) % m), (m + k, m + (k + 1) % m), (k, m + k)):
                    self._sel(select_line(self.lat, pts[a], pts[b]))
            return
        self._swept(pts, vec, cmd.mask, can_fill=True)

    def _swept(self, pts: np.ndarray, vec: np.ndarray, mask: frozenset[int] | set[int],
               can_fill: bool) -> None:
        """The prism of base ``pts[:m]`` and top ``pts[m:]`` (the base moved by ``vec``):
        its faces not in ``mask`` (1 base, 2 top, 3 + k the side of base edge k), and, when
        nothing is masked and ``can_fill``, in full/solid mode the inside."""
        m = len(pts) // 2
        base, top = pts[:m], pts[m:]
        quads = [[k, (k + 1) % m, m + (k + 1) % m, m + k] for k in range(m)]
        solid = can_fill and self.st.mode in ("full", "solid") and not mask
        inside = None
        if solid and float(vec @ polygon_frame(base)[1]) > 0:
            inside = select_prism_inside(self.lat, base, vec)
        if solid and self.st.mode == "solid":
            # solid mode: the nodes strictly inside (GenCase v5.0.229: the prism of the right
            # triangle 0..1 in x-y, z 0..1, at dp 0.1 gives 9 x 36 = 324 nodes)
            if inside is not None:
                tri = []
                for q in quads:
                    tri += [[q[0], q[1], q[2]], [q[0], q[2], q[3]]]
                on = select_faces(self.lat, pts[np.array(tri)], [base, top],
                                  reach=TOL * self.lat.dp, snap=False)
                block, mask = inside
                if on is not None:
                    full = np.zeros(self.lat.shape, dtype=bool)
                    full[on[0]] = on[1]
                    mask = mask & ~full[block]
                self._sel((block, mask))
            return
        self._sel(inside)
        # the faces not masked (all of them around a full prism): GenCase's planar faces,
        # corners on their nearest nodes and the nodes within 0.6 dp (select_faces)
        keep = []
        for k, q in enumerate(quads):
            if k + 3 not in mask:
                keep += [[q[0], q[1], q[2]], [q[0], q[2], q[3]]]
        caps = [poly for f, poly in ((1, base), (2, top)) if f not in mask]
        self._sel(select_faces(self.lat, pts[np.array(keep, dtype=int).reshape(-1, 3)], caps))

    def _extrude(self, cmd: DrawExtrude) -> None:
        pts = _apply(self.st.matrix, cmd.points)
        vec = self.st.matrix[:3, :3] @ np.asarray(cmd.extrude, dtype=np.float64)
        if np.linalg.norm(vec) == 0:
            raise DrawError("drawextrude: zero extrusion vector")
        m = len(pts)
        allp = np.concatenate([pts, pts + vec])
        self._check_inside(allp, "drawextrude")
        nedge = m if cmd.closed else m - 1
        quads = [[k, (k + 1) % m, m + (k + 1) % m, m + k] for k in range(nedge)]
        self._shape(allp, "quad", np.array(quads))
        if self.st.mode == "wire":
            for k in range(nedge):
                for a, b in ((k, (k + 1) % m), (m + k, m + (k + 1) % m)):
                    self._sel(select_line(self.lat, allp[a], allp[b]))
            for k in range(m):
                self._sel(select_line(self.lat, allp[k], allp[m + k]))
            return
        # GenCase draws an extrusion as the prism of its outline: an open outline its sides
        # alone (v5.0.229: a 3-point profile swept 0.5 dp ... see test_gencase_drawing)
        mask = {1, 2} if cmd.closed else {1, 2, 3 + m - 1}
        self._swept(allp, vec, mask, can_fill=False)

    def _fill_air(self, cmd: FillAir) -> None:
        lat = self.lat
        region = (slice(0, lat.shape[0]), slice(0, lat.shape[1]), slice(0, lat.shape[2]))
        if cmd.box is not None:
            if not _is_axis_aligned(self.st.matrix):
                raise DrawError("fillair box under a rotation is not supported")
            p0 = np.asarray(cmd.box[0], dtype=np.float64)
            corners = _apply(self.st.matrix, [p0, p0 + np.asarray(cmd.box[1])])
            self._check_inside(corners, "fillair box")
            lo, hi = corners.min(axis=0), corners.max(axis=0)
            region = tuple(slice(*lat.index_range(ax, lo[ax], hi[ax])) for ax in range(3))
        sub = lat.state[region]
        lat.assign_mask(region, sub == VOID, FLUID, cmd.mk)

    def _fill(self, cmd: Fill) -> None:
        st, lat = self.st, self.lat
        if "border" in cmd.modes:
            raise DrawError("modefill 'border' is not supported by stepsph gencase "
                            "(use void, fluid or bound)")
        seed = _apply(st.matrix, [cmd.seed])[0]
        sidx = [lat.layer_index(ax, seed[ax]) for ax in range(3)]
        if any(i is None for i in sidx):
            raise DrawError(f"fill seed point {tuple(float(v) for v in seed)} lies outside "
                            "the drawing box pointmin..pointmax")
        region = (slice(0, lat.shape[0]), slice(0, lat.shape[1]), slice(0, lat.shape[2]))
        if cmd.box is not None:
            if not _is_axis_aligned(st.matrix):
                raise DrawError("fillbox under a rotation is not supported")
            p0 = np.asarray(cmd.box[0], dtype=np.float64)
            corners = _apply(st.matrix, [p0, p0 + np.asarray(cmd.box[1])])
            lo, hi = corners.min(axis=0), corners.max(axis=0)
            pick = lat.inner_range if st.box_limit == "inner" else lat.nearest_range
            region = tuple(slice(*pick(ax, lo[ax], hi[ax])) for ax in range(3))
            if not all(region[ax].start <= sidx[ax] < region[ax].stop for ax in range(3)):
                # GenCase fills nothing (a seed on the box's limit with setboxlimitmode inner)
                st.warnings.append(f"line {cmd.line}: the fillbox seed point "
                                   f"{tuple(float(v) for v in seed)} is not inside its box: "
                                   "nothing filled")
                return
        codes = [_STATE[m] for m in cmd.modes]
        sub = lat.state[region]
        passable = np.isin(sub, codes)
        local_seed = tuple(sidx[ax] - region[ax].start for ax in range(3))
        if not passable[local_seed]:
            return  # the seed sits on a node the fill may not replace: nothing to fill
        from scipy import ndimage  # imported here: costs 0.3 s, only fills need it

        labels, _ = ndimage.label(passable, structure=ndimage.generate_binary_structure(3, 1))
        mask = labels == labels[local_seed]
        lat.assign_mask(region, mask, st.state, st.mk)
        if cmd.box is None:
            axes = [0, 2] if lat.dim == 2 else [0, 1, 2]
            hit = [f"{'xyz'[ax]}{'min' if end == 0 else 'max'}" for ax in axes
                   for end in (0, -1) if np.take(mask, end, axis=ax).any()]
            if hit:
                st.warnings.append(
                    f"line {cmd.line}: the fill from {tuple(float(v) for v in seed)} reached "
                    f"the drawing box limits ({', '.join(hit)}): the drawing may leak")
