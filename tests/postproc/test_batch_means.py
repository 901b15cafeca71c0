"""Standard error of a window mean by batch means (postproc.hydraulics.batch_mean_error).

Checked against the exact variance of the mean of a first-order autoregressive process:
for x_t = phi x_{t-1} + e_t (stationary, variance s^2) the mean of n samples has variance
(s^2 / n) [(1 + phi)/(1 - phi) - 2 phi (1 - phi^n) / (n (1 - phi)^2)] (Priestley 1981,
*Spectral Analysis and Time Series*, section 5.3.2), about 19 s^2/n at phi = 0.9, which the
naive s/sqrt(n) misses by a factor ~4.4 in the standard error.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from postproc.hydraulics import batch_mean_error


def ar1(rng: np.random.Generator, n: int, phi: float, reps: int) -> np.ndarray:
    """reps stationary AR(1) series of unit variance, shape (reps, n)."""
    x = np.empty((reps, n))
    x[:, 0] = rng.standard_normal(reps)
    e = rng.standard_normal((reps, n)) * math.sqrt(1.0 - phi * phi)
    for i in range(1, n):
        x[:, i] = phi * x[:, i - 1] + e[:, i]
    return x


def var_of_mean_ar1(n: int, phi: float) -> float:
    return (1.0 / n) * ((1 + phi) / (1 - phi) - 2 * phi * (1 - phi ** n) / (n * (1 - phi) ** 2))


def test_hand_computed_batches():
    t = np.arange(10.0)
    x = np.array([9.0, 1, 1, 2, 2, 3, 3, 4, 4, 5])  # t = 0 (x = 9) is outside the window
    se, b = batch_mean_error(t, x, (1.0, 9.0), batches=4)  # 9 samples: 4 batches of 2
    assert b == 4
    means = np.array([1.5, 2.5, 3.5, 4.5])  # the earliest sample (t = 1) left out: 9 - 4*2
    assert se == pytest.approx(np.std(means, ddof=1) / 2.0, rel=1e-12)


def test_window_and_nan_respected():
    t = np.linspace(0.0, 1.0, 11)
    x = np.where(t < 0.5, 100.0, 1.0)
    x[8] = np.nan
    se, b = batch_mean_error(t, x, (0.5, 1.0), batches=2)
    assert b == 2 and se == pytest.approx(0.0, abs=1e-15)


def test_too_few_samples_give_nan():
    se, b = batch_mean_error(np.array([0.0, 1.0, 2.0]), np.array([1.0, 2.0, 3.0]), (0, 2))
    assert math.isnan(se) and b == 1


@pytest.mark.parametrize("phi", [0.0, 0.9])
def test_matches_ar1_variance_of_the_mean(phi):
    rng = np.random.default_rng(1234)
    n, reps = 4000, 300
    x = ar1(rng, n, phi, reps)
    t = np.arange(n, dtype=float)
    se2 = np.array([batch_mean_error(t, row, (0.0, n - 1.0))[0] ** 2 for row in x])
    exact = var_of_mean_ar1(n, phi)
    # the mean of SE^2 over 300 replicates (8 batches: relative spread sqrt(2/7) each) is
    # within ~3 % (1 sigma) of its expectation; batches of 500 >> the correlation time 10
    assert se2.mean() == pytest.approx(exact, rel=0.12)
    if phi > 0:
        naive = 1.0 / n  # s^2 / n: what std / sqrt(n) would claim
        assert se2.mean() > 10 * naive
