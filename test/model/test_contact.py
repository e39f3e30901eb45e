"""Tests of squeal_ros.model.contact: Hertz, Mindlin, Kalker, frames, contact mobility."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import integrate

from squeal_ros.model.contact import (
    STEEL,
    ElasticMaterial,
    contact_mobility,
    creep_stiffness_n,
    effective_modulus_pa,
    hertz_contact,
    kalker_asymptotes,
    kalker_coefficients,
    rotate_mobility,
    rotation_vl_to_nt,
    tangential_contact_stiffness,
)
from squeal_ros.validation import ParameterError

E_STAR = effective_modulus_pa(STEEL)


# ---------------------------------------------------------------------------
# Hertz
# ---------------------------------------------------------------------------

@pytest.mark.parametrize('load', [1e3, 42e3, 100e3])
@pytest.mark.parametrize('radius', [0.1, 0.46])
def test_hertz_circle_closed_form(load: float, radius: float) -> None:
    # Wheel with equal principal radii R_w on a flat rail: A = B = 1/(2 R_w),
    # i.e. the sphere-on-flat problem with R = R_w (Johnson section 4.2).
    h = hertz_contact(load, radius, math.inf, wheel_transverse_radius_m=radius)
    a = (3.0 * load * radius / (4.0 * E_STAR)) ** (1.0 / 3.0)
    assert h.semi_axis_a_m == pytest.approx(a, rel=1e-12)
    assert h.semi_axis_b_m == pytest.approx(a, rel=1e-12)
    assert h.approach_m == pytest.approx(a * a / radius, rel=1e-12)
    assert h.max_pressure_pa == pytest.approx(3.0 * load / (2.0 * math.pi * a * a), rel=1e-12)
    assert h.normal_stiffness_n_m == pytest.approx(2.0 * E_STAR * a, rel=1e-12)  # dN/d delta = 2 E* a
    assert h.axis_ratio == pytest.approx(1.0, abs=1e-12)


def test_hertz_nearly_circular_is_continuous() -> None:
    # B/A = 1 + 1e-9 must give the circle to ~1e-9, not a jump of the series branch.
    r = 0.3
    h0 = hertz_contact(50e3, r, math.inf, wheel_transverse_radius_m=r)
    h1 = hertz_contact(50e3, r, math.inf, wheel_transverse_radius_m=r * (1 - 1e-9))
    assert h1.semi_axis_a_m == pytest.approx(h0.semi_axis_a_m, rel=1e-8)
    assert h1.approach_m == pytest.approx(h0.approach_m, rel=1e-8)
    assert h1.semi_axis_a_m > h1.semi_axis_b_m  # a along the smaller curvature


@pytest.mark.parametrize('m', [1e-9, 5e-5, 2e-4, 0.1 * (1 - 1e-12), 0.1, 0.3])
def test_elliptic_helper_against_power_series(m: float) -> None:
    # (K - E)/e^2 of the nearly circular contact, by direct summation of the
    # hypergeometric series of K and E: pi/2 sum_{n>=1} c_n^2 (2n/(2n-1)) m^(n-1),
    # c_n = (2n)! / (2^(2n) n!^2), summed here term by term to full convergence
    # (399 terms); checks the truncated series branch and the switch at e^2 = 0.1.
    from squeal_ros.model.contact import _elliptic

    total, c = 0.0, 1.0
    for n in range(1, 400):
        c *= (2 * n - 1) / (2 * n)
        total += c * c * (2 * n / (2 * n - 1)) * m ** (n - 1)
    big_k, big_e, kme = _elliptic(1.0 - m)
    assert kme == pytest.approx(0.5 * math.pi * total, rel=2e-14)
    assert (big_k - big_e) / m == pytest.approx(kme, rel=max(1e-15 / m, 1e-14))


def _boussinesq_displacement(h, x0: float, y0: float) -> float:
    """Surface normal displacement sum of both bodies at (x0, y0) under the Hertz pressure.

    u_z = (1 / (pi E*)) int p(x, y) / rho dA (Boussinesq, Johnson ch. 3, with 1/E*),
    integrated in polar coordinates about (x0, y0), brute force.
    """
    a, b, p0 = h.semi_axis_a_m, h.semi_axis_b_m, h.max_pressure_pa

    def ray(theta: float) -> float:
        c, s = math.cos(theta), math.sin(theta)
        # 1 - (x0 + r c)^2/a^2 - (y0 + r s)^2/b^2 = gamma (h^2 - (r - m)^2) on the ray
        alpha = 1.0 - x0 ** 2 / a ** 2 - y0 ** 2 / b ** 2
        beta = x0 * c / a ** 2 + y0 * s / b ** 2
        gamma = c * c / a ** 2 + s * s / b ** 2
        m = -beta / gamma
        h2 = alpha / gamma + m * m
        hw = math.sqrt(h2)
        # int_0^{m + h} sqrt(gamma (h^2 - (r - m)^2)) dr, elementary
        return math.sqrt(gamma) * (0.25 * math.pi * h2 + 0.5 * m * math.sqrt(h2 - m * m)
                                   + 0.5 * h2 * math.asin(m / hw))

    total, _ = integrate.quad(ray, 0.0, 2.0 * math.pi, epsabs=0.0, epsrel=1e-10, limit=100)
    return p0 * total / (math.pi * E_STAR)


@pytest.mark.parametrize('radii', [(0.46, 0.3, math.inf), (0.46, 0.08, math.inf), (0.43, 0.3, -0.5),
                                   (0.2125, math.inf, 0.04)])
def test_hertz_ellipse_against_brute_force_boussinesq(radii: tuple[float, float, float]) -> None:
    # The Hertz pressure must produce the gap closure delta - A x^2 - B y^2
    # inside the ellipse: check the approach and both curvatures by direct
    # integration of the Boussinesq kernel (independent of the elliptic integrals).
    r_wheel, r_rail, r_wheel_y = radii
    h = hertz_contact(42e3, r_wheel, r_rail, wheel_transverse_radius_m=r_wheel_y)
    assert h.curvature_a_per_m == pytest.approx(0.5 / r_wheel)
    u0 = _boussinesq_displacement(h, 0.0, 0.0)
    assert u0 == pytest.approx(h.approach_m, rel=1e-7)
    xa = 0.6 * h.semi_axis_a_m
    yb = 0.6 * h.semi_axis_b_m
    assert _boussinesq_displacement(h, xa, 0.0) == pytest.approx(h.approach_m - h.curvature_a_per_m * xa ** 2, rel=1e-7)
    assert _boussinesq_displacement(h, 0.0, yb) == pytest.approx(h.approach_m - h.curvature_b_per_m * yb ** 2, rel=1e-7)
    # and the pressure integrates to the load: int_0^{1/sqrt(gamma)} p r dr = p0 / (3 gamma)
    a, b = h.semi_axis_a_m, h.semi_axis_b_m
    load, _ = integrate.quad(lambda t: h.max_pressure_pa / (3.0 * (math.cos(t) ** 2 / a ** 2
                                                                   + math.sin(t) ** 2 / b ** 2)),
                             0.0, 2.0 * math.pi, epsrel=1e-12)
    assert h.pressure_pa(0.5 * a, 0.5 * b) == pytest.approx(h.max_pressure_pa * math.sqrt(0.5), rel=1e-14)
    assert load == pytest.approx(42e3, rel=1e-10)


@pytest.mark.parametrize('ratio', [1.5, 2.0, 3.0, 5.0])
def test_hertz_ellipse_against_greenwood_approximations(ratio: float) -> None:
    # Greenwood, Formulas for moderately elliptical Hertzian contacts, J. Tribol.
    # 107 (1985) 501-504: a/b ~ (B/A)^(2/3), and sqrt(a b) from the circle
    # formula with the equivalent radius 1 / (2 (A B (A + B)/2)^(1/3)).
    h = hertz_contact(1e4, 0.5, 0.5 / ratio)  # A = 1, B = ratio (1/m)
    assert h.axis_ratio == pytest.approx(ratio ** (2.0 / 3.0), rel=0.015)
    r_e = 0.5 / (ratio * (1.0 + ratio) / 2.0) ** (1.0 / 3.0)
    c = (3.0 * 1e4 * r_e / (4.0 * E_STAR)) ** (1.0 / 3.0)
    assert math.sqrt(h.semi_axis_a_m * h.semi_axis_b_m) == pytest.approx(c, rel=2e-3)


def test_hertz_swapping_curvatures_swaps_axes() -> None:
    h1 = hertz_contact(60e3, 0.46, 0.3)
    h2 = hertz_contact(60e3, 0.3, 0.46)
    # h2 has curvature 1/(2*0.3) along x and 1/(2*0.46) along y: the mirror of h1.
    assert h2.semi_axis_a_m == pytest.approx(h1.semi_axis_b_m, rel=1e-12)
    assert h2.semi_axis_b_m == pytest.approx(h1.semi_axis_a_m, rel=1e-12)
    assert h2.approach_m == pytest.approx(h1.approach_m, rel=1e-12)


def test_hertz_load_scaling_and_stiffness() -> None:
    # a, b ~ N^(1/3), delta ~ N^(2/3); k_H equals the numerical dN/d delta.
    h1 = hertz_contact(40e3, 0.43, 0.3)
    h8 = hertz_contact(320e3, 0.43, 0.3)
    assert h8.semi_axis_a_m / h1.semi_axis_a_m == pytest.approx(2.0, rel=1e-10)
    assert h8.semi_axis_b_m / h1.semi_axis_b_m == pytest.approx(2.0, rel=1e-10)
    assert h8.approach_m / h1.approach_m == pytest.approx(4.0, rel=1e-10)
    lo, hi = hertz_contact(40e3 * (1 - 1e-6), 0.43, 0.3), hertz_contact(40e3 * (1 + 1e-6), 0.43, 0.3)
    k_fd = 2e-6 * 40e3 / (hi.approach_m - lo.approach_m)
    assert h1.normal_stiffness_n_m == pytest.approx(k_fd, rel=1e-7)
    # A typical tread contact: 0.43 m wheel on a 0.3 m crown at 40 kN,
    # k_H of the order of 1e9 N/m (Thompson 2009, ch. 5).
    assert 0.9e9 < h1.normal_stiffness_n_m < 1.6e9
    assert h1.axis_ratio > 1.0


def test_hertz_validation_names_fields() -> None:
    with pytest.raises(ParameterError) as err:
        hertz_contact(float('nan'), 0.43, 0.3)
    assert err.value.field == 'contact.normal_load_n'
    with pytest.raises(ParameterError) as err:
        hertz_contact(-1.0, 0.43, 0.3)
    assert err.value.field == 'contact.normal_load_n'
    with pytest.raises(ParameterError) as err:
        hertz_contact(1e4, 0.0, 0.3)
    assert err.value.field == 'contact.wheel_rolling_radius_m'
    with pytest.raises(ParameterError) as err:
        hertz_contact(1e4, 0.43, 0.3, wheel_transverse_radius_m=-0.2)  # concave more curved than the crown
    assert err.value.field == 'contact.wheel_transverse_radius_m'
    with pytest.raises(ParameterError) as err:
        ElasticMaterial(210e9, 0.6)
    assert err.value.field == 'material.poisson_ratio'
    assert STEEL.shear_modulus_pa == pytest.approx(210e9 / 2.56)


# ---------------------------------------------------------------------------
# Mindlin tangential stiffness
# ---------------------------------------------------------------------------

def test_mindlin_circle_closed_form() -> None:
    h = hertz_contact(42e3, 0.46, math.inf, wheel_transverse_radius_m=0.46)
    g, nu = STEEL.shear_modulus_pa, STEEL.poisson_ratio
    expected = 4.0 * g * h.semi_axis_a_m / (2.0 - nu)  # Mindlin, Johnson section 7.2, two identical bodies
    for direction in ('lateral', 'longitudinal'):
        assert tangential_contact_stiffness(h, STEEL, direction) == pytest.approx(expected, rel=1e-12)
    assert tangential_contact_stiffness(h, STEEL, 'lateral', load_ratio=0.875) == pytest.approx(0.5 * expected, rel=1e-12)


def _cerruti_displacement(h, material: ElasticMaterial, along_x: bool) -> float:
    """Tangential displacement of one half-space at the centre per unit force, brute force.

    Traction q0 (1 - x^2/a^2 - y^2/b^2)^(-1/2) (uniform displacement, Cattaneo-
    Mindlin), Cerruti kernel (1/(2 pi G rho)) ((1 - nu) + nu cos^2(angle to force)).
    """
    a, b = h.semi_axis_a_m, h.semi_axis_b_m
    g, nu = material.shear_modulus_pa, material.poisson_ratio
    q0 = 1.0 / (2.0 * math.pi * a * b)  # unit total force

    def ray(theta: float) -> float:
        c, s = math.cos(theta), math.sin(theta)
        root_gamma = math.sqrt(c * c / a ** 2 + s * s / b ** 2)
        # int_0^{1/sqrt(gamma)} (1 - gamma r^2)^(-1/2) dr, integrable end singularity
        inner, _ = integrate.quad(lambda r: 1.0 / math.sqrt(1.0 + root_gamma * r), 0.0, 1.0 / root_gamma,
                                  weight='alg', wvar=(0.0, -0.5), epsrel=1e-12)
        inner *= root_gamma ** -0.5  # (1 - sqrt(gamma) r)^(-1/2) = gamma^(-1/4) (r_max - r)^(-1/2)
        direction = c * c if along_x else s * s
        return ((1.0 - nu) + nu * direction) * inner

    total, _ = integrate.quad(ray, 0.0, 2.0 * math.pi, epsrel=1e-11, limit=200)
    return q0 * total / (2.0 * math.pi * g)


@pytest.mark.parametrize('radii', [(0.46, 0.3), (0.46, 0.05), (0.1, 0.6)])
def test_mindlin_ellipse_against_brute_force_cerruti(radii: tuple[float, float]) -> None:
    h = hertz_contact(42e3, *radii)
    for direction, along_x in (('longitudinal', True), ('lateral', False)):
        compliance = 2.0 * _cerruti_displacement(h, STEEL, along_x)
        assert tangential_contact_stiffness(h, STEEL, direction) == pytest.approx(1.0 / compliance, rel=1e-8)


def test_mindlin_stiffness_against_normal_stiffness() -> None:
    # For the circle k_M / k_H = 2 (1 - nu) / (2 - nu) (Mindlin vs Hertz, Johnson sections 7.2 and 4.2).
    h = hertz_contact(42e3, 0.46, math.inf, wheel_transverse_radius_m=0.46)
    nu = STEEL.poisson_ratio
    ratio = tangential_contact_stiffness(h) / h.normal_stiffness_n_m
    assert ratio == pytest.approx(2.0 * (1.0 - nu) / (2.0 - nu), rel=1e-12)
    with pytest.raises(ParameterError) as err:
        tangential_contact_stiffness(h, STEEL, 'vertical')
    assert err.value.field == 'contact.direction'


# ---------------------------------------------------------------------------
# Kalker
# ---------------------------------------------------------------------------

# (a/b, nu) -> (C11, C22, C23), entries of Kalker's table (Kalker 1990, appendix E).
KALKER_ENTRIES = [
    ((1.0, 0.25), (4.12, 3.67, 1.47)),
    ((1.0, 0.0), (3.40, 3.40, 1.33)),
    ((1.0, 0.5), (5.20, 3.98, 1.63)),
    ((0.1, 0.25), (3.31, 2.52, 0.473)),
    ((0.5, 0.5), (4.83, 3.14, 1.07)),
    ((2.0, 0.25), (5.10, 4.90, 2.62)),   # b/a = 0.5
    ((10.0, 0.5), (12.9, 16.0, 18.0)),   # b/a = 0.1
    ((1 / 0.7, 0.0), (3.82, 3.82, 1.76)),
]


@pytest.mark.parametrize(('key', 'expected'), KALKER_ENTRIES)
def test_kalker_exact_at_nodes(key: tuple[float, float], expected: tuple[float, float, float]) -> None:
    got = kalker_coefficients(*key)
    assert (got.c11, got.c22, got.c23) == pytest.approx(expected, rel=1e-12)


def test_kalker_between_nodes() -> None:
    # linear in nu at a node
    mid = kalker_coefficients(1.0, 0.125)
    assert mid.c11 == pytest.approx(0.5 * (3.40 + 4.12), rel=1e-12)
    # between g nodes: inside the bracket of the neighbouring entries (the table is monotone in g)
    g = np.linspace(0.1, 10.0, 2001)
    c = kalker_coefficients(g, 0.28)
    for values in c:
        assert np.all(np.diff(values) > 0.0)
    between = kalker_coefficients(0.75, 0.25)
    assert 3.81 < between.c11 < 3.91 and 3.28 < between.c22 < 3.41 and 1.14 < between.c23 < 1.25
    # De Beer 2003 (after eq. 2) approximates C22 = 2.39 + 1.36 g - 0.025 g^2 for steel
    for ratio in (0.5, 1.0, 1.5, 2.0):
        approx = 2.39 + 1.36 * ratio - 0.025 * ratio ** 2
        assert kalker_coefficients(ratio, 0.28).c22 == pytest.approx(approx, rel=0.04)


def test_kalker_asymptotes_match_table_ends() -> None:
    # The slender-ellipse limits (independent analytic results) agree with the
    # table ends: this checks both the transcription and the formulas.
    for nu, _row in zip((0.0, 0.25, 0.5), range(3)):
        narrow = kalker_asymptotes(0.1, nu)
        table = kalker_coefficients(0.1, nu)
        assert float(narrow.c11) == pytest.approx(table.c11, rel=0.03)
        assert float(narrow.c22) == pytest.approx(table.c22, rel=0.03)
        assert float(narrow.c23) == pytest.approx(table.c23, rel=0.06)
        long = kalker_asymptotes(10.0, nu)
        table = kalker_coefficients(10.0, nu)
        assert float(long.c11) == pytest.approx(table.c11, rel=0.05)
        assert float(long.c22) == pytest.approx(table.c22, rel=0.10)
        assert float(long.c23) == pytest.approx(table.c23, rel=0.03)
    # nu = 0: longitudinal and lateral are the same problem
    g = np.geomspace(0.01, 100.0, 101)
    c = kalker_coefficients(g, 0.0)
    np.testing.assert_allclose(c.c11, c.c22, rtol=1e-12)


def test_kalker_outside_table_is_continuous_and_asymptotic() -> None:
    for edge in (0.1, 10.0):
        inside = kalker_coefficients(edge, 0.28)
        outside = kalker_coefficients(edge * (1 + 1e-9) if edge > 1 else edge * (1 - 1e-9), 0.28)
        assert outside == pytest.approx(inside, rel=1e-6)
    # deep outside: the ratio to the asymptote is the (constant) ratio at the edge
    ratio_far = kalker_coefficients(0.001, 0.28).c23 / float(kalker_asymptotes(0.001, 0.28).c23)
    ratio_edge = kalker_coefficients(0.1, 0.28).c23 / float(kalker_asymptotes(0.1, 0.28).c23)
    assert ratio_far == pytest.approx(ratio_edge, rel=1e-12)
    with pytest.raises(ParameterError) as err:
        kalker_coefficients(-1.0, 0.28)
    assert err.value.field == 'contact.a_over_b'
    with pytest.raises(ParameterError) as err:
        kalker_coefficients(1.0, 0.7)
    assert err.value.field == 'contact.poisson_ratio'


def test_creep_stiffness_value() -> None:
    h = hertz_contact(42e3, 0.46, 0.3)
    c22 = kalker_coefficients(h.axis_ratio, STEEL.poisson_ratio).c22
    expected = STEEL.shear_modulus_pa * h.semi_axis_a_m * h.semi_axis_b_m * c22
    assert creep_stiffness_n(h) == pytest.approx(expected, rel=1e-12)
    # of the order of 1e7 N for a tread contact (De Beer eq. 2 with a, b ~ 5 mm)
    assert 5e6 < creep_stiffness_n(h) < 1e7
    assert creep_stiffness_n(h, direction='longitudinal') > creep_stiffness_n(h)


# ---------------------------------------------------------------------------
# Frames and contact mobility
# ---------------------------------------------------------------------------

def test_rotation_orthogonal_and_inverse() -> None:
    g = np.linspace(-1.5, 1.5, 31)
    t = rotation_vl_to_nt(g)
    eye = np.broadcast_to(np.eye(2), t.shape)
    np.testing.assert_allclose(t @ np.swapaxes(t, -1, -2), eye, atol=1e-15)
    np.testing.assert_allclose(np.linalg.det(t), 1.0, rtol=1e-14)
    np.testing.assert_allclose(rotation_vl_to_nt(-g) @ t, eye, atol=1e-15)
    # n = cos g e_v + sin g e_l is the first row
    np.testing.assert_allclose(t[:, 0, :], np.stack([np.cos(g), np.sin(g)], axis=-1))


def test_rotate_mobility_roundtrip_and_components() -> None:
    rng = np.random.default_rng(2)
    y = rng.normal(size=(40, 2, 2)) + 1j * rng.normal(size=(40, 2, 2))
    g = math.radians(63.0)
    back = rotate_mobility(rotate_mobility(y, g), -g)
    np.testing.assert_allclose(back, y, atol=1e-14)
    # Explicit components: Y_nn = c^2 Y_vv + cs (Y_vl + Y_lv) + s^2 Y_ll
    c, s = math.cos(g), math.sin(g)
    ynt = rotate_mobility(y, g)
    np.testing.assert_allclose(ynt[:, 0, 0], c * c * y[:, 0, 0] + c * s * (y[:, 0, 1] + y[:, 1, 0]) + s * s * y[:, 1, 1])
    np.testing.assert_allclose(ynt[:, 0, 1], -c * s * y[:, 0, 0] + c * c * y[:, 0, 1] - s * s * y[:, 1, 0] + c * s * y[:, 1, 1])
    # a quarter turn exchanges the roles of v and l
    quarter = rotate_mobility(y, math.pi / 2)
    np.testing.assert_allclose(quarter[:, 0, 0], y[:, 1, 1], atol=1e-14)
    # one angle per frequency broadcasts
    angles = np.linspace(0, 1, 40)
    per = rotate_mobility(y, angles)
    np.testing.assert_allclose(per[7], rotate_mobility(y[7], angles[7]))
    with pytest.raises(ParameterError):
        rotate_mobility(np.zeros((3, 3)), 0.1)


def test_rotation_keeps_passivity() -> None:
    # A passive diagonal (v, l) mobility stays passive in (n, t): Re Y_nn, Re Y_tt >= 0.
    omega = np.linspace(1.0, 6e4, 500)
    y = np.zeros((500, 2, 2), complex)
    y[:, 0, 0] = 1j * omega / (1e9 - 200 * omega ** 2 + 1j * 1e3 * omega)
    y[:, 1, 1] = 1j * omega / (3e8 - 150 * omega ** 2 + 1j * 5e2 * omega)
    for g in (0.0, 0.3, 1.1):
        ynt = rotate_mobility(y, g)
        assert np.all(ynt[:, 0, 0].real >= 0.0) and np.all(ynt[:, 1, 1].real >= 0.0)


def test_contact_mobility_passive_springs() -> None:
    omega = np.linspace(0.0, 2 * math.pi * 1e4, 101)
    y = contact_mobility(omega, 1.2e9, 6e8)
    assert y.shape == (101, 2, 2)
    assert np.all(y.real == 0.0)
    assert np.all(y[1:, 0, 0].imag > 0.0) and np.all(y[1:, 1, 1].imag > 0.0)
    np.testing.assert_allclose(y[:, 0, 0], 1j * omega / 1.2e9)
    np.testing.assert_allclose(y[:, 1, 1], 1j * omega / 6e8)
    assert np.all(y[:, 0, 1] == 0.0) and np.all(y[:, 1, 0] == 0.0)
    rigid = contact_mobility(omega, math.inf, math.inf)
    assert np.all(rigid == 0.0)
    with pytest.raises(ParameterError) as err:
        contact_mobility(omega, 0.0, 1e8)
    assert err.value.field == 'contact.normal_stiffness_n_m'
