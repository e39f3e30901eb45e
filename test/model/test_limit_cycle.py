"""Tests of squeal_ros.model.limit_cycle: power balance, stable roots, responses, harmonics.

doc/model.md check 4 (sign and size of W_inj - W_dis at small amplitude
against Re H - 1 at every crossing), closed forms of the injected power for
Coulomb friction, the conventions of the responses against the mobilities
(dv = -Y f), the Chiello metro case (amplitudes of order 0.01-0.1 m/s),
cycles that lose contact or reverse the sliding, and bad input.
"""
import math
from dataclasses import replace

import numpy as np
import pytest

from squeal_ros.model.friction import ConstantFriction, Fingberg, FrictionModifier, ReviewCreepCurve, ShenHedrickElkins
from squeal_ros.model.limit_cycle import (
    HARMONIC_ORDERS,
    cycle_at_amplitude,
    power_balance,
    solve_all,
    solve_limit_cycle,
)
from squeal_ros.model.mobility import ContactSystem
from squeal_ros.model.rail import Rail, load_rail
from squeal_ros.model.scenario import load_scenario
from squeal_ros.model.stability import OperatingPoint, find_crossings, loop_gain
from squeal_ros.model.wheel import ModalWheel, WheelMode, load_wheel
from squeal_ros.validation import ParameterError

RIGID = Rail(None, None, beam='rigid')
METRO = 'config/scenarios/metro_wheel.yaml'


def single_mode(zeta, f0=2000.0, m=50.0, phi_v=0.0, phi_rot=0.0):
    return ModalWheel('single', (WheelMode('axial', 3, 0, f0, zeta, phi_v / math.sqrt(m), 1 / math.sqrt(m),
                                           phi_rot / math.sqrt(m)),), 0.9)


def metro(offset=0.0):
    sc = load_scenario(METRO)
    op = replace(sc.operating_point, lateral_offset_m=offset)
    return sc.system(op), sc.friction, op


def check4_systems():
    """(name, system, law, op): falling friction, normal coupling, mode coupling."""
    out = [('metro', *metro()), ('metro offset +5 mm', *metro(0.005)), ('metro offset -8 mm', *metro(-0.008))]
    law = ShenHedrickElkins(0.3, 8e6, 51e3)
    for x in (-0.02, 0.02):
        op = OperatingPoint(5.0, 0.011, 51e3, x)
        out.append((f'offset mode x={x}', ContactSystem(single_mode(2e-3, phi_rot=5.0),
                                                         load_rail({'preset': 'uic60_medium'}), 0.0, x,
                                                         1.1e9, 0.9e9), law, op))
    op = OperatingPoint(10.0, 0.005, 42e3)
    for zeta in (2e-3, 2e-2):  # review Table 1 mode below and above zeta_lim = 0.0064
        out.append((f'review zeta={zeta}', ContactSystem(single_mode(zeta, 1003.0, 156.0), RIGID),
                    ReviewCreepCurve(), op))
    # Review Table 2 two-mode wheel, constant friction: only the coupling term (mode coupling).
    two = ContactSystem(load_wheel('review_two_mode'), RIGID, math.radians(-45.0), 0.0, 1e9, math.inf)
    out.append(('two-mode mu=0.6', two, ConstantFriction(0.6), OperatingPoint(2.78, 0.01, 10e3)))
    return out


@pytest.mark.parametrize('name,system,law,op', check4_systems(), ids=lambda v: v if isinstance(v, str) else '')
def test_check4_small_amplitude_balance_is_nyquist(name, system, law, op):
    # doc/model.md check 4: at each crossing sign(W_inj - W_dis) = sign(Re H - 1); more
    # strongly, linearising the friction gives W_inj - W_dis = (A^2/2)(Re H - 1) Re(1/Y_eq).
    res = find_crossings(system, law, op, 100.0, 8000.0)
    crossings = [c for c in res.crossings if abs(c.loop_gain - 1.0) > 1e-3]
    assert crossings, name
    amp = 1e-5 * op.creepage * op.speed_m_s   # creepage excursion 1e-5 alpha: linear regime
    n_unstable = 0
    for c in crossings:
        w_inj, w_dis = power_balance(system, law, op, c.omega, [amp], n_time=256)
        ynn, ynt, ytt = system.components(c.omega)
        y_eq = ytt - ynt * ynt / ynn if ynn != 0 else ytt
        conductance = float((1.0 / y_eq).real)
        assert conductance > 0.0
        assert w_dis[0] == pytest.approx(0.5 * amp**2 * conductance, rel=1e-12)
        excess = (w_inj[0] - w_dis[0]) / (0.5 * amp**2 * conductance)
        assert np.sign(excess) == np.sign(c.loop_gain - 1.0), (name, c)
        assert excess == pytest.approx(c.loop_gain - 1.0, rel=1e-3, abs=1e-4 * max(1.0, abs(c.loop_gain)))
        n_unstable += c.unstable
    if name.startswith(('metro', 'two-mode', 'review zeta=0.002')):
        assert n_unstable > 0, name


def test_coulomb_injected_power_closed_form():
    # Constant (Coulomb) friction, no normal coupling: F = mu N sign(alpha + A cos / V).
    # No work while the sliding keeps its sign; once it reverses (A > alpha V),
    # F_1 = (4/pi) mu N sqrt(1 - r^2), r = alpha V / A, so W_inj = -(2/pi) A mu N sqrt(1 - r^2).
    law = ConstantFriction(0.35)
    op = OperatingPoint(5.0, 0.01, 30e3)
    system = ContactSystem(single_mode(1e-3), RIGID)
    av = op.creepage * op.speed_m_s
    a = np.array([0.2, 0.9, 1.5, 3.0, 10.0]) * av
    w_inj, w_dis = power_balance(system, law, op, 2 * math.pi * 2000.0, a, n_time=20000)
    r = np.minimum(av / a, 1.0)
    expected = -(2 / math.pi) * a * law.mu * op.normal_load_n * np.sqrt(1 - r**2)
    np.testing.assert_allclose(w_inj, expected, rtol=2e-3, atol=1e-9 * op.normal_load_n)
    assert np.all(w_inj[:2] == pytest.approx(0.0, abs=1e-6))
    # Dissipated power of the single mode at resonance: Re(1/Y) = c = 2 zeta m omega.
    c = 2 * 1e-3 * 50.0 * 2 * math.pi * 2000.0
    np.testing.assert_allclose(w_dis, 0.5 * a**2 * c, rtol=1e-9)


def test_metro_scenario_cycles_in_chiello_range():
    # Chiello 2022 section 3.3: 30 km/h, 11 mrad, 51 kN; cycle amplitudes of order
    # 0.01-0.1 m/s (0.06 m/s for 0L4 at 1856 Hz).
    system, law, op = metro()
    res = find_crossings(system, law, op)
    cycles = solve_all(system, law, op, res)
    assert len(cycles) == len(res.unstable)
    zero_circle = [c for c in cycles if c.mode.endswith(',0)')]
    assert len(zero_circle) >= 5
    for c in cycles:
        assert c.exists, c
        assert 0.01 <= c.slip_velocity_m_s <= 0.1, c
        # The cycle is limited where its creepage dips into the adhesion region of the
        # SHE curve (saturation at 3 mu0 N / C = 5.7e-3): below it, above zero.
        assert 0.0 < c.creepage_min < law.saturation_creepage(op.normal_load_n)
        assert not c.sliding_reverses and not c.contact_lost
        assert c.other_stable_roots >= 0
        # At the balance the friction force's fundamental does the structures' work.
        # (the amplitude root is found to 1e-5 relative, so the balance holds to about that)
        assert c.friction_force_n.real == pytest.approx(c.tangential_force_n.real, rel=1e-4)
        assert abs(c.power_excess_w) <= 1e-4 * c.power_w
    modes = {c.mode: c for c in cycles}
    assert 0.06 <= modes['(4,0)'].slip_velocity_m_s <= 0.09


def test_responses_follow_mobility_conventions():
    # dv = -Y f with f on the rail: the relative velocity across the contact of the
    # reported forces must be (0, A); the wheel velocity is -Y_W f, and equals the
    # modal sum of the modal velocities (a second code path through mobility_vl).
    system, law, op = metro(0.005)
    res = find_crossings(system, law, op)
    for c in solve_all(system, law, op, res)[:4]:
        f = np.array([c.normal_force_n, c.tangential_force_n])
        mob = system.mobilities(np.array([c.omega]))
        y = mob.total[0]
        dv = -y @ f
        # (mobilities() and components() round differently at the 1e-8 level; a sign or
        # convention error would be of order 1)
        assert abs(dv[0]) <= 1e-6 * (abs(y[0, 0] * f[0]) + abs(y[0, 1] * f[1]))
        assert dv[1] == pytest.approx(c.slip_velocity_m_s, rel=1e-6)
        np.testing.assert_allclose(c.wheel_velocity_nt, -mob.wheel[0] @ f, rtol=1e-6)
        phi = system.wheel_mode_shapes_nt()
        np.testing.assert_allclose(phi @ c.modal_velocities, c.wheel_velocity_nt, rtol=1e-12)
        # The dominant modal velocity is the crossing's own mode.
        assert int(np.argmax(np.abs(c.modal_velocities))) == next(
            x.mode_index for x in res.unstable if x.frequency_hz == c.frequency_hz)


def test_harmonics_from_independent_fourier_integral():
    system, law, op = metro(0.005)
    res = find_crossings(system, law, op)
    c = solve_limit_cycle(system, law, op, res.unstable[0], n_time=256)
    assert [h.order for h in c.harmonics] == list(HARMONIC_ORDERS)
    # Independent quadrature of F(t) = mu(s, F_n) F_n over the cycle, at 4096 points.
    t = np.linspace(0.0, 2 * math.pi, 4096, endpoint=False)
    dv = c.slip_velocity_m_s * np.cos(t)
    fn = np.maximum(op.normal_load_n + np.real(c.normal_force_n * np.exp(1j * t)), 0.0)
    force = law.evaluate(op.creepage + dv / op.speed_m_s, fn, op.speed_m_s).mu * fn
    ynn, ynt, ytt = system.components(np.array([h.frequency_hz * 2 * math.pi for h in c.harmonics]))
    for i, h in enumerate(c.harmonics):
        fk = 2.0 * np.mean(force * np.exp(-1j * h.order * t))
        assert h.force_t_n == pytest.approx(fk, rel=1e-3, abs=1e-3 * abs(c.friction_force_n))
        assert h.frequency_hz == pytest.approx(h.order * c.frequency_hz, rel=1e-12)
        assert h.fundamental_frequency_hz == c.frequency_hz and h.fundamental_mode == c.mode
        # Contact closed at k omega: f_n = -(Y_nt/Y_nn) f_t, dv_t = -Y_eq f_t, dv_n = 0.
        assert h.force_n_n == pytest.approx(-ynt[i] / ynn[i] * h.force_t_n, rel=1e-9)
        dv_k = -np.array([[ynn[i], ynt[i]], [ynt[i], ytt[i]]]) @ np.array([h.force_n_n, h.force_t_n])
        assert abs(dv_k[0]) <= 1e-9 * abs(dv_k[1])
        assert h.slip_velocity_m_s == pytest.approx(dv_k[1], rel=1e-9)
        # The wheel is off resonance at k omega: its response is far below the fundamental's.
        assert np.abs(h.wheel_velocity_nt).max() < 0.1 * np.abs(c.wheel_velocity_nt).max()
    assert abs(2.0 * np.mean(force * np.exp(-1j * t))) == pytest.approx(abs(c.friction_force_n), rel=1e-3)


def test_falling_law_without_adhesion_cycle_limited_by_sliding_reversal():
    # Fingberg's bare sliding law falls for every s > 0; only the jump to -mu at
    # reversal dissipates, so the cycle sits just above A = alpha V and reverses.
    law = Fingberg(0.4)
    op = OperatingPoint(5.0, 0.01, 40e3)
    system = ContactSystem(single_mode(1e-3), load_rail({'preset': 'uic60_medium'}), 0.0, 0.0, 1.1e9, 0.9e9)
    res = find_crossings(system, law, op)
    c = solve_limit_cycle(system, law, op, res.unstable[0], n_time=512)
    av = op.creepage * op.speed_m_s
    assert c.exists
    assert 1.0 <= c.slip_velocity_m_s / av <= 1.01
    assert c.sliding_reverses and c.creepage_min < 0.0
    assert c.creepage_min == pytest.approx(op.creepage - c.slip_velocity_m_s / op.speed_m_s, rel=1e-9)


def test_imposed_large_amplitude_loses_contact_and_reverses():
    # Strong normal coupling (inclined contact on a rigid rail): at A = 3 alpha V the
    # normal load N + |c| A cos(theta + arg c) is clipped at zero for
    # arccos(N / (|c| A)) / pi of the period, and the creepage changes sign.
    law = ShenHedrickElkins(0.3, 8e6, 51e3)
    op = OperatingPoint(5.0, 0.01, 5e3)
    system = ContactSystem(single_mode(1e-3), RIGID, 0.6, 0.0, 1e9, math.inf)
    omega = 2 * math.pi * 2000.0
    a = 3.0 * op.creepage * op.speed_m_s
    c = cycle_at_amplitude(system, law, op, omega, a, n_time=4096)
    ynn, ynt, ytt = system.components(np.array([omega]))
    coupling = abs(ynt[0] / (ynn[0] * (ytt[0] - ynt[0] ** 2 / ynn[0])))
    assert coupling * a > op.normal_load_n
    assert c.contact_lost and c.normal_load_min_n == 0.0
    assert c.contact_loss_fraction == pytest.approx(math.acos(op.normal_load_n / (coupling * a)) / math.pi,
                                                    abs=1e-3)
    assert c.normal_load_max_n == pytest.approx(op.normal_load_n + coupling * a, rel=1e-5)
    assert c.sliding_reverses and c.creepage_min == pytest.approx(op.creepage - a / op.speed_m_s)
    # A smaller imposed cycle keeps both contact and sliding direction.
    small = cycle_at_amplitude(system, law, op, omega, 0.05 * op.normal_load_n / coupling)
    assert not small.contact_lost and not small.sliding_reverses


def test_no_cycle_is_reported_with_reason():
    # Above zeta_lim the review mode is linearly stable at its crossing.
    op = OperatingPoint(10.0, 0.005, 42e3)
    system = ContactSystem(single_mode(0.02, 1003.0, 156.0), RIGID)
    c = solve_limit_cycle(system, ReviewCreepCurve(), op, 2 * math.pi * 1003.0)
    assert not c.exists and 'linearly stable' in c.reason
    assert c.slip_velocity_m_s == 0.0 and c.harmonics == () and not np.any(c.modal_velocities)
    # Unstable, but the search stops below the cycle (A ~ 0.04 m/s).
    unstable = ContactSystem(single_mode(1e-3, 1003.0, 156.0), RIGID)
    c = solve_limit_cycle(unstable, ReviewCreepCurve(), op, 2 * math.pi * 1003.0, a_max_m_s=1e-3)
    assert not c.exists and 'no stable power balance below A_max' in c.reason
    # A friction modifier (positive slope) leaves the metro wheel without any cycle.
    system, _, op = metro()
    modifier = FrictionModifier(0.2, creep_stiffness_n=8e6, reference_load_n=51e3)
    res = find_crossings(system, modifier, op)
    assert solve_all(system, modifier, op, res) == ()
    for c in res.crossings[:5]:
        assert not solve_limit_cycle(system, modifier, op, c).exists


def test_power_balance_curve_shape_for_chiello_fig4():
    # Chiello Fig. 4: normalised powers constant in the linear domain, then the
    # normalised injected power falls to the dissipated one at the cycle amplitude.
    system, law, op = metro()
    res = find_crossings(system, law, op)
    c = next(x for x in res.unstable if x.mode == '(4,0)')
    cycle = solve_limit_cycle(system, law, op, c)
    a = np.geomspace(1e-5, 0.2, 60)
    w_inj, w_dis = power_balance(system, law, op, c.omega, a)
    norm_inj, norm_dis = w_inj / a**2, w_dis / a**2
    np.testing.assert_allclose(norm_dis, norm_dis[0], rtol=1e-12)
    assert norm_inj[0] / norm_dis[0] == pytest.approx(c.loop_gain, rel=1e-3)
    assert np.all(np.diff(norm_inj[(a > 0.03) & (a < 1.5 * cycle.slip_velocity_m_s)]) < 0)
    cross = a[np.nonzero(norm_inj < norm_dis)[0][0]]
    assert cross == pytest.approx(cycle.slip_velocity_m_s, rel=0.2)


def test_bad_input_raises_parameter_error():
    system, law, op = metro()
    with pytest.raises(ParameterError, match='amplitudes'):
        power_balance(system, law, op, 1e4, [-1.0])
    with pytest.raises(ParameterError, match='omega'):
        power_balance(system, law, op, -1.0, [0.01])
    with pytest.raises(ParameterError, match='n_time'):
        power_balance(system, law, op, 1e4, [0.01], n_time=4)
    with pytest.raises(ParameterError, match='a_max_m_s'):
        solve_limit_cycle(system, law, op, 1e4, a_max_m_s=float('nan'))
    with pytest.raises(ParameterError, match='operating_point'):
        solve_limit_cycle(system, law, {'speed_m_s': 8.0}, 1e4)
    with pytest.raises(ParameterError, match='amplitude_m_s'):
        cycle_at_amplitude(system, law, op, 1e4, 0.0)


def test_loop_gain_consistency_with_stability_module():
    # The balance uses system.components; the Nyquist module its own path: at a
    # crossing the small-amplitude ratio W_inj / W_dis must equal Re H from loop_gain.
    system, law, op = metro(0.005)
    res = find_crossings(system, law, op)
    c = res.unstable[0]
    h = loop_gain(system, law, op, np.array([c.omega]))[0]
    a = 1e-6
    w_inj, w_dis = power_balance(system, law, op, c.omega, [a], n_time=128)
    assert w_inj[0] / w_dis[0] == pytest.approx(h.real, rel=1e-4)


# --- the bracketed root search of the balance -----------------------------------------

def _root_search(fun, lo, hi, **kw):
    from squeal_ros.model.limit_cycle import _falling_root
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    calls = []

    def f(sel, x):
        calls.append(x.shape)
        return np.stack([fun[i](x[j]) for j, i in enumerate(sel)])

    return _falling_root(lo, hi, np.array([fun[i](lo[i]) for i in range(lo.size)]),
                         np.array([fun[i](hi[i]) for i in range(lo.size)]), f, **kw), calls


def test_root_search_smooth_kinked_and_jumping_functions():
    # A smooth steep fall (as the balance of the Chiello metro case), a kink at the
    # root (contact loss), and a jump across zero (Coulomb friction): each root to
    # rtol in log A, the smooth one in at most four steps.
    smooth = lambda a: 2500.0 - 4e4 * (np.log(a) + 3.3) ** 2 * (np.log(a) > -3.3)
    kink = lambda a: np.where(a < 0.02, 1.0 - a / 0.02, 3.0 * (1.0 - a / 0.02))
    jump = lambda a: np.where(a < 0.0123, 5.0, -1.0)
    roots, calls = _root_search([smooth, kink, jump], [0.03, 1e-3, 1e-3], [0.09, 0.1, 0.1])
    expected = [math.exp(-3.3 + math.sqrt(2500.0 / 4e4)), 0.02, 0.0123]
    assert np.allclose(np.log(roots), np.log(expected), atol=1e-5, rtol=0)
    assert len(calls) <= 60 and all(shape[1] == 3 for shape in calls)
    smooth_only, calls = _root_search([smooth], [0.03], [0.09])
    assert len(calls) <= 4 and abs(math.log(smooth_only[0] / expected[0])) <= 1e-5
