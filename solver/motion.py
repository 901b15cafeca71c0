"""Prescribed motion of boundary particles (``<motion>``, ptype 2), as a function of time.

DualSPHysics (``JSphCpu::RunMotion``, 5.4) moves the particles of every moving object once per
step, after the integrator update: each particle by the object's rigid displacement over
``[t, t + dt]`` and its velocity set to that displacement over ``dt``::

    r^{n+1} = D_n r^n,   v^{n+1} = (r^{n+1} - r^n) / dt,   D_n = C(t + dt) C(t)^{-1}

where ``C(t)`` is the object's rigid transform from its position at t = 0. The dynamic boundary
condition then sees the walls' velocity through ``v_ij`` in the continuity and viscous terms
(Crespo et al. 2007; the pair kernel takes every non-fluid particle as a boundary and uses
``vel[j]``), and the integrators leave the positions and velocities of non-fluid particles
alone (they only evolve boundary density).

``C(t)`` is evaluated in closed form from the movement definitions (``xmlcase.motion``), not
accumulated step by step, so a restart at any time continues the same motion: each object's
``begin`` starts a chain of movements linked by ``next``; each movement over its local time
``tau`` is (angles in radians; ``Rot(a)`` the rotation by ``a`` about the movement's axis in
DualSPHysics' sense, ``xmlcase.motion``)

* ``mvrect``: ``Trans(v tau)``; ``mvrectace``: ``Trans(v0 tau + a tau^2 / 2)``;
* ``mvrot``: ``Rot(w tau)``; ``mvrotace``: ``Rot(w0 tau + alpha tau^2 / 2)``;
* ``mvcir``/``mvcirace``/``mvcirsinu``: ``Trans(Rot(b + theta(tau)) p - Rot(b) p)`` for the
  point ``p`` = ``ref`` (the object translates without turning; ``b`` is the angle the point
  has turned in earlier passes of the movement);
* ``mvrectsinu``: ``Trans(A_k (sin(phi_k + 2 pi f_k tau) - sin phi_k))`` per axis ``k``;
  ``mvrotsinu``: ``Rot(A (sin(phi + 2 pi f tau) - sin phi))``;
* ``mvrectfile``/``mvrotfile``: the file's position (angle) at ``t0 + tau`` minus that at its
  first time ``t0``, linear between rows and held after the last;
* ``wait``: nothing,

with ``v0``, ``w0`` and ``phi`` the movement's own (``velini``, ``phase``) or, when it gives
none, the ones the previous movement of the chain ended with (``JMotionMovActive::NextMov``).
A chain's transform is the product of its movements' transforms in time order; an object's is
the product of its chains'; a nested object's is its parent's times its own (its axes and
points move with the parent; DualSPHysics keeps the direction of a nested object's
translations fixed in space, which differs from this only when a parent turns).

In 2-D (x-z plane) positions are taken at ``y = data2d_posy`` and ``y`` is dropped afterwards,
as DualSPHysics does for rotations of 2-D cases.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from xmlcase.motion import Motion, MotionObject, Movement

TWO_PI = 2.0 * math.pi
IDENTITY = np.eye(4)


def translation(d) -> np.ndarray:
    """4x4 matrix of the translation by ``d``."""
    m = np.eye(4)
    m[:3, 3] = d
    return m


def rotation(angle: float, p1, p2) -> np.ndarray:
    """4x4 matrix of DualSPHysics' rotation by ``angle`` (rad) about the axis ``p1 -> p2``.

    ``JMatrix4::MatrixRot`` turns a point by ``angle`` clockwise seen from ``p2``: the
    right-hand (Rodrigues) rotation by ``-angle`` about ``u = (p2 - p1)/|p2 - p1|``,
    ``R = cos(a) I + sin(a) [u]_x + (1 - cos(a)) u u^T`` with ``a = -angle``, about ``p1``.
    """
    if angle == 0.0:
        return IDENTITY.copy()
    p1 = np.asarray(p1, dtype=np.float64)
    u = np.asarray(p2, dtype=np.float64) - p1
    u /= np.linalg.norm(u)
    a = -angle
    c, s = math.cos(a), math.sin(a)
    ux = np.array([[0.0, -u[2], u[1]], [u[2], 0.0, -u[0]], [-u[1], u[0], 0.0]])
    r = c * np.eye(3) + s * ux + (1.0 - c) * np.outer(u, u)
    m = np.eye(4)
    m[:3, :3] = r
    m[:3, 3] = p1 - r @ p1
    return m


def rigid_inverse(m: np.ndarray) -> np.ndarray:
    """Inverse of a rigid 4x4 transform (``R^T``, ``-R^T d``)."""
    out = np.eye(4)
    rt = m[:3, :3].T
    out[:3, :3] = rt
    out[:3, 3] = -rt @ m[:3, 3]
    return out


def _interp(data: tuple[np.ndarray, np.ndarray], t: float) -> np.ndarray:
    """Linear interpolation of the rows ``data[1]`` at time ``t`` of ``data[0]`` (held outside
    the times: DualSPHysics keeps the last row's value)."""
    tt, vv = data
    return np.array([np.interp(t, tt, vv[:, k]) for k in range(vv.shape[1])])


def _file_data(mov: Movement) -> tuple[np.ndarray, np.ndarray]:
    return np.asarray(mov.times, dtype=np.float64), np.asarray(mov.values, dtype=np.float64)


@dataclass
class _Carry:
    """What a movement hands on to the next one of its chain (``JMotionMovActive``)."""

    vel: np.ndarray = field(default_factory=lambda: np.zeros(3))
    angvel: float = 0.0
    phase: np.ndarray = field(default_factory=lambda: np.zeros(3))
    phaseuni: float = 0.0


def _configure(mov: Movement, prev: _Carry) -> _Carry:
    """The state a movement starts with: its own values, or the previous movement's."""
    c = _Carry()
    k = mov.kind
    if k == "mvrect":
        c.vel = np.array(mov.vel)
    elif k == "mvrectace":
        c.vel = prev.vel.copy() if mov.velini is None else np.array(mov.velini)
    elif k in ("mvrot", "mvcir"):
        c.angvel = mov.angvel
    elif k in ("mvrotace", "mvcirace"):
        c.angvel = prev.angvel if mov.angvelini is None else mov.angvelini
    elif k == "mvrectsinu":
        c.phase = prev.phase.copy() if mov.phase is None else np.array(mov.phase)
    elif k in ("mvrotsinu", "mvcirsinu"):
        c.phaseuni = prev.phaseuni if mov.phase is None else mov.phase[0]
    return c


def _angle(mov: Movement, c: _Carry, tau: float, data=None) -> float:
    """Angle turned after ``tau`` by a rotation or circular movement."""
    k = mov.kind
    if k in ("mvrot", "mvcir"):
        return c.angvel * tau
    if k in ("mvrotace", "mvcirace"):
        return c.angvel * tau + 0.5 * mov.angace * tau * tau
    if k in ("mvrotsinu", "mvcirsinu"):
        a = mov.ampl[0]
        return a * (math.sin(c.phaseuni + TWO_PI * mov.freq[0] * tau) - math.sin(c.phaseuni))
    assert k == "mvrotfile"
    return float(_interp(data, data[0][0] + tau)[0] - data[1][0, 0])


def _segment(mov: Movement, c: _Carry, tau: float, turned: float, data=None) -> np.ndarray:
    """Transform of movement ``mov`` after local time ``tau`` (``turned``: the angle its
    circular point has turned in earlier passes; ``data``: a file movement's arrays)."""
    k = mov.kind
    if k in ("wait", "mvnull"):
        return IDENTITY.copy()
    if k == "mvrect":
        return translation(c.vel * tau)
    if k == "mvrectace":
        return translation(c.vel * tau + 0.5 * np.asarray(mov.ace) * tau * tau)
    if k == "mvrectsinu":
        a = np.asarray(mov.ampl)
        f = np.asarray(mov.freq)
        d = np.where(a != 0.0, a * (np.sin(c.phase + TWO_PI * f * tau) - np.sin(c.phase)), 0.0)
        return translation(d)
    if k == "mvrectfile":
        return translation(_interp(data, data[0][0] + tau) - data[1][0])
    ang = _angle(mov, c, tau, data)
    p1, p2 = mov.axis
    if k.startswith("mvcir"):
        ref = np.append(np.asarray(mov.ref, dtype=np.float64), 1.0)
        before = rotation(turned, p1, p2) @ ref
        after = rotation(turned + ang, p1, p2) @ ref
        return translation((after - before)[:3])
    return rotation(ang, p1, p2)


def _finish(mov: Movement, c: _Carry, tau: float) -> _Carry:
    """The state ``mov`` ends with after running ``tau``."""
    k = mov.kind
    out = _Carry(vel=c.vel.copy(), angvel=c.angvel, phase=c.phase.copy(), phaseuni=c.phaseuni)
    if k == "mvrectace":
        out.vel = c.vel + np.asarray(mov.ace) * tau
    elif k in ("mvrotace", "mvcirace"):
        out.angvel = c.angvel + mov.angace * tau
    elif k == "mvrectsinu":
        a = np.asarray(mov.ampl)
        out.phase = np.where(a != 0.0, c.phase + TWO_PI * np.asarray(mov.freq) * tau, c.phase)
    elif k in ("mvrotsinu", "mvcirsinu"):
        out.phaseuni = c.phaseuni + TWO_PI * mov.freq[0] * tau
    return out


class Chain:
    """The movements one ``<begin>`` starts, evaluated at any time.

    A cursor remembers the movement reached by the last call, so monotonic queries cost O(1);
    an earlier time starts again from the event. The transform of a completed movement is
    always computed the same way from the event on, so the result does not depend on the
    queries made before (a restart gets the same numbers).
    """

    def __init__(self, obj: MotionObject, mov: int, start: float, finish: float | None) -> None:
        self.obj = obj
        self.mov0 = obj.movement(mov)
        self.start = start
        self.finish = math.inf if finish is None else finish
        self.data = {m.id: _file_data(m) for m in obj.movements if m.times}
        self._reset()

    def _reset(self) -> None:
        self.seg_start = self.start
        self.mov: Movement | None = self.mov0
        self.acc = IDENTITY.copy()
        self.carry = _configure(self.mov0, _Carry())
        self.turned: dict[int, float] = {}
        self.done_at = math.inf

    def transform(self, t: float) -> np.ndarray:
        """The chain's transform at time ``t``."""
        if t <= self.start:
            return IDENTITY.copy()
        if t < self.seg_start or (self.mov is None and t < self.done_at):
            self._reset()
        while True:
            mov = self.mov
            if mov is None:
                return self.acc
            flash = mov.instantaneous
            end = self.seg_start if flash else self.seg_start + mov.duration
            end = min(end, self.finish)
            tau_end = -mov.duration if flash else end - self.seg_start
            data = self.data.get(mov.id)
            if not flash and t < end:
                return _segment(mov, self.carry, t - self.seg_start,
                                self.turned.get(mov.id, 0.0), data) @ self.acc
            # the movement is over by t: fold it in and go on to the next one
            seg = _segment(mov, self.carry, tau_end, self.turned.get(mov.id, 0.0), data)
            if mov.kind.startswith("mvcir"):
                self.turned[mov.id] = self.turned.get(mov.id, 0.0) + _angle(mov, self.carry,
                                                                           tau_end, data)
            self.acc = seg @ self.acc
            carry = _finish(mov, self.carry, tau_end)
            nxt_start = self.seg_start if flash else self.seg_start + mov.duration
            if not mov.next or nxt_start > self.finish:
                self.mov = None
                self.done_at = end
                continue
            self.mov = self.obj.movement(mov.next)
            self.carry = _configure(self.mov, carry)
            self.seg_start = nxt_start


class ObjectMotion:
    """World transform of one object (and, through ``parent``, its ancestors) over time."""

    def __init__(self, obj: MotionObject, parent: ObjectMotion | None) -> None:
        self.obj = obj
        self.parent = parent
        events = sorted(obj.events, key=lambda e: e.start)  # activation order
        self.chains = [Chain(obj, e.mov, e.start, e.finish) for e in events]
        # the last two results: a step asks for C(t) and C(t + dt), and each nested object
        # asks its parent for the same two times
        self._memo: dict[float, np.ndarray] = {}

    def transform(self, t: float) -> np.ndarray:
        """``C(t) = P(t) L(t)``: the parent's transform times the product of the chains'."""
        hit = self._memo.get(t)
        if hit is not None:
            return hit
        m = self._compute(t)
        if len(self._memo) >= 2:
            self._memo.pop(next(iter(self._memo)))
        self._memo[t] = m
        return m

    def _compute(self, t: float) -> np.ndarray:
        m = IDENTITY.copy()
        for ch in self.chains:
            m = m @ ch.transform(t)
        if self.parent is not None:
            m = self.parent.transform(t) @ m
        return m


def object_motions(motion: Motion) -> dict[int, ObjectMotion]:
    """``{mkbound: ObjectMotion}`` of every real object of ``motion``."""
    out: dict[int, ObjectMotion] = {}

    def visit(obj: MotionObject, parent: ObjectMotion | None) -> None:
        om = ObjectMotion(obj, parent)
        if obj.ref is not None:
            out[obj.ref] = om
        for c in obj.children:
            visit(c, om)

    for top in motion.objects:
        visit(top, None)
    return out


def step_displacement(om: ObjectMotion, t: float, dt: float) -> np.ndarray:
    """``D = C(t + dt) C(t)^{-1}``: the rigid displacement of the object over the step."""
    before = om.transform(t)
    return om.transform(t + dt) @ rigid_inverse(before)


class MotionRunner:
    """Moves the ptype-2 particles of every moving mk after the integrator update.

    Attached to the stepper by ``solver.assemble.make_stepper`` when ``Features.motion``;
    :meth:`move` is called once per step with the step's start time ``st.time`` and ``dt``.
    """

    def __init__(self, st) -> None:
        cfg = st.cfg
        self.dim = cfg.dim
        self.posy = cfg.data2d_posy
        motions = object_motions(cfg.motion)
        #: (global mk, ObjectMotion) of every moving object
        self.objects = [(gmk, motions[ref]) for ref, gmk in cfg.motion_mks if ref in motions]
        axes = [0, 2] if self.dim == 2 else [0, 1, 2]
        self.axes = axes
        self.lo = np.array(cfg.domain_min)[axes]
        self.hi = np.array(cfg.domain_max)[axes]

    def move(self, st, dt: float) -> None:
        """Move every moving object's particles from ``st.time`` to ``st.time + dt``."""
        a = st.arrays
        n = st.n
        mk = a["mk"][:n]
        pos = a["pos"]
        vel = a["vel"]
        for gmk, om in self.objects:
            idx = np.flatnonzero(mk == gmk)
            if not len(idx):
                continue
            d = step_displacement(om, st.time, dt)
            old = pos[idx]
            if np.array_equal(d[:3, :3], np.eye(3)):
                new = old + d[:3, 3][self.axes]  # a translation: no rounding from a matrix
            else:
                p3 = np.empty((len(idx), 3))
                if self.dim == 2:
                    p3[:, 0] = old[:, 0]
                    p3[:, 1] = self.posy
                    p3[:, 2] = old[:, 1]
                else:
                    p3[:] = old
                new = (p3 @ d[:3, :3].T + d[:3, 3])[:, self.axes]
            pos[idx] = new
            vel[idx] = (new - old) / dt
            out = np.any((new < self.lo) | (new > self.hi), axis=1)
            if out.any():
                self._out_of_domain(st, gmk, new[np.argmax(out)])

    def _out_of_domain(self, st, gmk: int, p: np.ndarray) -> None:
        from solver.run import DivergenceError

        where = ", ".join(f"{v:.6g}" for v in p)
        raise DivergenceError(
            f"moving boundary mk {gmk} left the simulation domain at t = {st.time:.9g} s "
            f"(a particle at ({where}) in the {'x-z' if self.dim == 2 else 'x-y-z'} "
            "components); enlarge <simulationdomain> or check the <motion> block "
            "(DualSPHysics stops here too)")
