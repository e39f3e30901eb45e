"""Tests of squeal_ros.model.time_domain against the mono-harmonic method and closed forms.

doc/model.md check 2 on three parameter sets (the review's creep curve, a
De Beer-weakened SHE law, the two-disk rig's Polach curve) at two damping
levels; the normal/tangential coupling (amplitude and the phase of the normal
force fundamental, for both signs of the coupling); a modal rail; creep
relaxation tending to the rigid tangential contact; decay of a stable
system; bad input.
"""
import math

import numpy as np
import pytest

from squeal_ros.model import time_domain
from squeal_ros.model.friction import PolachCurve, ReviewCreepCurve, ShenHedrickElkins
from squeal_ros.model.limit_cycle import solve_limit_cycle
from squeal_ros.model.mobility import ContactSystem
from squeal_ros.model.rail import Rail, load_rail
from squeal_ros.model.stability import OperatingPoint, find_crossings, linearise
from squeal_ros.model.time_domain import RailModes, simulate
from squeal_ros.model.wheel import ModalWheel, WheelMode
from squeal_ros.validation import ParameterError

RIGID = Rail(None, None, beam='rigid')
TWO_DISK_200_RPM = 2 * math.pi * 200 / 60 * 0.2125   # lower-disk surface speed, m/s (two-disk paper 4.2)


def single_mode(zeta, f0, m, phi_v=0.0):
    return ModalWheel('single', (WheelMode('axial', 3, 0, f0, zeta, phi_v / math.sqrt(m), 1 / math.sqrt(m)),), 0.9)


def zeta_lim(law, op, m, f0):
    """Thompson review eq. 2.5: zeta_lim = -N mu_s / (2 m omega0 V)."""
    return -op.normal_load_n * linearise(law, op).mu_s / (2 * m * 2 * math.pi * f0 * op.speed_m_s)


CHECK2_SETS = {
    # review creep curve at its Table 1 point with a lighter (40 kg) mode: zeta_lim = 0.025
    'review': (ReviewCreepCurve(), OperatingPoint(10.0, 0.005, 42e3), 40.0, 1003.0),
    # SHE with De Beer weakening, 2.5 kHz mode: zeta_lim = 0.038
    'she': (ShenHedrickElkins(0.3, 8e6, 51e3), OperatingPoint(4.0, 0.011, 51e3), 20.0, 2500.0),
    # two-disk rig 1138 Hz mode on its Polach curve at 200 rpm: zeta_lim = 0.057
    'polach': (PolachCurve(), OperatingPoint(TWO_DISK_200_RPM, 0.025, 400.0), 0.223, 1138.0),
}


@pytest.mark.parametrize('factor', [0.3, 0.6])
@pytest.mark.parametrize('name', list(CHECK2_SETS))
def test_check2_mono_harmonic_matches_time_domain(name, factor):
    # doc/model.md check 2: single mode, rigid rail, rigid contact, no normal coupling;
    # m u'' + c u' + k u = -N (mu(alpha + u'/V) - mu(alpha)) integrated to its steady
    # cycle; the mono-harmonic A within 5 % for zeta <= 0.6 zeta_lim.
    law, op, m, f0 = CHECK2_SETS[name]
    zl = zeta_lim(law, op, m, f0)
    system = ContactSystem(single_mode(factor * zl, f0, m), RIGID)
    crossing = find_crossings(system, law, op).unstable[0]
    cycle = solve_limit_cycle(system, law, op, crossing)
    td = simulate(system, law, op, initial_slip_m_s=0.3 * op.creepage * op.speed_m_s)
    assert td.converged and td.oscillating
    assert cycle.exists
    assert cycle.slip_velocity_m_s == pytest.approx(td.slip_velocity_m_s_amplitude, rel=0.05)
    # The cycle's frequency stays within 1.5 % of the crossing's (nonlinear shift).
    assert td.fundamental_hz == pytest.approx(crossing.frequency_hz, rel=0.015)
    # The spectrum peaks at the fundamental.
    assert td.spectrum_hz[np.argmax(td.spectrum_m_s)] == pytest.approx(td.fundamental_hz, rel=0.01)


@pytest.mark.parametrize('phi_v', [0.3, -0.3])
def test_normal_coupling_amplitude_and_normal_force_phase(phi_v):
    # A mode with vertical participation on a rigid rail through a 1e9 N/m Hertz
    # spring: the normal force oscillates with f_n = (Y_nt/(Y_nn Y_eq)) A. Its
    # fundamental (magnitude and phase relative to the sliding velocity) and the
    # amplitude must match the time domain, and flip sign with phi_v.
    law, op = ReviewCreepCurve(), OperatingPoint(10.0, 0.005, 42e3)
    system = ContactSystem(single_mode(0.005, 1003.0, 40.0, phi_v), RIGID, 0.0, 0.0, 1e9, math.inf)
    crossing = find_crossings(system, law, op).unstable[0]
    cycle = solve_limit_cycle(system, law, op, crossing)
    td = simulate(system, law, op, initial_slip_m_s=0.015, frequency_hint_hz=crossing.frequency_hz)
    assert td.converged
    assert cycle.slip_velocity_m_s == pytest.approx(td.slip_velocity_m_s_amplitude, rel=0.05)
    # Normal force fundamental referred to a real (cosine) sliding velocity.
    phase = td.slip_harmonics[1] / abs(td.slip_harmonics[1])
    fn_td = td.normal_harmonics[1] / phase * cycle.slip_velocity_m_s / td.slip_velocity_m_s_amplitude
    assert abs(cycle.normal_force_n) > 0.02 * op.normal_load_n
    assert abs(fn_td - cycle.normal_force_n) < 0.06 * abs(cycle.normal_force_n)
    assert np.sign(cycle.normal_force_n.imag) == -np.sign(phi_v)
    assert cycle.normal_load_max_n == pytest.approx(td.normal_force_n.max(), rel=0.01)


def test_rail_modes_mobility_and_time_domain():
    rail = RailModes((700.0, 2500.0), (0.05, 0.05), ((0.0, 0.2), (0.15, 0.0)))
    w = 2 * math.pi * np.array([300.0, 700.0, 2500.0, 6000.0])
    y = rail.mobility_vl(w)
    # Independent: single-dof mobility i w phi^2 / (w_k^2 - w^2 + 2 i z w_k w), per direction.
    for j, (fk, (pv, pl)) in enumerate(zip(rail.frequencies_hz, zip(*rail.shapes_vl))):
        wk = 2 * math.pi * fk
        d = 1j * w / (wk**2 - w**2 + 2j * 0.05 * wk * w)
        if j == 0:
            np.testing.assert_allclose(y[:, 1, 1], d * pl**2, rtol=1e-12)
        else:
            np.testing.assert_allclose(y[:, 0, 0], d * pv**2, rtol=1e-12)
    assert np.all(y[:, 0, 1] == 0) and np.all(y[:, 0, 0].real >= 0) and np.all(y[:, 1, 1].real >= 0)
    # The same modal rail in the frequency domain and the time domain.
    law, op = ReviewCreepCurve(), OperatingPoint(10.0, 0.005, 42e3)
    system = ContactSystem(single_mode(0.005, 1003.0, 40.0), rail, 0.0, 0.0, 5e8, math.inf)
    crossing = max(find_crossings(system, law, op).unstable, key=lambda c: c.loop_gain)
    cycle = solve_limit_cycle(system, law, op, crossing)
    td = simulate(system, law, op, initial_slip_m_s=0.015, frequency_hint_hz=crossing.frequency_hz)
    assert td.converged
    assert cycle.slip_velocity_m_s == pytest.approx(td.slip_velocity_m_s_amplitude, rel=0.05)


def test_creep_relaxation_tends_to_rigid_tangential_contact():
    # L = C0 / k_M -> 0 recovers the rigid tangential contact; a softer interface
    # (L comparable to V / omega) filters the falling-friction loop and lowers A.
    law, op, m, f0 = CHECK2_SETS['polach']
    wheel = single_mode(0.3 * zeta_lim(law, op, m, f0), f0, m)
    v0 = 0.03
    # C0 = 3 mu0 C N = 1.08e5 N: k_M = 1.08e10 N/m gives L = 10 um (omega L / V = 0.016),
    # 1.08e9 N/m gives L = 0.1 mm (omega L / V = 0.16: the falling-friction loop is filtered).
    rigid = simulate(ContactSystem(wheel, RIGID), law, op, initial_slip_m_s=v0)
    stiff = simulate(ContactSystem(wheel, RIGID, 0.0, 0.0, math.inf, 1.08e10), law, op, tangential='relaxation',
                     initial_slip_m_s=v0)
    soft = simulate(ContactSystem(wheel, RIGID, 0.0, 0.0, math.inf, 1.08e9), law, op, tangential='relaxation',
                    initial_slip_m_s=v0)
    assert stiff.slip_velocity_m_s_amplitude == pytest.approx(rigid.slip_velocity_m_s_amplitude, rel=0.01)
    assert soft.oscillating and soft.slip_velocity_m_s_amplitude < 0.985 * rigid.slip_velocity_m_s_amplitude


def test_stable_system_decays():
    law, op, m, f0 = CHECK2_SETS['she']
    system = ContactSystem(single_mode(3.0 * zeta_lim(law, op, m, f0), f0, m), RIGID)
    td = simulate(system, law, op, initial_slip_m_s=0.01)
    assert not td.oscillating and td.slip_velocity_m_s_amplitude == 0.0
    # Decay rate omega0 (zeta - zeta_lim) = 2 omega0 zeta_lim over the blocks.
    rate = -np.diff(np.log(td.history_slip_peak_m_s)) / np.diff(td.history_time_s)
    expected = 2 * math.pi * f0 * 2.0 * zeta_lim(law, op, m, f0)
    assert np.median(rate) == pytest.approx(expected, rel=0.05)


def test_hertz_law_tangent_stiffness():
    # f_n = N (1 + u/delta0)^(3/2), delta0 = 3N/(2 k_H): f_n(0) = N, df_n/du = k_H.
    law, op = ReviewCreepCurve(), OperatingPoint(10.0, 0.005, 42e3)
    system = ContactSystem(single_mode(0.005, 1003.0, 40.0, 0.3), RIGID, 0.0, 0.0, 1e9, math.inf)
    model = time_domain._assemble(system, law, op, 'hertz', 'rigid')
    h = 1e-9
    f = [time_domain._forces(model, law, op, np.array([u, 0.0]), np.zeros(2), None)[0] for u in (-h, 0.0, h)]
    assert f[1] == pytest.approx(op.normal_load_n, rel=1e-12)
    assert (f[2] - f[0]) / (2 * h) == pytest.approx(1e9, rel=1e-6)
    # Loss of contact: no tension.
    assert time_domain._forces(model, law, op, np.array([-1e-3, 0.0]), np.zeros(2), None)[0] == 0.0


def test_bad_input_raises_parameter_error():
    law, op = ReviewCreepCurve(), OperatingPoint(10.0, 0.005, 42e3)
    wheel = single_mode(0.005, 1003.0, 40.0, 0.3)
    with pytest.raises(ParameterError, match='time_domain.rail'):
        simulate(ContactSystem(wheel, load_rail({'preset': 'uic60_medium'}), 0.0, 0.0, 1e9, math.inf), law, op)
    with pytest.raises(ParameterError, match='normal_stiffness_n_m'):
        simulate(ContactSystem(wheel, RIGID), law, op)
    with pytest.raises(ParameterError, match='tangential_stiffness_n_m'):
        simulate(ContactSystem(wheel, RIGID, 0.0, 0.0, 1e9, math.inf), law, op, tangential='relaxation')
    with pytest.raises(ParameterError, match='normal_law'):
        simulate(ContactSystem(wheel, RIGID, 0.0, 0.0, 1e9, math.inf), law, op, normal_law='cubic')
    with pytest.raises(ParameterError, match='lateral_offset_m'):
        simulate(ContactSystem(wheel, RIGID, 0.0, 0.0, 1e9, math.inf), law,
                 OperatingPoint(10.0, 0.005, 42e3, 0.01))
    with pytest.raises(ParameterError, match='damping_ratios'):
        RailModes((700.0,), (0.05, 0.05), ((0.0,), (0.1,)))
    with pytest.raises(ParameterError, match='shapes_vl'):
        RailModes((700.0,), (0.05,), ((0.0, 1.0), (0.1,)))
