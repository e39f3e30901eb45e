"""Radiation efficiency, sound power and receiver levels of wheel modes."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.special import gamma, jv

from squeal_ros.acoustics import AIR_DENSITY_KG_M3, SPEED_OF_SOUND_M_S
from squeal_ros.model.radiation import (
    WheelRadiator,
    load_receiver,
    low_frequency_coefficient,
    low_frequency_exponent,
    mode_sound,
    radiation_efficiency,
    receiver_from_dict,
    sound_power_level_db,
    sound_power_w,
    space_averaged_mean_square_velocity,
    spl_at_receiver,
    spl_at_receiver_dba,
    total_level_db,
    transition_ka,
)
from squeal_ros.validation import ParameterError

A = 0.43  # metro wheel radius, m (Chiello 2022 sec. 3.1)
C0 = SPEED_OF_SOUND_M_S
RHO_C = AIR_DENSITY_KG_M3 * SPEED_OF_SOUND_M_S


def freq_of_ka(ka, a=A):
    return np.asarray(ka) * C0 / (2.0 * math.pi * a)


def _beta(n):
    """Potential-jump coefficient of a disk with axial velocity (r/a)^n cos(n theta)."""
    return 2.0 * math.factorial(n) / (math.sqrt(math.pi) * gamma(n + 1.5))


def test_potential_jump_reproduces_lambs_added_mass_and_rotary_inertia():
    # Classical disk values (Lamb 1932; Newman 1977 ch. 4): broadside added mass
    # m_a = 8/3 rho a^3; rotation about a diameter J_a = 16/45 rho a^5 (rho = a = 1 here). Kinetic energy
    # of the fluid T = rho/2 * int(jump * normal velocity) dS.
    m_a = _beta(0) * 2.0 * math.pi * quad(lambda t: math.sqrt(1 - t * t) * t, 0, 1)[0]
    assert m_a == pytest.approx(8.0 / 3.0, rel=1e-10)
    j_a = _beta(1) * math.pi * quad(lambda t: t**3 * math.sqrt(1 - t * t), 0, 1)[0]
    assert j_a == pytest.approx(16.0 / 45.0, rel=1e-10)


def test_piston_disk_coefficient_from_lambs_added_mass():
    # Compact rigid disk oscillating broadside with velocity U: dipole of
    # strength D = (m_a / rho) U = 8/3 a^3 U radiating W = rho c k^4 |D|^2 / (24 pi)
    # (peak amplitudes); both faces S = 2 pi a^2 with <v^2> = U^2 / 2.
    ka = 1e-3
    k = ka / A
    d = 8.0 / 3.0 * A**3
    w = k**4 * d**2 / (24.0 * math.pi)  # per rho c U^2
    sigma = w / (2.0 * math.pi * A**2 * 0.5)
    assert sigma / ka**4 == pytest.approx(8.0 / (27.0 * math.pi**2), rel=1e-12)
    assert radiation_efficiency(freq_of_ka(ka), 0, A) == pytest.approx(sigma, rel=1e-9)
    assert low_frequency_coefficient(0) == pytest.approx(8.0 / (27.0 * math.pi**2), rel=1e-12)


@pytest.mark.parametrize('n', [0, 1, 2, 3, 4])
def test_axial_coefficient_against_far_field_quadrature(n):
    # Far field of the dipole layer with jump omega rho beta_n V a (r/a)^n sqrt(1-(r/a)^2)
    # cos(n theta), integrated numerically over the sphere, at small ka.
    ka = 0.05

    def hankel(q):  # int_0^1 t^(n+1) sqrt(1-t^2) J_n(q t) dt
        return quad(lambda t: t ** (n + 1) * math.sqrt(1 - t * t) * jv(n, q * t), 0, 1, epsabs=0, epsrel=1e-11)[0]

    polar = quad(lambda th: math.cos(th) ** 2 * hankel(ka * math.sin(th)) ** 2 * math.sin(th),
                 0, math.pi, epsabs=0, epsrel=1e-10)[0]
    azimuth = 2.0 * math.pi if n == 0 else math.pi
    # W / (rho c V^2 a^2) = (1/2) (ka beta_n / 2)^2 (ka)^2 * polar * azimuth
    w = 0.5 * (ka * _beta(n) / 2.0) ** 2 * ka**2 * polar * azimuth
    sv2 = math.pi / (n + 1) * (1.0 if n == 0 else 0.5)  # S <v^2> / (V^2 a^2)
    sigma_num = w / sv2
    # Leading-order correction of the Bessel series is O((ka)^2 / (2n+5)).
    assert radiation_efficiency(freq_of_ka(ka), n, A) == pytest.approx(sigma_num, rel=2e-3)
    assert low_frequency_coefficient(n) * ka ** (2 * n + 4) == pytest.approx(sigma_num, rel=2e-3)


@pytest.mark.parametrize('n', [0, 1, 2, 3])
def test_radial_coefficient_against_monopole_ring_quadrature(n):
    # Ring of monopoles, radius a, width b, radial velocity V cos(n theta):
    # W = rho omega^2 (2 pi V b a)^2 / (32 pi^2 c) * int J_n^2(ka sin th) cos^2(n phi) dOmega.
    b = 0.135
    ka = 0.05
    polar = quad(lambda th: jv(n, ka * math.sin(th)) ** 2 * math.sin(th), 0, math.pi, epsabs=0, epsrel=1e-11)[0]
    azimuth = 2.0 * math.pi if n == 0 else math.pi
    k = ka / A
    w = k**2 * (2 * math.pi * b * A) ** 2 / (32 * math.pi**2) * polar * azimuth  # per rho c V^2
    sv2 = 2 * math.pi * A * b * 0.5 * (1.0 if n == 0 else 0.5)
    sigma_num = w / sv2
    got = radiation_efficiency(freq_of_ka(ka), n, A, family='radial', tyre_width_m=b)
    assert got == pytest.approx(sigma_num, rel=2e-3)
    if n == 0:  # pulsating ring, compact monopole: sigma = (ka)^2 b / (2a)
        assert got == pytest.approx(ka**2 * b / (2 * A), rel=1e-3)


@pytest.mark.parametrize('family', ['axial', 'radial'])
@pytest.mark.parametrize('n', [0, 1, 2, 4, 6])
def test_low_frequency_slope_and_high_frequency_limit(family, n):
    kac = float(transition_ka(n, family, 0.135 / A))
    p = 2 * n + (4 if family == 'axial' else 2)
    assert float(low_frequency_exponent(n, family)) == p
    f1, f2 = freq_of_ka(0.01 * kac), freq_of_ka(0.02 * kac)
    s1, s2 = radiation_efficiency([f1, f2], n, A, family)
    slope_db_per_decade = 10.0 * math.log10(s2 / s1) / math.log10(2.0)
    assert slope_db_per_decade == pytest.approx(10.0 * p, rel=1e-3)  # 20 dB/decade x (n+2) axial
    # Well above the transition: within 1 % of 1 at 10 ka_c, never above 1,
    # approaching it as 1 - (ka_c/ka)^p.
    s_hi = radiation_efficiency(freq_of_ka([3.0 * kac, 10.0 * kac, 50.0 * kac]), n, A, family)
    assert s_hi[1] > 0.99 and np.all(s_hi <= 1.0)
    assert 1.0 - s_hi[2] <= 1.001 * 50.0 ** (-p)
    if family == 'axial':  # p >= 4: within 2 % already at 3 ka_c
        assert s_hi[0] > 0.98
    assert float(radiation_efficiency(freq_of_ka(kac), n, A, family)) == pytest.approx(0.5)


def test_transition_ka_grows_with_nodal_diameters():
    # Axial n = 0..4: 2.40, 3.64, 4.62, 5.51, 6.36 (the fall below ka ~ n + 2).
    np.testing.assert_allclose(transition_ka(np.arange(5)), [2.402, 3.644, 4.625, 5.513, 6.359], atol=2e-3)


def test_efficiency_monotonic_in_frequency_and_decreasing_in_n():
    f = np.geomspace(20.0, 20e3, 400)
    n = np.arange(9)[:, None]
    sigma = radiation_efficiency(f[None, :], n, A)
    assert sigma.shape == (9, 400)
    unsaturated = sigma[:, 1:] < 1.0 - 1e-12
    assert np.all(np.diff(sigma, axis=1)[unsaturated] > 0.0)
    assert np.all(np.diff(sigma, axis=1) >= 0.0)
    # More nodal diameters radiate less at the same ka wherever sigma_n < 0.99;
    # the interpolation x/(1+x) reverses the order only where both are within
    # 1 % of 1.
    lower, higher = sigma[:-1], sigma[1:]
    meaningful = lower < 0.99
    assert np.all(higher[meaningful] < lower[meaningful])
    reversed_order = higher > lower
    assert np.any(reversed_order)  # the documented limitation exists ...
    assert np.all(lower[reversed_order] >= 0.99)  # ... and stays above 0.99
    assert np.all((higher - lower)[reversed_order] < 0.01)


def test_mean_square_velocity_of_a_mass_normalised_plate_mode():
    # Uniform annular plate (hub radius 0.09 m), mode shape (r/a)^2 cos(2 theta)
    # mass-normalised numerically; time-averaged mean square over the surface.
    surface_density = 60.0  # kg/m^2
    r = np.linspace(0.09, A, 400)
    th = np.linspace(0.0, 2 * np.pi, 361)[:-1]
    rr, tt = np.meshgrid(r, th, indexing='ij')
    d_area = rr * (r[1] - r[0]) * (th[1] - th[0])
    shape = (rr / A) ** 2 * np.cos(2 * tt)
    mass = surface_density * d_area.sum()
    phi = shape / np.sqrt(surface_density * np.sum(shape**2 * d_area))  # 1/sqrt(kg)
    qdot = 0.3 - 0.4j  # m sqrt(kg)/s, |qdot| = 0.5
    t = np.linspace(0.0, 1.0, 64, endpoint=False)  # one period
    v = np.real(qdot * phi[..., None] * np.exp(2j * np.pi * t))
    v2 = np.sum(np.mean(v**2, axis=-1) * d_area) / d_area.sum()
    assert space_averaged_mean_square_velocity(qdot, mass) == pytest.approx(v2, rel=1e-9)
    assert v2 == pytest.approx(0.25 / (2.0 * mass), rel=1e-9)
    rms = abs(qdot) / math.sqrt(2.0)
    assert space_averaged_mean_square_velocity(rms, mass, amplitude='rms') == pytest.approx(v2, rel=1e-12)


def test_power_level_scales_as_20_lg_amplitude():
    rad = WheelRadiator.disk(A, 240.0)
    q = np.array([0.1, 0.2, 0.4, 1.0])
    lw = mode_sound(1856.0, q, 4, rad).level_db
    np.testing.assert_allclose(np.diff(lw[:3]), 20 * math.log10(2.0), rtol=1e-12)  # 6.02 dB per doubling
    assert lw[3] - lw[0] == pytest.approx(20.0, rel=1e-12)
    assert 20 * math.log10(2.0) == pytest.approx(6.0206, abs=1e-4)


def test_sound_power_example_by_hand():
    # 0.43 m wheel, axial mode with 4 nodal diameters at 2 kHz, 1 m/s rms:
    # ka = 2 pi 2000 0.43 / 343 = 15.752, x = C_4 ka^12 = 5.3e4, sigma = 0.99998;
    # S = 0.9 * 2 pi 0.43^2 = 1.04558 m^2; rho c = 1.204 * 343 = 412.97 rayl.
    sigma = float(radiation_efficiency(2000.0, 4, A))
    assert sigma == pytest.approx(0.99998, abs=1e-5)
    s = 0.9 * 2 * math.pi * 0.43**2
    w_hand = 412.972 * 1.045585 * 0.99998 * 1.0**2
    lw_hand = 10 * math.log10(w_hand / 1e-12)
    assert lw_hand == pytest.approx(146.353, abs=1e-3)
    assert float(sound_power_w(1.0, s, sigma)) == pytest.approx(w_hand, rel=1e-5)
    assert float(sound_power_level_db(sound_power_w(1.0, s, sigma))) == pytest.approx(lw_hand, abs=1e-4)
    # Same through the modal chain: <v^2> = 1 m^2/s^2 needs |qdot| = sqrt(2 M).
    rad = WheelRadiator.disk(A, 240.0)
    tone = mode_sound(2000.0, math.sqrt(2 * 240.0), 4, rad)
    assert float(tone.mean_square_velocity_m2_s2) == pytest.approx(1.0, rel=1e-12)
    assert float(tone.level_db) == pytest.approx(lw_hand, abs=1e-4)
    # A radial mode radiates from the running surface 2 pi a b.
    assert rad.area_m2('radial') == pytest.approx(2 * math.pi * 0.43 * 0.135)
    lw_rad = float(mode_sound(2000.0, math.sqrt(2 * 240.0), 2, rad, 'radial').level_db)
    sig_rad = float(radiation_efficiency(2000.0, 2, A, 'radial'))
    assert lw_rad == pytest.approx(10 * math.log10(RHO_C * rad.area_m2('radial') * sig_rad / 1e-12), abs=1e-9)


def test_level_at_receiver_over_reflecting_ground():
    # 100 - 10 lg(2 pi 7.5^2) = 100 - 25.483 = 74.517 dB re 20 uPa.
    expected = 100 - 10 * math.log10(2 * math.pi * 56.25)
    assert float(spl_at_receiver(100.0, 7.5)) == pytest.approx(expected, abs=1e-12)
    assert float(spl_at_receiver(100.0, 7.5)) == pytest.approx(74.517, abs=1e-3)
    assert float(spl_at_receiver(100.0, 7.5, 'free')) == pytest.approx(74.517 - 3.0103, abs=1e-3)
    # 6 dB per doubling of distance.
    assert float(spl_at_receiver(100.0, 15.0) - spl_at_receiver(100.0, 7.5)) == pytest.approx(-6.0206, abs=1e-4)
    # A-weighting: 0 dB at 1 kHz, +1.2 dB at 2 kHz, -3.2 dB at 500 Hz (IEC 61672-1 table).
    lp = float(spl_at_receiver(100.0, 7.5))
    dba = spl_at_receiver_dba(100.0, [1000.0, 2000.0, 500.0], 7.5)
    np.testing.assert_allclose(dba - lp, [0.0, 1.2, -3.2], atol=0.05)


def test_total_level_sums_energies():
    assert float(total_level_db([80.0, 80.0])) == pytest.approx(83.0103, abs=1e-4)
    assert float(total_level_db([80.0, 70.0])) == pytest.approx(10 * math.log10(1e8 + 1e7), abs=1e-9)
    assert float(total_level_db([-np.inf, 70.0])) == pytest.approx(70.0)
    assert float(total_level_db([])) == -np.inf
    assert float(total_level_db([-np.inf])) == -np.inf
    per_receiver = total_level_db([[80.0, 80.0, 80.0], [60.0, -np.inf, -np.inf]], axis=1)
    np.testing.assert_allclose(per_receiver, [80 + 10 * math.log10(3), 60.0])


def test_receiver_presets():
    wayside = load_receiver('wayside')
    assert (wayside.distance_m, wayside.height_m, wayside.ground) == (7.5, 1.2, 'reflecting')
    onboard = load_receiver('onboard')
    assert onboard.distance_m == 0.3
    assert float(onboard.spl_db(100.0)) == pytest.approx(100 - 10 * math.log10(2 * math.pi * 0.09))
    assert float(wayside.spl_dba(100.0, 1000.0)) == pytest.approx(float(wayside.spl_db(100.0)), abs=0.01)


def test_bad_inputs_name_the_field():
    cases = [
        (lambda: radiation_efficiency(-1.0, 2, A), 'frequency_hz'),
        (lambda: radiation_efficiency([100.0, float('nan')], 2, A), 'frequency_hz[1]'),
        (lambda: radiation_efficiency(100.0, 1.5, A), 'nodal_diameters'),
        (lambda: radiation_efficiency(100.0, -1, A), 'nodal_diameters'),
        (lambda: radiation_efficiency(100.0, 2, 0.0), 'radius_m'),
        (lambda: radiation_efficiency(100.0, 2, A, family='rigid'), 'family'),
        (lambda: low_frequency_coefficient(2, 'radial'), 'width_ratio'),
        (lambda: space_averaged_mean_square_velocity(1.0, 0.0), 'mass_kg'),
        (lambda: space_averaged_mean_square_velocity(complex('nan'), 10.0), 'modal_velocity_amplitude'),
        (lambda: sound_power_w(-1.0, 1.0, 0.5), 'mean_square_velocity_m2_s2'),
        (lambda: spl_at_receiver(100.0, 0.0), 'distance_m'),
        (lambda: spl_at_receiver(100.0, 7.5, 'grass'), 'ground'),
        (lambda: spl_at_receiver_dba(100.0, 0.0, 7.5), 'frequency_hz'),
        (lambda: WheelRadiator(A, 1.0, -5.0), 'radiator.mass_kg'),
        (lambda: receiver_from_dict({'name': 'x', 'distance_m': 7.5, 'hieght_m': 1.2}), 'receiver.hieght_m'),
        (lambda: receiver_from_dict({'name': 'x', 'distance_m': -7.5}), 'receiver.distance_m'),
        (lambda: receiver_from_dict({'preset': 'wayside', 'distance_m': 0}, 'scenario.receiver'),
         'scenario.receiver.distance_m'),
        (lambda: load_receiver('nowhere'), 'receiver.preset'),
    ]
    for call, field in cases:
        with pytest.raises(ParameterError) as err:
            call()
        assert err.value.field == field, (field, str(err.value))
