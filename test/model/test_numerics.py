"""squeal_ros.model.numerics against scipy (PchipInterpolator, brentq), and the contact results with
scipy's implementations put back in their place."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.interpolate import PchipInterpolator
from scipy.optimize import brentq as scipy_brentq

from squeal_ros.model import contact
from squeal_ros.model.numerics import BRENTQ_MIN_RTOL, Pchip, brentq

#: The model's tolerance for "unchanged" (relative); the ports agree bit for bit on this machine.
REL = 1e-12


def test_pchip_matches_scipy_on_the_kalker_table():
    x = np.log(contact._KALKER_A_OVER_B)
    q = np.concatenate((x, np.linspace(x[0] - 0.5, x[-1] + 0.5, 3001)))
    for table in (contact._KALKER_C11, contact._KALKER_C22, contact._KALKER_C23):
        for row in table:
            np.testing.assert_allclose(Pchip(x, row)(q), PchipInterpolator(x, row)(q), rtol=REL, atol=0.0)
            assert Pchip(x, row)(x[3]).shape == ()


@pytest.mark.parametrize('seed', range(12))
def test_pchip_matches_scipy_on_random_data(seed):
    """Sign changes, flat steps (integer data), uneven spacing, two and three points."""
    rng = np.random.default_rng(seed)
    n = [2, 3, 5, 9, 16][seed % 5]
    x = np.cumsum(rng.uniform(0.05, 2.0, n))
    y = rng.integers(-2, 3, n).astype(float) if seed % 2 else rng.standard_normal(n) * 10.0
    q = np.linspace(x[0] - 1.0, x[-1] + 1.0, 777)
    np.testing.assert_allclose(Pchip(x, y)(q), PchipInterpolator(x, y)(q), rtol=REL, atol=1e-13)


def test_pchip_is_monotone_between_monotone_data_and_checks_its_input():
    x = np.array([0.0, 1.0, 1.5, 4.0, 5.0])
    y = np.array([0.0, 0.1, 3.0, 3.1, 10.0])
    v = Pchip(x, y)(np.linspace(0.0, 5.0, 2001))
    assert np.all(np.diff(v) >= 0.0)
    with pytest.raises(ValueError, match='increasing'):
        Pchip([0.0, 0.0, 1.0], [1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match='shape'):
        Pchip([0.0, 1.0], [1.0, 2.0, 3.0])


def _curvature_problem(ratio):
    """hertz_contact's root problem for one curvature ratio B/A: (f, lo, hi)."""
    lo = -1.0
    while contact._curvature_ratio(math.exp(lo)) < ratio:
        lo *= 2.0
    return (lambda t: contact._curvature_ratio(math.exp(t)) - ratio), lo, 0.0


@pytest.mark.parametrize('ratio', [1.0 + 1e-12, 1.0 + 1e-6, 1.01, 1.5, 3.0, 17.0, 250.0, 1e4, 1e8, 1e14])
def test_brentq_matches_scipy_on_the_hertz_eccentricity(ratio):
    f, lo, hi = _curvature_problem(ratio)
    ours = brentq(f, lo, hi, xtol=1e-15, rtol=1e-15)
    ref = scipy_brentq(f, lo, hi, xtol=1e-15, rtol=1e-15)
    assert ours == pytest.approx(ref, rel=REL, abs=1e-300)


def test_brentq_matches_scipy_on_random_functions():
    rng = np.random.default_rng(2)
    done = 0
    for _ in range(200):
        c = rng.standard_normal(4)

        def f(x, c=c):
            return c[0] + c[1] * x + c[2] * x**3 + c[3] * math.sin(5.0 * x)
        if f(-3.0) * f(3.0) >= 0.0:
            continue
        for xtol, rtol in ((2e-12, BRENTQ_MIN_RTOL), (1e-4, 1e-6)):
            assert brentq(f, -3.0, 3.0, xtol, rtol) == pytest.approx(scipy_brentq(f, -3.0, 3.0, xtol=xtol, rtol=rtol),
                                                                    rel=REL, abs=1e-15)
        done += 1
    assert done > 50


def test_brentq_errors_as_scipy():
    with pytest.raises(ValueError, match='different signs'):
        brentq(lambda x: x * x + 1.0, -1.0, 1.0)
    with pytest.raises(ValueError, match='rtol too small'):
        brentq(lambda x: x, -1.0, 1.0, rtol=1e-16)
    with pytest.raises(ValueError, match='xtol too small'):
        brentq(lambda x: x, -1.0, 1.0, xtol=0.0)
    with pytest.raises(ValueError, match='NaN'):
        brentq(lambda x: math.nan if x > -0.5 else -1.0, -1.0, 1.0)
    with pytest.raises(RuntimeError, match='convergence'):
        brentq(lambda x: x - 0.3, -1.0, 1.0, maxiter=2)
    assert brentq(lambda x: x, 0.0, 1.0) == 0.0 and brentq(lambda x: x - 1.0, 0.0, 1.0) == 1.0


@pytest.mark.parametrize('radii', [(0.46, 0.3, math.inf), (0.46, 0.08, math.inf), (0.33, 0.3, -0.4),
                                   (0.5, 0.012, 0.014), (0.46, 1e6, math.inf), (0.46, 0.46, math.inf)])
def test_contact_results_unchanged_against_scipy(radii, monkeypatch):
    """Hertz ellipses and Kalker coefficients as computed with scipy's brentq and PchipInterpolator."""
    def results():
        contact._kalker_interpolants.cache_clear()
        h = contact.hertz_contact(60e3, *radii)
        g = np.array([0.05, 0.1, 0.137, 0.5, 1.0, 1.9, 7.3, 10.0, 30.0, h.axis_ratio])
        values = [h.semi_axis_a_m, h.semi_axis_b_m, h.approach_m, h.max_pressure_pa, h.normal_stiffness_n_m]
        for nu in (0.0, 0.28, 0.5):
            values += [v for c in contact.kalker_coefficients(g, nu) for v in np.atleast_1d(c)]
        values.append(contact.creep_stiffness_n(h))
        return np.array(values)

    ours = results()
    monkeypatch.setattr(contact, 'brentq', scipy_brentq)
    monkeypatch.setattr(contact, 'Pchip', PchipInterpolator)
    ref = results()
    monkeypatch.undo()
    contact._kalker_interpolants.cache_clear()
    np.testing.assert_allclose(ours, ref, rtol=REL, atol=0.0)
