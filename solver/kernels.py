"""SPH smoothing kernels with support 2h: Wendland C2 and the cubic spline (physics source).

Plain Python functions of q = r/h and a precomputed normalisation, so the pair loop does no
divisions by h; ``solver.cpu_terms`` compiles them for the CPU kernels and ``solver.cuda`` for
the GPU kernels (one source for both). ``F`` is the gradient factor ``(1/r) dW/dr``, so that
``grad_i W_ij = F(r_ij) * (r_i - r_j)``. Numeric literals are avoided in the formulas where
they would promote float32 arithmetic to float64: callers pass the typed constants.

References
----------
Wendland, H. (1995), Adv. Comput. Math. 4, 389-396 (C2 function); normalisation and the
gradient factor as in DualSPHysics 5.4 ``FunSphKernel.h``.
Monaghan, J. J. & Lattanzio, J. C. (1985), A&A 149, 135 (cubic spline); Monaghan (2000),
J. Comput. Phys. 159, 290 (tensile correction).
"""

from __future__ import annotations

import math

from solver.features import Kernel

#: Kernel support radius in units of h (both kernels).
SUPPORT = 2.0


def kernel_constants(kind: Kernel, dim: int, h: float) -> tuple[float, float]:
    """Normalisation ``ak`` of W and ``bk`` of the gradient factor F for ``kind``.

    Wendland C2: ``W = ak (1 + 2q)(1 - q/2)^4`` with ``ak = 7/(4 pi h^2)`` (2-D) or
    ``21/(16 pi h^3)`` (3-D); ``F = bk (1 - q/2)^3`` with ``bk = -5 ak / h^2``.
    Cubic spline: ``ak = 10/(7 pi h^2)`` (2-D) or ``1/(pi h^3)`` (3-D); ``bk = ak / h^2``.
    """
    kind = Kernel(kind)
    if kind == Kernel.WENDLAND:
        ak = 7.0 / (4.0 * math.pi * h**2) if dim == 2 else 21.0 / (16.0 * math.pi * h**3)
        return ak, -5.0 * ak / h**2
    ak = 10.0 / (7.0 * math.pi * h**2) if dim == 2 else 1.0 / (math.pi * h**3)
    return ak, ak / h**2


def wendland_w(q, ak):
    """Wendland C2 kernel value, ``ak (1 + 2q)(1 - q/2)^4`` for q < 2, else 0."""
    w = 1.0 - 0.5 * q
    w2 = w * w
    return ak * (1.0 + 2.0 * q) * w2 * w2 if q < 2.0 else 0.0 * ak


def wendland_f(q, bk):
    """Wendland C2 gradient factor ``(1/r) dW/dr = bk (1 - q/2)^3`` for q < 2, else 0."""
    w = 1.0 - 0.5 * q
    return bk * w * w * w if q < 2.0 else 0.0 * bk


def wendland_f_inside(w, bk):
    """Wendland C2 gradient factor from ``w = 1 - q/2`` of a pair known to be inside 2h.

    The form of :func:`wendland_f` for the pair loops (``bk w^3``), which skip pairs outside
    the support before calling it.
    """
    return bk * w * w * w


def cubic_w(q, ak):
    """Cubic spline value: ``ak (1 - 1.5q^2 + 0.75q^3)`` (q <= 1), ``ak/4 (2 - q)^3`` (q < 2)."""
    if q >= 2.0:
        return 0.0 * ak
    if q <= 1.0:
        return ak * (1.0 - 1.5 * q * q + 0.75 * q * q * q)
    w = 2.0 - q
    return 0.25 * ak * w * w * w


def cubic_f(q, bk):
    """Cubic spline gradient factor ``(1/r) dW/dr``.

    ``bk (-3 + 2.25 q)`` for q <= 1, ``-0.75 bk (2 - q)^2 / q`` for 1 < q < 2.
    """
    if q >= 2.0:
        return 0.0 * bk
    if q <= 1.0:
        return bk * (-3.0 + 2.25 * q)
    w = 2.0 - q
    return -0.75 * bk * w * w / q
