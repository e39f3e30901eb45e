"""Wheel/rail contact: Hertz ellipse, contact springs, Kalker coefficients, frames.

What the squeal model needs from contact mechanics (Chiello et al. 2022,
section 2.2; De Beer et al. 2003, section 3; Thompson 2009, ch. 5):

- the Hertz contact ellipse from the load and the principal curvatures
  (:func:`hertz_contact`), giving the linearised normal contact stiffness
  k_H = dN/d delta = 3N / (2 delta);
- Mindlin's tangential contact stiffness k_M of the same ellipse
  (:func:`tangential_contact_stiffness`); Chiello 2022 uses exactly these two
  springs as the contact mobilities Y_Cnn = i omega / k_H and
  Y_Ctt = i omega / k_M (:func:`contact_mobility`), De Beer 2003 takes the
  same contact springs from TWINS (Thompson 2009);
- Kalker's creepage coefficients C11, C22, C23 (:func:`kalker_coefficients`),
  which set the creep stiffness G a b C22 of the friction laws;
- the rotation of vertical/lateral mobilities into the contact's
  normal/tangential frame (:func:`rotate_mobility`).

Frame convention (doc/model.md, "Frames and signs"). e_v is the vertical axis,
compressive positive (pointing from the wheel into the rail), e_l the lateral
axis, positive in the direction in which the wheel slides over the rail. The
contact angle g is the inclination of the contact plane: 0 on the tread, large
(about 60-70 degrees) at the flange. The contact normal and tangent are

    n = cos(g) e_v + sin(g) e_l,     t = -sin(g) e_v + cos(g) e_l,

so components transform as (x_n, x_t) = T (x_v, x_l) with
T = [[cos g, sin g], [-sin g, cos g]], and mobilities as Y_nt = T Y_vl T^T.
Every 2x2 matrix of the model is ordered (n, t): index 0 normal, 1 tangential;
in the (v, l) frame index 0 is vertical, 1 lateral.

Hertz geometry convention: x is the rolling direction (semi-axis a), y the
lateral direction (semi-axis b). A radius is positive for a convex surface,
negative for a concave one (a hollow-worn tread, a flange root) and infinite
for a flat or conical direction (the rail is straight along x).

Units: SI. Loads N, radii and semi-axes m, curvatures 1/m, moduli and
pressures Pa, stiffnesses N/m, pulsations rad/s, mobilities m/(N s).

References:
- K. L. Johnson, Contact Mechanics, Cambridge University Press (1985):
  ch. 3 (elliptical pressure, Cerruti's tangential point force), ch. 4
  (Hertz theory, section 4.2 for the ellipse),
  section 7.2 (tangential loading, Cattaneo-Mindlin), ch. 8 (rolling, Kalker).
- R. D. Mindlin, Compliance of elastic bodies in contact, J. Appl. Mech. 16
  (1949) 259-268; Mindlin & Deresiewicz, J. Appl. Mech. 20 (1953) 327-344.
- J. J. Kalker, On the rolling contact of two elastic bodies in the presence
  of dry friction, PhD thesis, Delft (1967); Three-Dimensional Elastic Bodies
  in Rolling Contact, Kluwer (1990), appendix E (creepage coefficients).
- D. J. Thompson, Railway Noise and Vibration, Elsevier (2009), ch. 5.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from squeal_ros.model.numerics import Pchip, brentq
from squeal_ros.validation import ParameterError, check_choice, check_real

DIRECTIONS = ('lateral', 'longitudinal')


# ---------------------------------------------------------------------------
# Material
# ---------------------------------------------------------------------------

@dataclass(frozen=True)
class ElasticMaterial:
    """Isotropic linear elastic material.

    Attributes:
        youngs_modulus_pa: Young's modulus E, Pa (> 0).
        poisson_ratio: Poisson's ratio nu, in [0, 0.5).
    """

    youngs_modulus_pa: float
    poisson_ratio: float

    def __post_init__(self) -> None:
        check_real('material.youngs_modulus_pa', self.youngs_modulus_pa, 0.0, None, lo_open=True, unit='Pa')
        check_real('material.poisson_ratio', self.poisson_ratio, 0.0, 0.5, hi_open=True)

    @property
    def shear_modulus_pa(self) -> float:
        """Shear modulus G = E / (2 (1 + nu)), Pa."""
        return self.youngs_modulus_pa / (2.0 * (1.0 + self.poisson_ratio))

    @property
    def plane_strain_modulus_pa(self) -> float:
        """E / (1 - nu^2), Pa: one body's share of the contact modulus."""
        return self.youngs_modulus_pa / (1.0 - self.poisson_ratio ** 2)


#: Wheel and rail steel, E = 210 GPa, nu = 0.28 (Thompson 2009, ch. 5; the
#: two-disk rig paper, Table 1, gives nu = 0.28 for its cast steel).
STEEL = ElasticMaterial(youngs_modulus_pa=210e9, poisson_ratio=0.28)


def effective_modulus_pa(wheel: ElasticMaterial, rail: ElasticMaterial | None = None) -> float:
    """Contact modulus E* (Johnson section 4.2): 1/E* = (1-nu1^2)/E1 + (1-nu2^2)/E2, Pa."""
    rail = wheel if rail is None else rail
    return 1.0 / (1.0 / wheel.plane_strain_modulus_pa + 1.0 / rail.plane_strain_modulus_pa)


# ---------------------------------------------------------------------------
# Complete elliptic integrals with the small- and large-eccentricity care
# ---------------------------------------------------------------------------

def _elliptic(k2: float) -> tuple[float, float, float]:
    """K(e), E(e) and (K - E)/e^2 for e^2 = 1 - k2, k2 = (minor/major axis)^2.

    ``ellipkm1`` takes the complementary parameter, so K stays accurate for
    very slender ellipses (k2 -> 0, K ~ ln(4/k)); the series of (K - E)/e^2
    avoids the cancellation of the nearly circular contact (e^2 < 0.1).
    """
    from scipy.special import ellipe, ellipkm1  # where used: scipy.special costs ~0.3 s at start-up

    m = 1.0 - k2
    big_k = float(ellipkm1(k2))
    big_e = float(ellipe(m))
    if m < 0.1:
        # (K - E)/m = (pi/2) sum_{n>=1} c_n^2 (2n/(2n-1)) m^(n-1), c_n = (2n)!/(2^(2n) n!^2)
        # (hypergeometric series of K and E); 40 terms reach 1e-40 for m < 0.1.
        total, c, power = 0.0, 1.0, 1.0
        for n in range(1, 41):
            c *= (2 * n - 1) / (2 * n)
            total += c * c * (2 * n / (2 * n - 1)) * power
            power *= m
        k_minus_e_over_m = 0.5 * math.pi * total
    else:
        k_minus_e_over_m = (big_k - big_e) / m
    return big_k, big_e, k_minus_e_over_m


def _curvature_ratio(k: float) -> float:
    """B/A (larger over smaller relative curvature) of a Hertz ellipse with axis ratio k = minor/major.

    From the Hertz elliptical solution (Johnson ch. 3-4; a is the major
    semi-axis, along the smaller curvature A):
    A = p0 b (K - E) / (E* a^2 e^2),  B = p0 b (E a^2/b^2 - K) / (E* a^2 e^2).
    """
    k2 = k * k
    big_k, _, kme = _elliptic(k2)
    # With E = K - m (K - E)/m and 1/k^2 - 1 = m/k^2, (E/k^2 - K)/m = (K - (K - E)/m)/k^2,
    # which stays accurate as k -> 1.
    return (big_k - kme) / k2 / kme


# ---------------------------------------------------------------------------
# Hertz
# ---------------------------------------------------------------------------

@dataclass(frozen=True)
class HertzContact:
    """Hertz elliptical contact of wheel and rail.

    Attributes:
        normal_load_n: normal load N, N.
        semi_axis_a_m: semi-axis a along the rolling direction x, m.
        semi_axis_b_m: semi-axis b in the lateral direction y, m.
        approach_m: mutual approach delta of distant points, m.
        max_pressure_pa: maximum contact pressure p0 = 3N / (2 pi a b), Pa.
        normal_stiffness_n_m: linearised normal contact stiffness
            k_H = dN/d delta = 3N / (2 delta), N/m (N is proportional to
            delta^(3/2)).
        curvature_a_per_m: relative curvature A = (1/R_wx + 1/R_rx) / 2 in
            the rolling direction, 1/m (Johnson section 4.2).
        curvature_b_per_m: relative curvature B = (1/R_wy + 1/R_ry) / 2 in
            the lateral direction, 1/m.
        effective_modulus_pa: contact modulus E*, Pa.
    """

    normal_load_n: float
    semi_axis_a_m: float
    semi_axis_b_m: float
    approach_m: float
    max_pressure_pa: float
    normal_stiffness_n_m: float
    curvature_a_per_m: float
    curvature_b_per_m: float
    effective_modulus_pa: float

    @property
    def axis_ratio(self) -> float:
        """a / b (> 1 when the ellipse is longer in the rolling direction)."""
        return self.semi_axis_a_m / self.semi_axis_b_m

    @property
    def area_m2(self) -> float:
        """Contact area pi a b, m^2."""
        return math.pi * self.semi_axis_a_m * self.semi_axis_b_m

    def pressure_pa(self, x_m: ArrayLike, y_m: ArrayLike) -> NDArray[np.float64]:
        """Hertz pressure p0 sqrt(1 - x^2/a^2 - y^2/b^2) (0 outside), Pa."""
        x = np.asarray(x_m, dtype=float)
        y = np.asarray(y_m, dtype=float)
        r2 = (x / self.semi_axis_a_m) ** 2 + (y / self.semi_axis_b_m) ** 2
        return self.max_pressure_pa * np.sqrt(np.clip(1.0 - r2, 0.0, None))


def _check_radius(field: str, value: float) -> float:
    v = check_real(field, value, allow_inf=True, unit='m')
    if v == 0.0:
        raise ParameterError(field, value, 'a non-zero radius in m (positive convex, negative concave, inf flat)')
    return v


def hertz_contact(
    normal_load_n: float,
    wheel_rolling_radius_m: float,
    rail_transverse_radius_m: float,
    wheel_transverse_radius_m: float = math.inf,
    rail_longitudinal_radius_m: float = math.inf,
    material: ElasticMaterial = STEEL,
    rail_material: ElasticMaterial | None = None,
) -> HertzContact:
    """Hertz contact ellipse of a wheel on a rail.

    The eccentricity e of the ellipse is solved from the curvature ratio B/A
    with complete elliptic integrals (Johnson 1985, ch. 3-4; no table), then

        a^3 = 3 N (K - E) / (2 pi e^2 E* A)   (a along the smaller curvature),
        p0 = 3 N / (2 pi a b),  delta = p0 b K / E*,  k_H = 3 N / (2 delta).

    Args:
        normal_load_n: normal load N > 0, N.
        wheel_rolling_radius_m: wheel rolling radius (curvature along x), m.
        rail_transverse_radius_m: rail head transverse radius (along y), m,
            e.g. 0.3 m for the UIC60 crown.
        wheel_transverse_radius_m: wheel profile radius along y, m; inf for a
            conical tread, negative for a concave (worn) profile.
        rail_longitudinal_radius_m: rail radius along x, m; inf (straight).
        material: wheel material (also the rail's unless ``rail_material``).
        rail_material: rail material when it differs from the wheel's.

    Raises:
        ParameterError: bad load or radius, or curvatures that give no
            elliptical contact (A <= 0 or B <= 0: conformal or concave-on-flat).
    """
    load = check_real('contact.normal_load_n', normal_load_n, 0.0, None, lo_open=True, unit='N')
    r_wx = _check_radius('contact.wheel_rolling_radius_m', wheel_rolling_radius_m)
    r_ry = _check_radius('contact.rail_transverse_radius_m', rail_transverse_radius_m)
    r_wy = _check_radius('contact.wheel_transverse_radius_m', wheel_transverse_radius_m)
    r_rx = _check_radius('contact.rail_longitudinal_radius_m', rail_longitudinal_radius_m)
    curv_a = 0.5 * (1.0 / r_wx + 1.0 / r_rx)
    curv_b = 0.5 * (1.0 / r_wy + 1.0 / r_ry)
    if not curv_a > 0.0:
        raise ParameterError('contact.wheel_rolling_radius_m', wheel_rolling_radius_m,
                             'radii giving a positive relative curvature A = (1/R_wx + 1/R_rx)/2',
                             f'A = {curv_a:g} 1/m')
    if not curv_b > 0.0:
        raise ParameterError('contact.wheel_transverse_radius_m', wheel_transverse_radius_m,
                             'radii giving a positive relative curvature B = (1/R_wy + 1/R_ry)/2',
                             f'B = {curv_b:g} 1/m (a concave wheel profile must be less curved than the rail head)')
    e_star = effective_modulus_pa(material, rail_material)
    small, large = min(curv_a, curv_b), max(curv_a, curv_b)
    ratio = large / small
    if ratio - 1.0 < 1e-13:
        k = 1.0
    else:
        # B/A grows monotonically from 1 (k = 1) as k -> 0; bracket in ln k.
        lo = -1.0
        while _curvature_ratio(math.exp(lo)) < ratio:
            lo *= 2.0
            if lo < -60.0:
                raise ParameterError('contact.rail_transverse_radius_m', rail_transverse_radius_m,
                                     'curvatures with B/A below 1e20', f'B/A = {ratio:g}')
        ln_k = brentq(lambda t: _curvature_ratio(math.exp(t)) - ratio, lo, 0.0, xtol=1e-15, rtol=1e-15)
        k = math.exp(ln_k)
    big_k, _, kme = _elliptic(k * k)
    major = (3.0 * load * kme / (2.0 * math.pi * e_star * small)) ** (1.0 / 3.0)
    minor = k * major
    p0 = 3.0 * load / (2.0 * math.pi * major * minor)
    delta = p0 * minor * big_k / e_star
    a, b = (major, minor) if curv_a <= curv_b else (minor, major)
    return HertzContact(
        normal_load_n=load,
        semi_axis_a_m=a,
        semi_axis_b_m=b,
        approach_m=delta,
        max_pressure_pa=p0,
        normal_stiffness_n_m=1.5 * load / delta,
        curvature_a_per_m=curv_a,
        curvature_b_per_m=curv_b,
        effective_modulus_pa=e_star,
    )


# ---------------------------------------------------------------------------
# Tangential (Mindlin) stiffness
# ---------------------------------------------------------------------------

def _tangential_compliance_one_body(
    hertz: HertzContact, material: ElasticMaterial, direction: str,
) -> float:
    """Tangential displacement per unit force of one half-space, m/N.

    The Cattaneo-Mindlin traction q = q0 (1 - x^2/a^2 - y^2/b^2)^(-1/2) gives
    a uniform tangential displacement; integrating Cerruti's point-force
    solution u_x = Q/(2 pi G rho) ((1 - nu) + nu x^2/rho^2) (Johnson ch. 2-3)
    over the ellipse, with a the major semi-axis and e^2 = 1 - b^2/a^2:

        along the major axis: u = Q / (2 pi G a) [(1 - nu) K + nu (K - E)/e^2],
        along the minor axis: u = Q / (2 pi G a) [(1 - nu) K + nu (E - (1 - e^2) K)/e^2].

    For the circle both reduce to Mindlin's u = Q (2 - nu) / (8 G a)
    (Johnson section 7.2).
    """
    a, b = hertz.semi_axis_a_m, hertz.semi_axis_b_m
    major, minor = max(a, b), min(a, b)
    big_k, _, kme = _elliptic((minor / major) ** 2)
    nu = material.poisson_ratio
    along_x = direction == 'longitudinal'
    along_major = along_x == (a >= b)
    shape = kme if along_major else big_k - kme  # (E - (1-e^2)K)/e^2 = K - (K-E)/e^2
    return ((1.0 - nu) * big_k + nu * shape) / (2.0 * math.pi * material.shear_modulus_pa * major)


def tangential_contact_stiffness(
    hertz: HertzContact,
    material: ElasticMaterial = STEEL,
    direction: str = 'lateral',
    *,
    rail_material: ElasticMaterial | None = None,
    load_ratio: float = 0.0,
) -> float:
    """Mindlin's tangential contact stiffness k_M of the Hertz ellipse, N/m.

    The contact spring Chiello 2022 (section 2.2, Y_Ctt = 1/k_M) and De Beer
    2003 (section 3, via TWINS) put in series with the wheel and rail. Full
    stick (initial tangent) stiffness from the elliptical Cattaneo-Mindlin
    traction (see :func:`_tangential_compliance_one_body`), wheel and rail
    compliances in series; for identical bodies and a circle
    k_M = 4 G a / (2 - nu) (Johnson section 7.2). With a steady tangential
    load T, Mindlin's tangent stiffness falls as (1 - T/(mu N))^(1/3)
    (Johnson section 7.2, Mindlin & Deresiewicz 1953).

    Args:
        hertz: the contact ellipse.
        material: wheel material (also the rail's unless ``rail_material``).
        direction: 'lateral' (along b, the squeal direction) or 'longitudinal'.
        rail_material: rail material when it differs.
        load_ratio: T / (mu N) of the steady tangential load, in [0, 1).
    """
    check_choice('contact.direction', direction, DIRECTIONS)
    ratio = check_real('contact.load_ratio', load_ratio, 0.0, 1.0, hi_open=True)
    rail = material if rail_material is None else rail_material
    compliance = (_tangential_compliance_one_body(hertz, material, direction)
                  + _tangential_compliance_one_body(hertz, rail, direction))
    return (1.0 - ratio) ** (1.0 / 3.0) / compliance


# ---------------------------------------------------------------------------
# Kalker's creepage coefficients
# ---------------------------------------------------------------------------

class KalkerCoefficients(NamedTuple):
    """Kalker's creepage and spin coefficients (dimensionless).

    c11: longitudinal, c22: lateral, c23: lateral/spin coupling.
    Creep forces F_x = -G a b C11 xi_x, F_y = -G a b (C22 xi_y + sqrt(ab) C23 phi).
    """

    c11: NDArray[np.float64] | float
    c22: NDArray[np.float64] | float
    c23: NDArray[np.float64] | float


# Kalker (1967), reproduced in Kalker (1990), appendix E (transcription
# cross-checked against a second public transcription and against the
# slender-ellipse asymptotes below, see the tests). Columns:
# g = a/b = 0.1 ... 1.0, then a/b = 1/0.9 ... 1/0.1 (the table lists b/a).
_KALKER_POISSON = np.array([0.0, 0.25, 0.5])
_KALKER_A_OVER_B = np.array([0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0,
                             1 / 0.9, 1 / 0.8, 1 / 0.7, 1 / 0.6, 1 / 0.5, 1 / 0.4, 1 / 0.3, 1 / 0.2, 1 / 0.1])
_KALKER_C11 = np.array([
    [2.51, 2.59, 2.68, 2.78, 2.88, 2.98, 3.09, 3.19, 3.29, 3.40, 3.51, 3.65, 3.82, 4.06, 4.37, 4.84, 5.57, 6.96, 10.7],
    [3.31, 3.37, 3.44, 3.53, 3.62, 3.72, 3.81, 3.91, 4.01, 4.12, 4.22, 4.36, 4.54, 4.78, 5.10, 5.57, 6.34, 7.78, 11.7],
    [4.85, 4.81, 4.80, 4.82, 4.83, 4.91, 4.97, 5.05, 5.12, 5.20, 5.30, 5.42, 5.58, 5.80, 6.11, 6.57, 7.34, 8.82, 12.9],
])
_KALKER_C22 = np.array([
    [2.51, 2.59, 2.68, 2.78, 2.88, 2.98, 3.09, 3.19, 3.29, 3.40, 3.51, 3.65, 3.82, 4.06, 4.37, 4.84, 5.57, 6.96, 10.7],
    [2.52, 2.63, 2.75, 2.88, 3.01, 3.14, 3.28, 3.41, 3.54, 3.67, 3.81, 3.99, 4.21, 4.50, 4.90, 5.48, 6.40, 8.14, 12.8],
    [2.53, 2.66, 2.81, 2.98, 3.14, 3.31, 3.48, 3.65, 3.82, 3.98, 4.16, 4.39, 4.67, 5.04, 5.56, 6.31, 7.51, 9.79, 16.0],
])
_KALKER_C23 = np.array([
    [0.334, 0.483, 0.607, 0.720, 0.827, 0.930, 1.03, 1.13, 1.23, 1.33, 1.44, 1.58, 1.76, 2.01, 2.35, 2.88, 3.79, 5.72, 12.2],
    [0.473, 0.603, 0.715, 0.823, 0.929, 1.03, 1.14, 1.25, 1.36, 1.47, 1.59, 1.75, 1.95, 2.23, 2.62, 3.24, 4.32, 6.63, 14.6],
    [0.731, 0.809, 0.889, 0.977, 1.07, 1.18, 1.29, 1.40, 1.51, 1.63, 1.77, 1.94, 2.18, 2.50, 2.96, 3.70, 5.01, 7.89, 18.0],
])
_G_MIN, _G_MAX = 0.1, 10.0


def kalker_asymptotes(a_over_b: ArrayLike, poisson_ratio: float) -> KalkerCoefficients:
    """Kalker's analytic limits of C11, C22, C23 for slender ellipses.

    For a/b -> 0 (ellipse long across the rolling direction), g = a/b:
        C11 = pi^2 / (4 (1 - nu)),  C22 = pi^2 / 4,
        C23 = pi sqrt(g) / (3 (1 - nu)) (1 + nu (ln(16/g^2)/2 + ln 4 - 5)).
    For b/a -> 0, g = b/a and L = ln(16/g^2):
        C11 = 2 pi / (g (L - 2 nu)) (1 + (3 - ln 4)/(L - 2 nu)),
        C22 = 2 pi / (g W) (1 + (1 - nu)(3 - ln 4)/W),  W = (1 - nu) L + 2 nu,
        C23 = 2 pi / (3 g^(3/2) ((1 - nu) L - 2 + 4 nu)).
    (Kalker 1967; Kalker 1990, appendix E.) Vectorised over ``a_over_b``.
    """
    ratio = np.asarray(a_over_b, dtype=float)
    nu = float(poisson_ratio)
    narrow = ratio <= 1.0  # a/b small
    g = np.where(narrow, ratio, 1.0 / ratio)
    big_l = np.log(16.0 / g ** 2)
    c11_n = np.full_like(g, math.pi ** 2 / (4.0 * (1.0 - nu)))
    c22_n = np.full_like(g, math.pi ** 2 / 4.0)
    c23_n = math.pi * np.sqrt(g) / (3.0 * (1.0 - nu)) * (1.0 + nu * (0.5 * big_l + math.log(4.0) - 5.0))
    shifted = big_l - 2.0 * nu
    weighted = (1.0 - nu) * big_l + 2.0 * nu
    c11_l = 2.0 * math.pi / (g * shifted) * (1.0 + (3.0 - math.log(4.0)) / shifted)
    c22_l = 2.0 * math.pi / (g * weighted) * (1.0 + (1.0 - nu) * (3.0 - math.log(4.0)) / weighted)
    c23_l = 2.0 * math.pi / (3.0 * g ** 1.5 * ((1.0 - nu) * big_l - 2.0 + 4.0 * nu))
    return KalkerCoefficients(
        np.where(narrow, c11_n, c11_l), np.where(narrow, c22_n, c22_l), np.where(narrow, c23_n, c23_l))


@cache
def _kalker_interpolants() -> tuple[tuple[Pchip, ...], ...]:
    """PCHIP in ln(a/b) of each Kalker table row, [C11, C22, C23][nu row], built on first use."""
    return tuple(tuple(Pchip(np.log(_KALKER_A_OVER_B), row) for row in table)
                 for table in (_KALKER_C11, _KALKER_C22, _KALKER_C23))


def kalker_coefficients(a_over_b: ArrayLike, poisson_ratio: float) -> KalkerCoefficients:
    """Kalker's creepage coefficients C11, C22, C23 for a contact ellipse.

    Interpolated from Kalker's table (nu = 0, 0.25, 0.5; a/b from 0.1 to 10):
    monotone cubic (PCHIP) in ln(a/b), exact at the tabulated nodes, and
    linear in nu. Outside 0.1 <= a/b <= 10 the slender-ellipse asymptotes of
    :func:`kalker_asymptotes` are used, scaled to meet the table at its end
    (so the result stays continuous; the scale differs from 1 by at most 10 %).

    Args:
        a_over_b: semi-axis ratio a/b (a along rolling), > 0; scalar or array.
        poisson_ratio: nu in [0, 0.5].

    Returns:
        KalkerCoefficients of floats (scalar input) or arrays.
    """
    nu = check_real('contact.poisson_ratio', poisson_ratio, 0.0, 0.5)
    ratio = np.asarray(a_over_b, dtype=float)
    if not np.all(np.isfinite(ratio)) or np.any(ratio <= 0.0):
        raise ParameterError('contact.a_over_b', a_over_b, 'finite semi-axis ratios > 0')
    j = 0 if nu <= 0.25 else 1
    w = (nu - _KALKER_POISSON[j]) / (_KALKER_POISSON[j + 1] - _KALKER_POISSON[j])
    clipped = np.clip(ratio, _G_MIN, _G_MAX)
    log_g = np.log(clipped)
    values = [(1.0 - w) * rows[j](log_g) + w * rows[j + 1](log_g) for rows in _kalker_interpolants()]
    outside = (ratio < _G_MIN) | (ratio > _G_MAX)
    if np.any(outside):
        asym = kalker_asymptotes(ratio, nu)
        edge = kalker_asymptotes(clipped, nu)
        values = [np.where(outside, v * a / e, v) for v, a, e in zip(values, asym, edge)]
    if ratio.ndim == 0:
        return KalkerCoefficients(*(float(v) for v in values))
    return KalkerCoefficients(*values)


def creep_stiffness_n(
    hertz: HertzContact, material: ElasticMaterial = STEEL, direction: str = 'lateral',
) -> float:
    """Linear (Kalker) creep stiffness G a b C_ii, N per unit creepage.

    'lateral' gives G a b C22, the creep_stiffness_n of the friction laws
    (De Beer 2003 eq. 2, s' = s G a b C22 / (mu0 F0)); 'longitudinal' gives
    G a b C11.
    """
    check_choice('contact.direction', direction, DIRECTIONS)
    coeffs = kalker_coefficients(hertz.axis_ratio, material.poisson_ratio)
    c = coeffs.c22 if direction == 'lateral' else coeffs.c11
    return material.shear_modulus_pa * hertz.semi_axis_a_m * hertz.semi_axis_b_m * float(c)


# ---------------------------------------------------------------------------
# Frames and contact mobility
# ---------------------------------------------------------------------------

def rotation_vl_to_nt(contact_angle_rad: ArrayLike) -> NDArray[np.float64]:
    """Rotation T from (vertical, lateral) to (normal, tangential) components.

    T = [[cos g, sin g], [-sin g, cos g]], so (x_n, x_t) = T (x_v, x_l) with
    n = cos g e_v + sin g e_l, t = -sin g e_v + cos g e_l (module docstring).
    Shape (..., 2, 2) for an array of angles (rad).
    """
    g = np.asarray(contact_angle_rad, dtype=float)
    c, s = np.cos(g), np.sin(g)
    return np.stack([np.stack([c, s], axis=-1), np.stack([-s, c], axis=-1)], axis=-2)


def rotate_mobility(mobility_vl: ArrayLike, contact_angle_rad: ArrayLike) -> NDArray[np.complex128]:
    """Mobility matrix in the contact frame, Y_nt = T Y_vl T^T.

    Args:
        mobility_vl: (..., 2, 2) mobilities in the (vertical, lateral) frame,
            m/(N s), e.g. one matrix per frequency.
        contact_angle_rad: contact angle g, rad; scalar or broadcastable to
            the leading shape of ``mobility_vl``.

    Returns:
        (..., 2, 2) complex mobilities ordered (normal, tangential).
    """
    y = np.asarray(mobility_vl)
    if y.shape[-2:] != (2, 2):
        raise ParameterError('contact.mobility_vl', y.shape, 'an array of shape (..., 2, 2)')
    t = rotation_vl_to_nt(contact_angle_rad)
    return t @ y @ np.swapaxes(t, -1, -2)


def contact_mobility(
    omega_rad_s: ArrayLike, normal_stiffness_n_m: float, tangential_stiffness_n_m: float,
) -> NDArray[np.complex128]:
    """Mobility of the contact springs, diag(i omega / k_H, i omega / k_M).

    Chiello 2022 section 2.2 (Y_Cnn, Y_Ctt), De Beer 2003 eqs 6-7 (Y_Cx, Y_Cy).
    The springs are massless and lossless, so Re Y = 0 and Im Y >= 0 for
    omega >= 0. An infinite stiffness (rigid contact) gives 0.

    Args:
        omega_rad_s: pulsations, rad/s, any shape (...).
        normal_stiffness_n_m: k_H > 0, N/m (inf allowed).
        tangential_stiffness_n_m: k_M > 0, N/m (inf allowed).

    Returns:
        (..., 2, 2) complex mobilities in the (n, t) frame, m/(N s).
    """
    k_n = check_real('contact.normal_stiffness_n_m', normal_stiffness_n_m, 0.0, None,
                     lo_open=True, allow_inf=True, unit='N/m')
    k_t = check_real('contact.tangential_stiffness_n_m', tangential_stiffness_n_m, 0.0, None,
                     lo_open=True, allow_inf=True, unit='N/m')
    omega = np.asarray(omega_rad_s, dtype=float)
    out = np.zeros(omega.shape + (2, 2), dtype=complex)
    out[..., 0, 0] = 1j * omega / k_n
    out[..., 1, 1] = 1j * omega / k_t
    return out
