"""Tests of squeal_ros.model.friction: oddness, continuity, derivatives, paper numbers, YAML."""
from __future__ import annotations

import math
from dataclasses import fields

import numpy as np
import pytest

from squeal_ros.model.contact import creep_stiffness_n, hertz_contact
from squeal_ros.model.friction import (
    FRICTION_LAWS,
    ConstantFriction,
    Fingberg,
    FrictionModifier,
    PolachCurve,
    ReviewCreepCurve,
    ShenHedrickElkins,
    StaticDynamic,
    de_beer_weakening,
    fingberg_static_friction,
    fingberg_weakening,
    friction_from_dict,
)
from squeal_ros.validation import ParameterError

N_REF = 50e3
C_REF = 7.4e6  # G a b C22 of a 0.46 m wheel on a 0.3 m crown, order of magnitude

# name -> (law, jump at s = 0, |s| V of velocity kinks, C |s| of creepage kinks)
LAWS = {
    'constant': (ConstantFriction(0.3), True, (), ()),
    'she_de_beer': (ShenHedrickElkins(0.35, C_REF, N_REF), False, (), ()),
    'she_exponential': (ShenHedrickElkins(0.35, C_REF, N_REF, weakening='exponential',
                                          lambda_ratio=0.6, kappa_s_per_m=8.0), False, (), ()),
    'she_none': (ShenHedrickElkins(0.35, C_REF, N_REF, load_exponent=0.5, weakening='none'), False, (), ()),
    'review': (ReviewCreepCurve(), False, (), ()),
    'fingberg_sliding': (Fingberg(0.4), True, (), ()),
    'fingberg_creep': (Fingberg(0.4, C_REF, N_REF), False, (), ()),
    'static_dynamic_sliding': (StaticDynamic(0.4, 0.25, 0.05), True, (0.05,), ()),
    'static_dynamic_creep': (StaticDynamic(0.4, 0.25, 0.05, C_REF, N_REF), False, (0.05,), ()),
    'polach': (PolachCurve(), False, (), (1.0,)),
    'modifier_creep': (FrictionModifier(0.2, C_REF, N_REF), False, (), ()),
    'modifier_sliding': (FrictionModifier(0.15, low_speed_ratio=0.5, kappa_s_per_m=3.0), True, (), ()),
}

S_POS = np.concatenate([np.geomspace(1e-5, 0.2, 41), [0.0011, 0.0052, 0.011, 0.03]])
S_GRID = np.concatenate([-S_POS[::-1], S_POS])
LOADS = np.array([20e3, 42e3, 100e3])
SPEEDS = np.array([1.0, 8.3, 30.0])


def _grid() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    s, n, v = np.meshgrid(S_GRID, LOADS, SPEEDS, indexing='ij')
    return s, n, v


def _near_kink(law_entry, s: np.ndarray, n: np.ndarray, v: np.ndarray, rel: float = 1e-4) -> np.ndarray:
    """Points within a relative distance of a documented kink (derivative jump)."""
    law, _, v_kinks, w_kinks = law_entry
    mask = np.zeros(s.shape, bool)
    for vk in v_kinks:
        mask |= np.abs(np.abs(s) * v - vk) < rel * vk
    for wk in w_kinks:
        mask |= np.abs(law.c * np.abs(s) - wk) < rel * wk
    # SHE saturation at u = 3 is C1 only (second derivative jumps): FD is
    # O(h) there, keep away by the same margin.
    creep = getattr(law, 'creep_stiffness_n', None)
    if creep is not None:
        level = getattr(law, 'mu_static', None) or law.level
        s_sat = 3.0 * level * n / (creep * (n / law.reference_load_n) ** law.load_exponent)
        mask |= np.abs(np.abs(s) - s_sat) < rel * s_sat
    return mask


@pytest.mark.parametrize('name', LAWS)
def test_oddness(name: str) -> None:
    law = LAWS[name][0]
    s, n, v = _grid()
    plus = law.evaluate(s, n, v)
    minus = law.evaluate(-s, n, v)
    np.testing.assert_allclose(minus.mu, -plus.mu, rtol=0, atol=1e-12)
    np.testing.assert_allclose(minus.dmu_ds, plus.dmu_ds, rtol=0, atol=1e-12 * np.max(np.abs(plus.dmu_ds)))
    np.testing.assert_allclose(minus.dmu_dn, -plus.dmu_dn, rtol=0, atol=1e-12 * (np.max(np.abs(plus.dmu_dn)) + 1e-30))
    assert np.all(law.coefficient(0.0, n, v) == 0.0)
    # mu has the sign of s (friction opposes the sliding of the wheel over the rail)
    assert np.all(plus.mu[s > 0] > 0.0)


@pytest.mark.parametrize('name', LAWS)
def test_continuity(name: str) -> None:
    law, jump, _, _ = LAWS[name]
    for load, speed in ((20e3, 1.0), (100e3, 30.0)):
        s = 5e-7 * np.arange(-100000, 100001)  # s = 0 is exactly a grid point
        value = law.evaluate(s, load, speed)
        step = np.abs(np.diff(value.mu))
        ds = s[1] - s[0]
        # Lipschitz bound from the analytic slope on both ends of each step
        slope = np.maximum(np.abs(value.dmu_ds[1:]), np.abs(value.dmu_ds[:-1]))
        bound = 1.5 * slope * ds + 1e-12
        zero = 100000
        bad = np.flatnonzero(step > bound)
        if jump:
            # the only jumps are the two half-steps around s = 0 (mu(0) = 0),
            # each of the friction level at vanishing sliding
            assert set(bad) <= {zero - 1, zero}
            level = float(law.coefficient(1e-12, load, speed))
            assert step[zero - 1] == pytest.approx(level, abs=bound[zero - 1])
            assert step[zero] == pytest.approx(level, abs=bound[zero])
            assert level > 0.05
        else:
            assert bad.size == 0, (s[bad], step[bad], bound[bad])


@pytest.mark.parametrize('name', LAWS)
def test_derivatives_against_finite_differences(name: str) -> None:
    entry = LAWS[name]
    law = entry[0]
    s, n, v = _grid()
    value = law.evaluate(s, n, v)
    hs = 1e-6 * np.abs(s)
    fd_s = (law.coefficient(s + hs, n, v) - law.coefficient(s - hs, n, v)) / (2.0 * hs)
    hn = 1e-6 * n
    fd_n = (law.coefficient(s, n + hn, v) - law.coefficient(s, n - hn, v)) / (2.0 * hn)
    keep = ~_near_kink(entry, s, n, v)
    assert keep.sum() > 0.9 * keep.size
    scale_s = np.max(np.abs(value.dmu_ds))
    np.testing.assert_allclose(value.dmu_ds[keep], fd_s[keep], rtol=1e-5, atol=1e-8 * scale_s)
    scale_n = np.max(np.abs(value.dmu_dn)) + 1e-30
    np.testing.assert_allclose(value.dmu_dn[keep], fd_n[keep], rtol=1e-5, atol=1e-8 * scale_n)


# ---------------------------------------------------------------------------
# Physical numbers
# ---------------------------------------------------------------------------

def test_she_initial_slope_and_saturation() -> None:
    law = LAWS['she_de_beer'][0]
    for load in LOADS:
        creep = C_REF * (load / N_REF) ** (2.0 / 3.0)
        for speed in SPEEDS:
            value = law.evaluate(0.0, load, speed)
            assert float(value.dmu_ds) == pytest.approx(creep / load, rel=1e-12)
            tiny = 1e-9
            assert float(law.coefficient(tiny, load, speed)) == pytest.approx(creep / load * tiny, rel=1e-6)
    # De Beer eq. 2 factor by hand: w(0.1 m/s) = 1 - 0.5 e^-1.38 - 0.5 e^-69 = 0.874211
    w, _ = de_beer_weakening(np.array([0.1, 1.0]))
    assert w[0] == pytest.approx(0.874211, abs=2e-6)
    assert w[1] == pytest.approx(1 - 0.5 * math.exp(-0.138) - 0.5 * math.exp(-6.9), rel=1e-14)
    # large creepage: fully saturated, mu = mu_static * w(|s| V) exactly
    s_big, speed = 0.1, 8.3
    assert float(law.coefficient(s_big, 42e3, speed)) == pytest.approx(0.35 * float(de_beer_weakening(s_big * speed)[0]),
                                                                      rel=1e-14)
    assert law.saturation_creepage(N_REF) == pytest.approx(3 * 0.35 * N_REF / C_REF)
    # just below saturation the cubic is still rising; the SHE value at u = 1.5 by hand
    s15 = 1.5 * 0.35 * N_REF / C_REF
    expected = 0.35 * (1.5 - 1.5 ** 2 / 3 + 1.5 ** 3 / 27) * float(de_beer_weakening(s15 * 1.0)[0])
    assert float(law.coefficient(s15, N_REF, 1.0)) == pytest.approx(expected, rel=1e-12)


def test_she_load_exponent_matches_hertz() -> None:
    # C ~ N^(2/3) must reproduce the creep stiffness recomputed from Hertz and
    # Kalker at each load (an independent path through contact.py).
    h_ref = hertz_contact(N_REF, 0.46, 0.3)
    law = ShenHedrickElkins(0.3, creep_stiffness_n(h_ref), N_REF, weakening='none')
    for load in (20e3, 100e3):
        direct = ShenHedrickElkins(0.3, creep_stiffness_n(hertz_contact(load, 0.46, 0.3)), load, weakening='none')
        s = np.array([-2e-3, 4e-4, 1e-3])
        np.testing.assert_allclose(law.coefficient(s, load, 5.0), direct.coefficient(s, load, 5.0), rtol=1e-10)
    # more load at fixed creepage: smaller u, smaller mu in the adhesion region
    value = law.evaluate(1e-3, 42e3, 5.0)
    assert float(value.dmu_dn) < 0.0


def test_review_curve_peak_at_papers_creepage() -> None:
    law = ReviewCreepCurve()
    s = np.linspace(1e-5, 0.02, 200001)
    mu = law.coefficient(s, law.TABLE1_LOAD_N, law.TABLE1_SPEED_M_S)
    s_peak = s[np.argmax(mu)]
    assert s_peak == pytest.approx(law.PEAK_CREEPAGE, rel=0.003)
    # the slope changes sign there (review section 2.3) and is falling at the Table 1 point
    value = law.evaluate(np.array([0.9, 1.1]) * law.PEAK_CREEPAGE, law.TABLE1_LOAD_N, law.TABLE1_SPEED_M_S)
    assert value.dmu_ds[0] > 0.0 > value.dmu_ds[1]
    at_table1 = law.evaluate(law.TABLE1_CREEPAGE, law.TABLE1_LOAD_N, law.TABLE1_SPEED_M_S)
    assert float(at_table1.dmu_ds) < 0.0
    # Thompson eq. 2.5 limit damping for the Table 1 mode (156 kg, 1003 Hz, 42 kN, 10 m/s)
    zeta_lim = -42e3 * float(at_table1.dmu_ds) / (2 * 156 * 2 * math.pi * 1003 * 10)
    assert zeta_lim == pytest.approx(0.0064, rel=0.02)
    # the level falls towards lambda * mu_static = 0.3 at large sliding
    assert float(law.coefficient(0.2, 42e3, 10.0)) == pytest.approx(0.3, rel=1e-6)


def test_polach_curve_by_hand() -> None:
    # Two-disk rig paper parameters: A = 2/3, B = 0.1, C = 1/0.005, mu0 = 0.45.
    law = PolachCurve()
    assert (law.mu0, law.a, law.b, law.c) == (0.45, 2 / 3, 0.1, 200.0)
    # w = 0.5: 0.45 (1 - 0.5^3) = 0.39375
    assert float(law.coefficient(0.0025, 400.0, 5.0)) == pytest.approx(0.39375, rel=1e-12)
    # peak at the critical creepage 0.005: mu0
    assert float(law.coefficient(0.005, 400.0, 5.0)) == pytest.approx(0.45, rel=1e-12)
    # the rig's angle of attack 0.025 (w = 5): 0.45 (e^-0.4 / 3 + 2/3) = 0.400548
    assert float(law.coefficient(0.025, 400.0, 5.0)) == pytest.approx(0.400548, abs=1e-6)
    # infinite creep: A mu0 = 0.3
    assert float(law.coefficient(10.0, 400.0, 5.0)) == pytest.approx(0.3, rel=1e-12)
    # initial slope 3 mu0 C = 270, falling slope just past the peak -mu0 (1 - A) B C = -3
    value = law.evaluate(np.array([0.0, 0.005 * (1 + 1e-12)]), 400.0, 5.0)
    np.testing.assert_allclose(value.dmu_ds, [270.0, -3.0], rtol=1e-9)
    assert np.all(value.dmu_dn == 0.0)


def test_fingberg_and_static_dynamic_by_hand() -> None:
    # control-measures paper eq. 8 at v = 1 m/s: 50/101 + 0.1/1.2 = 0.578383
    w, _ = fingberg_weakening(np.array([0.0, 1.0]))
    assert w[0] == pytest.approx(1.0, rel=1e-15)
    assert w[1] == pytest.approx(0.578383, abs=1e-6)
    assert float(Fingberg(0.4).coefficient(0.1, 40e3, 10.0)) == pytest.approx(0.4 * 0.578383, abs=1e-6)
    # eq. 9: half-way down the ramp, then mu_d
    law = StaticDynamic(0.4, 0.25, 0.05)
    assert float(law.coefficient(0.025 / 8.0, 40e3, 8.0)) == pytest.approx(0.325, rel=1e-12)
    assert float(law.coefficient(0.1, 40e3, 8.0)) == pytest.approx(0.25, rel=1e-12)
    assert float(law.evaluate(0.025 / 8.0, 40e3, 8.0).dmu_ds) == pytest.approx(-(0.15 / 0.05) * 8.0, rel=1e-12)
    # with an adhesion region the saturated value is the same sliding law
    creep = StaticDynamic(0.4, 0.25, 0.05, C_REF, N_REF)
    assert float(creep.coefficient(0.1, 40e3, 8.0)) == pytest.approx(0.25, rel=1e-12)
    # De Beer eq. 1: tau 5e8 Pa on both, a = 6 mm, b = 4 mm, F0 = 50 kN -> mu0 = 0.377
    assert fingberg_static_friction(5e8, 5e8, 6e-3, 4e-3, 50e3) == pytest.approx(2.5e8 * math.pi * 24e-6 / 50e3)


@pytest.mark.parametrize('name', ['modifier_creep', 'modifier_sliding'])
def test_friction_modifier_positive_slope(name: str) -> None:
    law = LAWS[name][0]
    s = np.linspace(1e-6, 0.2, 20001)
    for load in LOADS:
        for speed in SPEEDS:
            value = law.evaluate(s, load, speed)
            assert np.all(value.dmu_ds >= 0.0)
            assert np.all(np.diff(value.mu) >= -1e-15)
            assert np.all(value.mu <= law.level)
    assert float(law.coefficient(1.0, 42e3, 30.0)) == pytest.approx(law.level, rel=1e-6)
    assert law.initial_velocity_slope_s_per_m > 0.0


def test_zero_load_is_full_sliding() -> None:
    # Loss of contact in a large cycle: N = 0 must not give NaN.
    law = LAWS['she_de_beer'][0]
    value = law.evaluate(np.array([-1e-3, 0.0, 1e-3]), 0.0, 8.0)
    assert np.all(np.isfinite(value.mu)) and np.all(np.isfinite(value.dmu_ds)) and np.all(np.isfinite(value.dmu_dn))
    assert float(value.mu[2]) == pytest.approx(0.35 * float(de_beer_weakening(8e-3)[0]), rel=1e-14)
    with pytest.raises(ParameterError) as err:
        law.evaluate(1e-3, -1.0, 8.0)
    assert err.value.field == 'friction.normal_load_n'
    with pytest.raises(ParameterError) as err:
        law.evaluate(float('nan'), 1e4, 8.0)
    assert err.value.field == 'friction.creepage'


# ---------------------------------------------------------------------------
# YAML form and validation
# ---------------------------------------------------------------------------

def _as_dict(law) -> dict:
    return {'law': law.name, **{f.name: getattr(law, f.name) for f in fields(law)}}


@pytest.mark.parametrize('name', LAWS)
def test_from_dict_roundtrip(name: str) -> None:
    law = LAWS[name][0]
    assert friction_from_dict(_as_dict(law)) == law
    assert isinstance(law, FRICTION_LAWS[law.name])


def test_from_dict_minimal_and_defaults() -> None:
    assert friction_from_dict({'law': 'review'}) == ReviewCreepCurve()
    assert friction_from_dict({'law': 'polach'}) == PolachCurve()
    she = friction_from_dict({'law': 'she', 'mu_static': 0.3, 'creep_stiffness_n': 7e6, 'reference_load_n': 5e4})
    assert she.load_exponent == pytest.approx(2 / 3) and she.weakening == 'de_beer'
    assert set(FRICTION_LAWS) == {'she', 'fingberg', 'static_dynamic', 'polach', 'constant',
                                  'friction_modifier', 'review'}


@pytest.mark.parametrize(('data', 'field'), [
    ({'law': 'she', 'mu_static': 0.3, 'creep_stiffness_n': 7e6}, 'scenario.friction.reference_load_n'),
    ({'law': 'she', 'mu_static': float('nan'), 'creep_stiffness_n': 7e6, 'reference_load_n': 5e4},
     'scenario.friction.mu_static'),
    ({'law': 'she', 'mu_static': 0.3, 'creep_stiffness_n': -7e6, 'reference_load_n': 5e4},
     'scenario.friction.creep_stiffness_n'),
    ({'law': 'she', 'mu_static': 0.3, 'creep_stiffness_n': 7e6, 'reference_load_n': 5e4, 'lambda_ratio': 0.5},
     'scenario.friction.lambda_ratio'),
    ({'law': 'she', 'mu_static': 0.3, 'creep_stiffness_n': 7e6, 'reference_load_n': 5e4, 'weakening': 'fast'},
     'scenario.friction.weakening'),
    ({'law': 'she', 'mu_static': 0.3, 'creep_stiffness_n': 7e6, 'reference_load_n': 5e4, 'weakening': 'exponential',
      'lambda_ratio': 0.5}, 'scenario.friction.kappa_s_per_m'),
    ({'law': 'fingberg', 'mu_static': 0.3, 'creep_stiffness_n': 7e6}, 'scenario.friction.reference_load_n'),
    ({'law': 'static_dynamic', 'mu_static': 0.3, 'mu_dynamic': 0.4, 'critical_velocity_m_s': 0.1},
     'scenario.friction.mu_dynamic'),
    ({'law': 'static_dynamic', 'mu_static': 0.3, 'mu_dynamic': 0.2, 'critical_velocity_m_s': 0.0},
     'scenario.friction.critical_velocity_m_s'),
    ({'law': 'polach', 'a': 1.5}, 'scenario.friction.a'),
    ({'law': 'polach', 'mu_0': 0.4}, 'scenario.friction.mu_0'),
    ({'law': 'constant'}, 'scenario.friction.mu'),
    ({'law': 'constant', 'mu': True}, 'scenario.friction.mu'),
    ({'law': 'friction_modifier', 'level': 1.2}, 'scenario.friction.level'),
    ({'law': 'coulomb', 'mu': 0.3}, 'scenario.friction.law'),
    ({'mu': 0.3}, 'scenario.friction.law'),
    ([0.3], 'scenario.friction'),
])
def test_from_dict_errors_name_the_field(data, field: str) -> None:
    with pytest.raises(ParameterError) as err:
        friction_from_dict(data, 'scenario.friction')
    assert err.value.field == field
    assert field in str(err.value)


def test_direct_construction_is_validated() -> None:
    with pytest.raises(ParameterError) as err:
        ConstantFriction(-0.1)
    assert err.value.field == 'friction.mu'
    with pytest.raises(ParameterError) as err:
        ShenHedrickElkins(0.3, 7e6, 5e4, load_exponent=1.5)
    assert err.value.field == 'friction.load_exponent'
    with pytest.raises(ParameterError) as err:
        FrictionModifier(0.2, low_speed_ratio=0.0)
    assert err.value.field == 'friction.low_speed_ratio'
