"""Tests of squeal_ros.model.stability: the Nyquist criterion and its checks.

doc/model.md checks 1, 5 and 7, the review's two-mode wheel (Table 2, Fig. 6)
and De Beer's lateral-offset trend (Fig. 12), and the crossing search
against an independent dense-grid search.
"""
import math
from dataclasses import replace

import numpy as np
import pytest

from squeal_ros.model.friction import ConstantFriction, ReviewCreepCurve, ShenHedrickElkins
from squeal_ros.model.mobility import ContactSystem
from squeal_ros.model.rail import Rail, load_rail
from squeal_ros.model.stability import OperatingPoint, find_crossings, linearise, loop_gain, stability_map
from squeal_ros.model.wheel import ModalWheel, WheelMode, load_wheel
from squeal_ros.validation import ParameterError

RIGID = Rail(None, None, beam='rigid')


def single_mode(zeta, f0=1003.0, m=156.0, phi_v=0.0, phi_rot=0.0):
    return ModalWheel('single', (WheelMode('axial', 3, 0, f0, zeta, phi_v / math.sqrt(m), 1 / math.sqrt(m),
                                           phi_rot / math.sqrt(m)),), 0.92)


def zeta_lim(law, op, m, f0):
    """Thompson review eq. 2.5: zeta_lim = -N mu_s / (2 m omega0 V)."""
    mu_s = linearise(law, op).mu_s
    return -op.normal_load_n * mu_s / (2 * m * 2 * math.pi * f0 * op.speed_m_s)


CHECK1_CASES = [
    # review Table 1: 156 kg, 1003 Hz, 42 kN, 10 m/s, steady creepage 0.005
    (ReviewCreepCurve(), OperatingPoint(10.0, 0.005, 42e3), 156.0, 1003.0),
    # a lighter, higher mode at lower speed with a De Beer-weakened SHE law
    (ShenHedrickElkins(0.3, 8e6, 51e3), OperatingPoint(4.0, 0.011, 51e3), 40.0, 2500.0),
    # two-disk rig (3,0) mode: 0.223 kg, 1138 Hz, 400 N (two-disk paper sec. 4.2)
    (ShenHedrickElkins(0.45, 2e5, 400.0, weakening='exponential', lambda_ratio=0.6, kappa_s_per_m=5.0),
     OperatingPoint(3.0, 0.025, 400.0), 0.223, 1138.0),
]


@pytest.mark.parametrize('law,op,m,f0', CHECK1_CASES)
def test_check1_single_mode_flips_at_zeta_lim(law, op, m, f0):
    # doc/model.md check 1: rigid rail, rigid contact, no normal coupling.
    zl = zeta_lim(law, op, m, f0)
    assert 1e-5 < zl < 0.5
    for factor, unstable in ((0.99, True), (1.01, False), (0.3, True), (2.5, False)):
        system = ContactSystem(single_mode(zl * factor, f0, m), RIGID)
        res = find_crossings(system, law, op)
        peak = [c for c in res.crossings if abs(c.frequency_hz - f0) < 1.0]
        assert len(peak) == 1
        assert peak[0].unstable is unstable
        assert peak[0].loop_gain == pytest.approx(1.0 / factor, rel=1e-6)
        # growth rate sigma = omega0 (zeta_lim - zeta) for the isolated mode
        assert peak[0].growth_rate_per_s == pytest.approx(2 * math.pi * f0 * zl * (1 - factor), rel=1e-3)
        assert peak[0].mode == '(3,0)'


def test_check1_robust_down_to_zeta_1e5():
    law, op, m, f0 = CHECK1_CASES[0]
    zl = zeta_lim(law, op, m, f0)
    for zeta in (1e-5, 3e-5):
        res = find_crossings(ContactSystem(single_mode(zeta), RIGID), law, op)
        assert len(res.unstable) == 1
        assert res.unstable[0].loop_gain == pytest.approx(zl / zeta, rel=1e-6)


def test_check7_constant_friction_without_cross_mobility_never_unstable():
    # doc/model.md check 7: constant friction and Y_nt = 0 (no vertical participation,
    # tread contact, rail without v-l coupling): H is identically 0.
    wheel = load_wheel('metro_monobloc')
    lateral_only = replace(wheel, modes=tuple(replace(md, phi_vertical=0.0, phi_rotation=0.0)
                                              for md in wheel.modes), _arrays={})
    rail = load_rail({'preset': 'uic60_medium'})
    system = ContactSystem(lateral_only, rail, 0.0, 0.0, 1.1e9, 0.9e9)
    op = OperatingPoint(8.33, 0.011, 51e3)
    for mu in (0.2, 0.4, 0.8):
        res = find_crossings(system, ConstantFriction(mu), op)
        assert res.is_stable
        h = loop_gain(system, ConstantFriction(mu), op, 2 * math.pi * np.linspace(100, 8000, 2000))
        assert np.max(np.abs(h)) < 1e-12
    # The same wheel with its vertical participation does couple (Y_nt != 0).
    h = loop_gain(replace(system, wheel=wheel), ConstantFriction(0.4), op, 2 * math.pi * np.array([2008.0]))
    assert abs(h[0]) > 1e-3


def offset_system(x, zeta=1e-3, phi_rot=5.0):
    """Single axial mode whose normal participation comes only from the rotation."""
    wheel = single_mode(zeta, 2000.0, 50.0, phi_v=0.0, phi_rot=phi_rot)
    return ContactSystem(wheel, load_rail({'preset': 'uic60_medium'}), 0.0, x, 1.1e9, 0.9e9)


def test_check5_constant_friction_unstable_for_one_sign_of_offset_only():
    # doc/model.md check 5 (De Beer section 5): phi_n = x phi_rot; with constant friction
    # instability exists for one sign of x phi_rot phi_t only.
    law = ConstantFriction(0.4)
    xs = np.linspace(-0.03, 0.03, 25)
    signs = []
    for x in xs:
        if x == 0:
            continue
        op = OperatingPoint(5.0, 0.01, 40e3, float(x))
        res = find_crossings(offset_system(float(x), zeta=1e-4), law, op)
        if not res.is_stable:
            signs.append(np.sign(x * 5.0 * 1.0))
    assert signs, 'the coupling term alone must exceed 1 for some offsets'
    assert set(signs) == {-1.0}


def required_damping(x, law, op, lo=1e-6, hi=0.3):
    """Smallest damping ratio that suppresses every crossing (bisection in log)."""
    def unstable(z):
        return not find_crossings(offset_system(x, z), law, replace(op, lateral_offset_m=x)).is_stable
    if not unstable(lo):
        return 0.0
    for _ in range(40):
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if unstable(mid) else (lo, mid)
    return hi


def test_check5_falling_friction_damping_requirement_not_symmetric():
    law = ShenHedrickElkins(0.3, 8e6, 40e3, weakening='exponential', lambda_ratio=0.9, kappa_s_per_m=0.5)
    op = OperatingPoint(5.0, 0.01, 40e3)
    z_pos, z_neg = required_damping(0.01, law, op), required_damping(-0.01, law, op)
    z0 = required_damping(0.0, law, op)
    assert z0 > 0
    # Without normal coupling (x = 0) the requirement is Thompson's zeta_lim.
    assert z0 == pytest.approx(zeta_lim(law, op, 50.0, 2000.0), rel=0.02)
    assert abs(z_pos - z_neg) > 0.1 * max(z_pos, z_neg)


def test_de_beer_fig12_trend_no_squeal_for_one_sign_damping_grows_for_other():
    # De Beer 2003 Fig. 12: with a falling friction, no squeal for one sign of the
    # offset (here x phi_rot phi_t > 0, where the coupling loop opposes the falling one),
    # and a required damping that depends on the offset for the other sign.
    law = ShenHedrickElkins(0.3, 8e6, 40e3, weakening='exponential', lambda_ratio=0.95, kappa_s_per_m=0.2)
    op = OperatingPoint(5.0, 0.01, 40e3)
    stabilising = [required_damping(x, law, op, lo=1e-4) for x in (0.005, 0.01, 0.02)]
    destabilising = [required_damping(x, law, op, lo=1e-4) for x in (-0.005, -0.01, -0.02)]
    assert stabilising == [0.0, 0.0, 0.0]
    assert all(z > 1e-4 for z in destabilising)
    assert len(set(round(z, 6) for z in destabilising)) == 3


def two_mode_system(angle_rad, offset=0.0, k_h=1.0e9):
    wheel = load_wheel('review_two_mode')
    return ContactSystem(wheel, RIGID, angle_rad, offset, k_h, math.inf)


def eigen_unstable(system, mu):
    """Independent check: complex eigenvalues of the modal equations with the contact spring.

    q'' + C q' + (Omega^2 + k_H (phi_n + mu phi_t) phi_n^T) q = 0 (review eq. 2.6 in modal
    form; the wheel receives -f_n and -mu f_n with f_n = k_H phi_n^T q on a rigid belt).
    """
    wheel = system.wheel
    pn, pt = system.wheel_mode_shapes_nt()
    w, z = wheel.omegas, wheel.damping_ratios
    k = np.diag(w**2) + system.normal_stiffness_n_m * np.outer(pn + mu * pt, pn)
    a = np.block([[np.zeros((2, 2)), np.eye(2)], [-k, -np.diag(2 * z * w)]])
    return np.max(np.linalg.eigvals(a).real) > 0


def test_review_two_mode_band_of_unstable_contact_angles_widens_with_friction():
    # Review section 2.4, Table 2, Fig. 6b: constant friction, mode coupling only, rigid
    # belt, contact spring 1e9 N/m. With the table's shapes in this package's sign
    # convention the band lies at negative contact angles (about -30 to -60 degrees at
    # mu = 0.6); the review's 48-65 degrees uses flange-position shapes it does not give.
    op = OperatingPoint(2.78, 0.01, 10e3)
    angles = np.radians(np.arange(-90.0, 91.0, 3.0))
    bands = []
    for mu in (0.3, 0.6, 0.9):
        smap = stability_map(lambda angle_rad: (two_mode_system(angle_rad), ConstantFriction(mu), op),
                             {'angle_rad': angles}, 200.0, 20000.0)
        bands.append(smap.unstable)
        expected = [eigen_unstable(two_mode_system(a), mu) for a in angles]
        np.testing.assert_array_equal(smap.unstable, expected)
    widths = [int(b.sum()) for b in bands]
    assert widths[0] > 0 and widths[0] < widths[1] < widths[2]
    assert np.all(bands[0] <= bands[1]) and np.all(bands[1] <= bands[2])  # nested bands
    # Without normal/tangential coupling (mu -> tiny) the band disappears.
    smap = stability_map(lambda angle_rad: (two_mode_system(angle_rad), ConstantFriction(1e-3), op),
                         {'angle_rad': angles}, 200.0, 20000.0)
    assert not smap.unstable.any()


def dense_grid_crossings(system, law, op, f_lo, f_hi, df=0.005):
    """Independent search: sign changes of Im H on a uniform grid, refined by bisection."""
    f = np.arange(f_lo, f_hi, df)
    found = []
    for chunk in np.array_split(f, max(1, f.size // 200000)):
        h = loop_gain(system, law, op, 2 * math.pi * chunk)
        idx = np.nonzero(np.sign(h.imag[:-1]) * np.sign(h.imag[1:]) < 0)[0]
        for i in idx:
            a, b = chunk[i], chunk[i + 1]
            for _ in range(40):
                m = 0.5 * (a + b)
                hm = loop_gain(system, law, op, 2 * math.pi * np.array([a, m]))
                a, b = (m, b) if np.sign(hm[0].imag) == np.sign(hm[1].imag) else (a, m)
            hf = loop_gain(system, law, op, 2 * math.pi * np.array([0.5 * (a + b)]))[0]
            found.append((0.5 * (a + b), hf.real))
    return found


def test_crossings_match_dense_uniform_grid_search():
    wheel = load_wheel('metro_monobloc')
    system = ContactSystem(wheel, load_rail({'preset': 'uic60_medium'}), 0.05, 0.004, 1.1e9, 0.9e9)
    law = ShenHedrickElkins(0.3, 8e6, 51e3)
    op = OperatingPoint(8.33, 0.011, 51e3, 0.004)
    f_lo, f_hi = 1900.0, 3200.0
    ours = [c for c in find_crossings(system, law, op).crossings if f_lo < c.frequency_hz < f_hi]
    ref = dense_grid_crossings(system, law, op, f_lo, f_hi)
    ref_unstable = sorted(f for f, g in ref if g > 1)
    our_unstable = sorted(c.frequency_hz for c in ours if c.unstable)
    assert len(ref_unstable) >= 3
    np.testing.assert_allclose(our_unstable, ref_unstable, rtol=1e-7)


def test_metro_wheel_all_zero_circle_modes_found_at_zeta_1e5():
    wheel = load_wheel('metro_monobloc').with_damping_ratio(1e-5)
    system = ContactSystem(wheel, load_rail({'preset': 'uic60_medium'}), 0.0, 0.0, 1.1e9, 0.9e9)
    res = find_crossings(system, ShenHedrickElkins(0.3, 8e6, 51e3), OperatingPoint(8.33, 0.011, 51e3))
    labels = {c.mode for c in res.unstable}
    for n in range(9):
        assert f'({n},0)' in labels


def test_bad_operating_point_named():
    with pytest.raises(ParameterError, match='operating_point.speed_m_s'):
        OperatingPoint(-1.0, 0.01, 1e4)
    with pytest.raises(ParameterError, match='operating_point.normal_load_n'):
        OperatingPoint(5.0, 0.01, float('nan'))
    with pytest.raises(ParameterError, match='operating_point.creepage'):
        OperatingPoint(5.0, 0.0, 1e4)


def test_review_two_mode_map_over_contact_position_and_angle_matches_eigenvalues():
    # Review Fig. 6a/6b in one map: lateral contact position x (rotation assumed in
    # config/wheels/review_two_mode.yaml) against contact angle, mu = 0.6.
    op = OperatingPoint(2.78, 0.01, 10e3)
    offsets = np.linspace(-0.04, 0.04, 9)
    angles = np.radians(np.arange(-80.0, 81.0, 10.0))

    def build(offset_m, angle_rad):
        return two_mode_system(angle_rad, offset_m), ConstantFriction(0.6), replace(op, lateral_offset_m=offset_m)

    smap = stability_map(build, {'offset_m': offsets, 'angle_rad': angles}, 200.0, 20000.0)
    expected = np.array([[eigen_unstable(two_mode_system(a, x), 0.6) for a in angles] for x in offsets])
    np.testing.assert_array_equal(smap.unstable, expected)
    assert smap.unstable.any() and not smap.unstable.all()
