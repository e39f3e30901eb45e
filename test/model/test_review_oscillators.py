"""The papers' own oscillators, each a test.

- Thompson et al. 2016 review, section 2.2, eqs 2.1-2.2: the stick-slip mass on a
  belt with static and dynamic friction, beta = (mu_s - mu_d) N / (V0 m omega0)
  (the static-dynamic friction drop over the force m omega0 V0 that the mass's
  momentum at belt speed gives at its natural frequency; equivalently the
  jump (mu_s - mu_d) N / k of the spring deflection at breakaway over the
  displacement scale V0 / omega0; V0 the belt speed).
- Review section 2.3, eqs 2.3-2.5, Table 1 (m = 156 kg, 1003 Hz, N = 42 kN,
  V = 10 m/s, steady creepage 0.005, no damping) with its creep curve peaking
  at creepage 0.0018 (friction.ReviewCreepCurve).
- Two-disk rig paper, section 4.2: the 1138 Hz mode (m = 0.223 kg,
  k = 1.14e7 N/m, c = 14.35 N s/m), P = 400 N, Polach curve (mu0 = 0.45,
  A = 2/3, B = 0.1, C = 1/0.005), angle of attack 0.025 rad, lower disk of
  radius 0.2125 m at 200 and 500 rpm (its Figs 9-10).
"""
import math

import numpy as np
import pytest

from squeal_ros.model.friction import PolachCurve, ReviewCreepCurve
from squeal_ros.model.limit_cycle import solve_limit_cycle
from squeal_ros.model.mobility import ContactSystem
from squeal_ros.model.rail import Rail
from squeal_ros.model.stability import OperatingPoint, find_crossings, linearise
from squeal_ros.model.time_domain import simulate, stick_slip_cycle, stick_slip_damping_limit
from squeal_ros.model.wheel import ModalWheel, WheelMode

RIGID = Rail(None, None, beam='rigid')
BETAS = (0.1, 0.2, 0.3, 0.5, 0.7, 1.0)


def mode(m, k, c):
    w0 = math.sqrt(k / m)
    return ModalWheel('mode', (WheelMode('axial', 3, 0, w0 / (2 * math.pi), c / (2 * m * w0), 0.0,
                                         1 / math.sqrt(m)),), 0.9)


# ----------------------------------------------------------------------------
# Stick-slip mass on a belt (review eqs 2.1-2.2)

def test_stick_slip_limit_cycles_and_frequency_below_natural():
    ratios = []
    for beta in BETAS:
        cyc = stick_slip_cycle(beta)
        assert cyc.exists
        # Closed form without damping: omega0 T = pi + 2 arctan(1/beta) + 2 beta (slip arc on
        # the circle of radius sqrt(1 + beta^2) in the phase plane, then stick from -beta to beta).
        assert cyc.period == pytest.approx(math.pi + 2 * math.atan(1 / beta) + 2 * beta, rel=1e-9)
        assert cyc.frequency_ratio < 1.0
        # Orbit: stick at the belt speed, slip arc on the circle, breakaway at x = beta.
        assert cyc.velocity.max() == pytest.approx(1.0)
        assert np.hypot(cyc.displacement, cyc.velocity)[cyc.velocity < 1].max() == pytest.approx(
            math.hypot(beta, 1.0), rel=1e-9)
        assert cyc.breakaway_displacement == pytest.approx(beta)
        ratios.append(cyc.frequency_ratio)
    # Small beta: slip dominates, frequency close to natural; large beta: stick dominates.
    assert ratios[0] > 0.9998
    assert np.all(np.diff(ratios) < 0)
    assert ratios[-1] == pytest.approx(0.936, abs=1e-3)
    fractions = [stick_slip_cycle(b).stick_fraction for b in BETAS]
    assert np.all(np.diff(fractions) > 0) and fractions[0] < 0.05 and fractions[-1] > 0.25


def test_stick_slip_suppressed_above_beta_squared_over_4pi():
    # Review section 2.2: the oscillation is suppressed for zeta above about beta^2/(4 pi).
    # The approximation is the small-beta limit (ln sqrt(1 + beta^2) lost over one
    # revolution, 2 pi zeta); the exact threshold lies below it, by 27 % at beta = 1.
    for beta in BETAS:
        zl = stick_slip_damping_limit(beta)
        approx = beta**2 / (4 * math.pi)
        assert stick_slip_cycle(beta, 0.9 * zl).exists
        assert not stick_slip_cycle(beta, 1.1 * zl).exists
        assert 0.7 * approx < zl < 1.01 * approx
        if beta <= 0.3:
            assert zl == pytest.approx(approx, rel=0.05)
    # Review Fig. 3b (beta = 1): damping barely changes the cycle until it disappears;
    # zeta = 0.1 exceeds the limit.
    base, damped = stick_slip_cycle(1.0), stick_slip_cycle(1.0, 0.05)
    assert damped.exists and not stick_slip_cycle(1.0, 0.1).exists
    assert damped.frequency_ratio == pytest.approx(base.frequency_ratio, rel=0.05)


# ----------------------------------------------------------------------------
# Negative friction slope, review Table 1

def test_negative_slope_cycle_grows_until_creepage_dips_below_peak():
    law = ReviewCreepCurve()
    op = OperatingPoint(law.TABLE1_SPEED_M_S, law.TABLE1_CREEPAGE, law.TABLE1_LOAD_N)
    m, f0 = 156.0, 1003.0
    k = m * (2 * math.pi * f0) ** 2
    # 'Without damping' (review Fig. 4b): a residual 1e-4 keeps the mode's resonance finite.
    system = ContactSystem(mode(m, k, 2 * 1e-4 * m * 2 * math.pi * f0), RIGID)
    # The creep curve peaks at 0.0018: its slope changes sign there.
    s = np.array([0.9, 1.1]) * law.PEAK_CREEPAGE
    slopes = law.evaluate(s, op.normal_load_n, op.speed_m_s).dmu_ds
    assert slopes[0] > 0 > slopes[1]
    crossing = find_crossings(system, law, op).unstable[0]
    td = simulate(system, law, op, initial_slip_m_s=1e-3)
    assert td.converged
    # Exponential growth at the linear rate sigma = omega0 (zeta_lim - zeta) while the creepage
    # excursion is small (linear regime: within 20 % of alpha)...
    above = td.history_creepage_min > law.PEAK_CREEPAGE
    assert above[0] and not above[-1]
    growth = np.diff(np.log(td.history_slip_peak_m_s)) / np.diff(td.history_time_s)
    linear = td.history_creepage_min > 0.8 * op.creepage
    early = growth[linear[1:] & linear[:-1]]
    assert early.size >= 2
    np.testing.assert_allclose(early, crossing.growth_rate_per_s, rtol=0.03)
    # ... and it keeps growing while the creepage stays above the peak...
    assert np.all(growth[above[1:]] > 0.5 * crossing.growth_rate_per_s)
    # ... until the cycle's creepage dips below 0.0018 (but not below zero: no reversal).
    assert 0.0 < td.creepage.min() < law.PEAK_CREEPAGE
    assert td.history_slip_peak_m_s[-1] > 10 * td.history_slip_peak_m_s[0]
    # The mono-harmonic cycle says the same, with the same amplitude.
    cycle = solve_limit_cycle(system, law, op, crossing)
    assert cycle.exists and 0.0 < cycle.creepage_min < law.PEAK_CREEPAGE
    assert cycle.slip_velocity_m_s == pytest.approx(td.slip_velocity_m_s_amplitude, rel=0.05)
    assert cycle.creepage_min == pytest.approx(td.creepage.min(), abs=1e-4)
    # With damping above zeta_lim (review eq. 2.5) there is no instability, hence no cycle.
    zl = -op.normal_load_n * linearise(law, op).mu_s / (2 * m * 2 * math.pi * f0 * op.speed_m_s)
    damped = ContactSystem(mode(m, k, 2 * 1.2 * zl * m * 2 * math.pi * f0), RIGID)
    assert not solve_limit_cycle(damped, law, op, 2 * math.pi * f0).exists


# ----------------------------------------------------------------------------
# Two-disk rig, 1138 Hz mode (two-disk paper section 4.2, Figs 9-10)

@pytest.fixture(scope='module')
def two_disk():
    law = PolachCurve(mu0=0.45, a=2 / 3, b=0.1, c=1 / 0.005)
    system = ContactSystem(mode(0.223, 1.14e7, 14.35), RIGID)
    out = {}
    for rpm in (200, 500):
        op = OperatingPoint(2 * math.pi * rpm / 60 * 0.2125, 0.025, 400.0)
        crossing = find_crossings(system, law, op).unstable[0]
        cycle = solve_limit_cycle(system, law, op, crossing, n_time=256)
        td = simulate(system, law, op, initial_slip_m_s=0.05)
        out[rpm] = (op, cycle, td)
    return out


def test_two_disk_harmonics_strong_at_200_weaker_at_500_rpm(two_disk):
    levels = {}
    for rpm, (_, cycle, td) in two_disk.items():
        assert td.converged and cycle.exists
        # Nonlinear frequency shift of the strongly saturated cycle: 1120 Hz at 200 rpm.
        assert td.fundamental_hz == pytest.approx(1138.0, rel=0.03)
        td_db = np.array([td.harmonic_level_db(k) for k in (2, 3, 4, 5)])
        mh_db = np.array([20 * math.log10(abs(h.slip_velocity_m_s) / cycle.slip_velocity_m_s)
                          for h in cycle.harmonics])
        # The mono-harmonic harmonics (friction force's Fourier series applied to the
        # structure) reproduce the time domain's within 2 dB.
        np.testing.assert_allclose(mh_db, td_db, atol=2.0)
        # The stationary cycle is periodic: its spectrum holds lines at k f only.
        lines = np.isclose(td.spectrum_hz / td.fundamental_hz, np.round(td.spectrum_hz / td.fundamental_hz),
                           atol=1e-6)
        assert np.sum(td.spectrum_m_s[~lines] ** 2) < 1e-4 * np.sum(td.spectrum_m_s ** 2)
        levels[rpm] = (td_db, mh_db)
    # Harmonics much weaker at 500 rpm (two-disk paper Fig. 9 and sec. 4.2): > 6 dB lower.
    for i in (0, 1):
        assert np.all(levels[500][i] < levels[200][i] - 6.0)
    assert levels[200][0][0] > -30.0


def test_two_disk_creepage_oscillation_shrinks_with_speed(two_disk):
    # Fig. 10a: the creepage range narrows as the speed grows (here by a few per cent:
    # the cycle needs less excursion into the rising part of the creep curve when the
    # structural damping c V / N is larger relative to the falling slope).
    ranges = {}
    for rpm, (_op, cycle, td) in two_disk.items():
        ranges[rpm] = (td.creepage.max() - td.creepage.min(), cycle.creepage_max - cycle.creepage_min)
        # The cycle reaches into the rising part below the peak at C^-1 = 0.005.
        assert cycle.creepage_min < 0.005 and td.creepage.min() < 0.005
        # Amplitudes agree (here zeta / zeta_lim = 0.08 at 200 rpm, 0.2 at 500 rpm).
        assert cycle.slip_velocity_m_s == pytest.approx(td.slip_velocity_m_s_amplitude, rel=0.06)
    assert ranges[500][0] < ranges[200][0]
    assert ranges[500][1] < ranges[200][1]
