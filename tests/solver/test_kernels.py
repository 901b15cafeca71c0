"""Kernel identities: normalisation, gradient moments, smoothness at the support edge.

For any SPH kernel with compact support: int W dV = 1, int grad W dV = 0 and
int (x_a) dW/dx_b dV = -delta_ab (integration by parts; e.g. Liu & Liu 2003, ch. 3;
PySPH's test_kernel.py checks the same moments).
"""

import math

import numpy as np
import pytest

from solver.features import Kernel
from solver.kernels import cubic_f, cubic_w, kernel_constants, wendland_f, wendland_w

FUNCS = {
    Kernel.WENDLAND: (wendland_w, wendland_f),
    Kernel.CUBIC: (cubic_w, cubic_f),
}


def _grid(dim, h, m):
    x = (np.arange(m) + 0.5) / m * 4 * h - 2 * h
    dv = (4 * h / m) ** dim
    pts = np.meshgrid(*([x] * dim), indexing="ij")
    return [p.ravel() for p in pts], dv


@pytest.mark.parametrize("kind", list(Kernel))
@pytest.mark.parametrize("dim", [2, 3])
def test_normalisation_and_gradient_moments(kind, dim):
    h = 0.013
    ak, bk = kernel_constants(kind, dim, h)
    w_fn, f_fn = FUNCS[kind]
    m = 200 if dim == 2 else 60
    coords, dv = _grid(dim, h, m)
    r = np.sqrt(sum(c * c for c in coords))
    q = r / h
    w = np.vectorize(w_fn)(q, ak)
    f = np.vectorize(f_fn)(q, bk)
    assert w.sum() * dv == pytest.approx(1.0, abs=2e-3 if dim == 3 else 2e-4)
    for a in range(dim):
        grad_a = f * coords[a]  # dW/dx_a = F x_a
        assert abs(grad_a.sum() * dv) < 1e-8 / h
        for b in range(dim):
            moment = (coords[b] * grad_a).sum() * dv
            assert moment == pytest.approx(-1.0 if a == b else 0.0, abs=3e-3 if dim == 3 else 1e-3)


@pytest.mark.parametrize("kind", list(Kernel))
def test_gradient_factor_is_derivative(kind):
    h = 0.02
    ak, bk = kernel_constants(kind, 2, h)
    w_fn, f_fn = FUNCS[kind]
    for q in [0.1, 0.5, 0.99, 1.01, 1.5, 1.9]:
        r = q * h
        eps = 1e-7 * h
        dwdr = (w_fn((r + eps) / h, ak) - w_fn((r - eps) / h, ak)) / (2 * eps)
        assert f_fn(q, bk) * r == pytest.approx(dwdr, rel=1e-5)
    assert w_fn(2.0, ak) == 0.0 and f_fn(2.0, bk) == 0.0


def test_wendland_constants_match_dualsphysics():
    # DualSPHysics FunSphKernel.h: a = 0.557/h^2 (2-D), 0.41778/h^3 (3-D); b = -2.7852/h^4,
    # -2.08891/h^5.
    h = 1.0
    a2, b2 = kernel_constants(Kernel.WENDLAND, 2, h)
    a3, b3 = kernel_constants(Kernel.WENDLAND, 3, h)
    assert a2 == pytest.approx(0.557, rel=1e-3) and b2 == pytest.approx(-2.7852, rel=1e-3)
    assert a3 == pytest.approx(0.41778, rel=1e-4) and b3 == pytest.approx(-2.08891, rel=1e-4)
    assert kernel_constants(Kernel.CUBIC, 2, h)[0] == pytest.approx(10 / (7 * math.pi))
