"""The particle lattice and the drawing primitives of gencase (vectorised numpy).

Particles sit on the nodes ``origin + (i, j, k) dp`` inside the drawing box ``pointmin..pointmax``
(the lattice origin is ``pointref``, else ``pointmin``, as in GenCase; 2-D cases have the single
plane ``y = pointmin.y``). Each node holds a state (void, bound or fluid) and an mk; every drawing
overwrites the nodes it selects, so **the later drawing wins** where drawings overlap, as in
DualSPHysics' GenCase.

Node selection rules (GenCase v5.0.229's, measured node by node; docs/gencase-rules.md):

* axis-aligned boxes: corners to the nearest node (full), one node in (solid), faces on the
  nearest layer;
* lines and turned or sloped faces (polygons, prism and box faces, mesh triangles): the corners
  go to their nearest nodes, then the nodes within 0.6 dp (:data:`LINE_REACH`) are taken;
* solids of turned boxes and prisms: the nodes inside or on the shape (tolerance 1e-6 dp).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

VOID = 0
BOUND = 1
FLUID = 2

Vec3 = tuple[float, float, float]
TOL = 1e-6  # relative to dp


class DrawError(ValueError):
    """A drawing command cannot be carried out (message names the problem)."""


@dataclass
class Lattice:
    """The node grid of a case: state and mk per node."""

    dp: float
    origin: np.ndarray  # (3,)
    lo: np.ndarray  # (3,) int, first node index per axis
    shape: tuple[int, int, int]
    dim: int
    state: np.ndarray = field(init=False)
    mk: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        self.state = np.zeros(self.shape, dtype=np.uint8)
        self.mk = np.zeros(self.shape, dtype=np.uint16)

    @classmethod
    def from_box(
        cls, dp: float, pointmin: Vec3, pointmax: Vec3, origin: Vec3 | None, dim: int
    ) -> Lattice:
        """Lattice of the nodes inside ``pointmin..pointmax``."""
        o = np.array(origin if origin is not None else pointmin, dtype=np.float64)
        if dim == 2:
            o[1] = pointmin[1]
        pmin = np.asarray(pointmin, dtype=np.float64)
        pmax = np.asarray(pointmax, dtype=np.float64)
        lo = np.ceil((pmin - o) / dp - TOL).astype(np.int64)
        hi = np.floor((pmax - o) / dp + TOL).astype(np.int64)
        if origin is None:
            # GenCase's drawing box holds floor((pmax - pmin) / dp) nodes per axis: the node
            # on (or just below) pointmax is not part of it (3-D dam break, dp 0.0085:
            # x -0.05..2 gives 241 nodes, not 242; GenCase v5.0.229)
            hi = lo + np.maximum(np.floor((pmax - pmin) / dp + TOL).astype(np.int64) - 1, 0)
        if dim == 2:
            lo[1] = hi[1] = 0
        shape = tuple(int(v) for v in np.maximum(hi - lo + 1, 0))
        if min(shape) <= 0:
            raise DrawError("the drawing box pointmin..pointmax holds no lattice node")
        return cls(dp=dp, origin=o, lo=lo, shape=shape, dim=dim)  # type: ignore[arg-type]

    # -- coordinates -------------------------------------------------------------------------
    def axis_coords(self, axis: int) -> np.ndarray:
        """World coordinates of the nodes along ``axis``."""
        return self.origin[axis] + (self.lo[axis] + np.arange(self.shape[axis])) * self.dp

    def index_range(self, axis: int, a: float, b: float) -> tuple[int, int]:
        """Node slice ``[i0, i1)`` along ``axis`` of the closed interval ``[a, b]``."""
        t = TOL
        i0 = math.ceil((a - self.origin[axis]) / self.dp - t) - self.lo[axis]
        i1 = math.floor((b - self.origin[axis]) / self.dp + t) - self.lo[axis] + 1
        return max(i0, 0), min(i1, self.shape[axis])

    def nearest_range(self, axis: int, a: float, b: float) -> tuple[int, int]:
        """Node slice ``[i0, i1)`` from the node nearest ``a`` to the node nearest ``b``.

        GenCase places a drawn box on the lattice by rounding its corners to the nearest node,
        so a box edge 0.06 dp short of a node row still takes that row (the obstacle of
        DualSPHysics' 3-D dam break: face y 0.24-0.36 at dp 0.0085 gets the 15 rows
        y 0.239-0.358).
        """
        i0 = math.floor((a - self.origin[axis]) / self.dp + 0.5) - self.lo[axis]
        i1 = math.floor((b - self.origin[axis]) / self.dp + 0.5) - self.lo[axis] + 1
        return max(i0, 0), min(i1, self.shape[axis])

    def inner_range(self, axis: int, a: float, b: float) -> tuple[int, int]:
        """:meth:`nearest_range` less its first and last node (a single-node axis, the y of a
        2-D case, is kept): the nodes strictly inside a box, as GenCase's solid draw mode,
        ``fillbox`` and ``redrawbox`` take them (GenCase v5.0.229: fillbox z 0..0.5 at dp
        0.125 fills 0.125..0.375; a top ``-1 + 1.66`` leaves the row 0.66 empty)."""
        i0, i1 = self.nearest_range(axis, a, b)
        if self.shape[axis] == 1 and self.dim == 2:
            return i0, i1
        return max(i0 + 1, 0), min(i1 - 1, self.shape[axis])

    def layer_index(self, axis: int, c: float) -> int | None:
        """The node layer along ``axis`` with ``-dp/2 <= node - c < dp/2`` (None if outside)."""
        i = math.floor((c - self.origin[axis]) / self.dp + 0.5 + TOL) - self.lo[axis]
        return int(i) if 0 <= i < self.shape[axis] else None

    def bbox_block(self, pts: np.ndarray, pad: float) -> tuple[slice, slice, slice] | None:
        """Index block covering the world-space bounding box of ``pts`` grown by ``pad``."""
        a = pts.min(axis=0) - pad
        b = pts.max(axis=0) + pad
        out = []
        for ax in range(3):
            i0, i1 = self.index_range(ax, a[ax], b[ax])
            if i1 <= i0:
                return None
            out.append(slice(i0, i1))
        return tuple(out)  # type: ignore[return-value]

    def block_points(self, block: tuple[slice, slice, slice]) -> np.ndarray:
        """World coordinates (..., 3) of the nodes of ``block``."""
        xs = [self.axis_coords(ax)[block[ax]] for ax in range(3)]
        gx, gy, gz = np.meshgrid(*xs, indexing="ij")
        return np.stack([gx, gy, gz], axis=-1)

    # -- assignment --------------------------------------------------------------------------
    def assign(self, index, state: int, mk: int) -> None:
        """Set ``state`` and ``mk`` at ``index`` (slices, masks or fancy index)."""
        self.state[index] = state
        self.mk[index] = mk if state != VOID else 0

    def assign_mask(self, block: tuple[slice, slice, slice], mask: np.ndarray, state: int,
                    mk: int) -> int:
        """Set the nodes of ``block`` where ``mask``; returns how many."""
        sub_s = self.state[block]
        sub_m = self.mk[block]
        sub_s[mask] = state
        sub_m[mask] = mk if state != VOID else 0
        return int(np.count_nonzero(mask))


# --------------------------------------------------------------------------------------------
# geometry helpers
# --------------------------------------------------------------------------------------------


def polygon_frame(pts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Origin, unit normal and in-plane axes (u, v) of a planar polygon (Newell's normal)."""
    n = np.zeros(3)
    for i in range(len(pts)):
        a, b = pts[i], pts[(i + 1) % len(pts)]
        n += np.array([(a[1] - b[1]) * (a[2] + b[2]), (a[2] - b[2]) * (a[0] + b[0]),
                       (a[0] - b[0]) * (a[1] + b[1])])
    norm = np.linalg.norm(n)
    if norm == 0:
        raise DrawError("polygon points are collinear (no area)")
    n /= norm
    ref = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 0.0, 1.0])
    u = np.cross(n, ref)
    u /= np.linalg.norm(u)
    v = np.cross(n, u)
    return pts[0], n, u, v


def points_in_polygon(q: np.ndarray, poly: np.ndarray, tol: float) -> np.ndarray:
    """Even-odd point-in-polygon test for 2-D points ``q`` (m, 2); points within ``tol`` of an
    edge count as inside (closed polygon)."""
    x, y = q[:, 0], q[:, 1]
    inside = np.zeros(len(q), dtype=bool)
    near = np.zeros(len(q), dtype=bool)
    n = len(poly)
    for i in range(n):
        x1, y1 = poly[i]
        x2, y2 = poly[(i + 1) % n]
        crosses = (y1 > y) != (y2 > y)
        with np.errstate(divide="ignore", invalid="ignore"):
            xint = x1 + (y - y1) * (x2 - x1) / (y2 - y1)
        inside ^= crosses & (x < xint)
        near |= segment_distance(q, np.array([x1, y1]), np.array([x2, y2])) <= tol
    return inside | near


def segment_distance(q: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance of points ``q`` (m, d) to the segment ``a``-``b``."""
    ab = b - a
    den = float(ab @ ab)
    if den == 0:
        return np.linalg.norm(q - a, axis=1)
    t = np.clip((q - a) @ ab / den, 0.0, 1.0)
    return np.linalg.norm(q - (a + t[:, None] * ab), axis=1)


#: A drawn line takes the nodes within this many dp of it (GenCase v5.0.229: lines of 0.01 dp
#: steps of slope keep every node at distance <= 0.598 dp and none at >= 0.602 dp, 2-D and 3-D)
LINE_REACH = 0.6


def select_line(lat: Lattice, a: np.ndarray, b: np.ndarray):
    """(block, mask) of the digital line ``a``-``b``, as GenCase draws it: both ends go to their
    nearest node, then every node within :data:`LINE_REACH` dp of the segment between those
    nodes is taken (GenCase v5.0.229: ``(0, 0)-(1, 0.37)`` at dp 0.1 gives the 15 nodes of the
    line to ``(1, 0.4)``)."""
    ends = snap_to_nodes(lat, np.stack([a, b]))
    reach = LINE_REACH * lat.dp
    block = lat.bbox_block(ends, reach)
    if block is None:
        return None
    p = lat.block_points(block)
    d = segment_distance(p.reshape(-1, 3), ends[0], ends[1]).reshape(p.shape[:-1])
    return block, d < reach


def snap_to_nodes(lat: Lattice, pts: np.ndarray, *, keep_y: bool = False) -> np.ndarray:
    """``pts`` (m, 3) moved to their nearest lattice nodes: in a 2-D case onto its plane, or
    with ``keep_y`` keeping their y (faces that cross the plane)."""
    pts = np.asarray(pts, dtype=np.float64)
    out = lat.origin + np.floor((pts - lat.origin) / lat.dp + 0.5) * lat.dp
    if lat.dim == 2:
        out[:, 1] = pts[:, 1] if keep_y else lat.origin[1]
    return out


def triangle_distance(q: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Distance of points ``q`` (m, 3) to the triangle ``a b c`` (its plane where the foot lies
    inside it, else its nearest edge)."""
    n = np.cross(b - a, c - a)
    area2 = float(n @ n)
    edges = np.min([segment_distance(q, a, b), segment_distance(q, b, c),
                    segment_distance(q, c, a)], axis=0)
    if area2 == 0:
        return edges
    rel = q - a
    d = rel @ n / math.sqrt(area2)
    # barycentric signs of the foot of each point: inside when all three agree with n
    s1 = np.cross(b - a, rel) @ n
    s2 = np.cross(c - b, q - b) @ n
    s3 = np.cross(a - c, q - c) @ n
    inside = (s1 >= 0) & (s2 >= 0) & (s3 >= 0)
    return np.where(inside, np.abs(d), edges)


def select_faces(lat: Lattice, tri: np.ndarray = (), polys: list[np.ndarray] = (), *,
                 reach: float | None = None, snap: bool = True):
    """(block, mask) of planar faces, as GenCase draws the faces of turned boxes, prisms and
    mesh files: the corners go to their nearest nodes, then every node within
    :data:`LINE_REACH` dp of a face's plane whose foot lies within that reach of the face is
    taken (GenCase v5.0.229: the side faces of a box 0.05 x 0.21 turned 40 degrees
    about z at dp 0.005 are the digital lines of :func:`select_line` on every layer, 120 nodes
    each). ``tri`` holds triangles (n, 3, 3), ``polys`` planar polygons (m, 3) taken whole (a
    fan of triangles would cover the outside of a concave one). Zero-area faces draw nothing;
    in a 2-D case a face parallel to the plane is drawn only on it. ``reach`` (world units)
    and ``snap=False`` select the nodes on the faces as given instead."""
    tri = np.asarray(tri, dtype=np.float64).reshape(-1, 3, 3)
    faces = [t for t in tri] + [np.asarray(p, dtype=np.float64) for p in polys]
    if snap:
        faces = [snap_to_nodes(lat, f, keep_y=True) for f in faces]
    if reach is None:
        reach = LINE_REACH * lat.dp
    if not faces:
        return None
    block = lat.bbox_block(np.concatenate(faces), reach)
    if block is None:
        return None
    p = lat.block_points(block)
    q = p.reshape(-1, 3)
    mask = np.zeros(len(q), dtype=bool)
    for f in faces:
        try:
            o, n, u, v = polygon_frame(f)
        except DrawError:
            continue  # zero area: GenCase draws nothing
        if lat.dim == 2 and abs(n[1]) > 1 - 1e-9 and abs(f[0, 1] - lat.origin[1]) > TOL * lat.dp:
            continue
        if len(f) == 3:
            # a slab: within reach of the plane, the foot within reach of the triangle in its
            # plane (GenCase v5.0.229: a cube turned 30, 20, 10 degrees drawn from an STL
            # file); the distance to the triangle as well, computed so that nodes at exactly
            # 0.6 dp fall as GenCase's did in the cases measured (turned boxes)
            dn = (q - f[0]) @ n
            foot = q - dn[:, None] * n
            mask |= (triangle_distance(q, *f) < reach) | (
                (np.abs(dn) < reach) & (triangle_distance(foot, *f) < reach))
            continue
        rel = q - o
        near = np.abs(rel @ n) < reach
        idx = np.nonzero(near)[0]
        poly2 = np.stack([(f - o) @ u, (f - o) @ v], axis=1)
        inside = np.zeros(len(q), dtype=bool)
        inside[idx] = points_in_polygon(np.stack([rel[idx] @ u, rel[idx] @ v], axis=1), poly2,
                                        0.0)
        for k in range(len(f)):
            inside |= segment_distance(q, f[k], f[(k + 1) % len(f)]) < reach
        mask |= inside
    return block, mask.reshape(p.shape[:-1])


def select_prism_inside(lat: Lattice, base: np.ndarray, vec: np.ndarray):
    """(block, mask) of the nodes inside or on the prism of the planar polygon ``base`` swept
    along ``vec`` (not parallel to it)."""
    o, n, u, v = polygon_frame(base)
    vn = float(vec @ n)
    if abs(vn) < 1e-12 * float(np.linalg.norm(vec)):
        raise DrawError("a solid prism needs a sweep not parallel to its base")
    block = lat.bbox_block(np.concatenate([base, base + vec]), 0.5 * lat.dp)
    if block is None:
        return None
    shape = tuple(s.stop - s.start for s in block)
    p = lat.block_points(block).reshape(-1, 3)
    t = ((p - o) @ n) / vn  # sweep parameter 0..1
    q3 = p - o - t[:, None] * vec
    poly2 = np.stack([(base - o) @ u, (base - o) @ v], axis=1)
    idx = np.nonzero((t >= -TOL) & (t <= 1 + TOL))[0]
    mask = np.zeros(len(p), dtype=bool)
    mask[idx] = points_in_polygon(np.stack([q3[idx] @ u, q3[idx] @ v], axis=1), poly2,
                                  TOL * lat.dp)
    return block, mask.reshape(shape)
