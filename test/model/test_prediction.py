"""Tests of squeal_ros.model.prediction: cycles, levels and what-ifs of whole scenarios."""
import math

import numpy as np
import pytest

from squeal_ros.acoustics import AIR_DENSITY_KG_M3, SPEED_OF_SOUND_M_S, a_weighting_db
from squeal_ros.model.prediction import SquealPredictor, predict, radiator_of, what_if
from squeal_ros.model.radiation import radiation_efficiency
from squeal_ros.model.scenario import load_scenario
from squeal_ros.validation import ParameterError
from squeal_ros.wire import PREDICTED_COLUMNS


@pytest.fixture(scope='module')
def metro():
    sc = load_scenario('metro_wheel')
    return sc, predict(sc)


def test_metro_chiello_case_orders_of_magnitude(metro):
    # 30 km/h, 11 mrad, Rodel-type rail (Chiello 2022 sec. 3): several unstable
    # 0-nodal-circle axial modes, amplitudes 0.01-0.1 m/s, L_W 100-125 dB re 1 pW.
    _, pred = metro
    axial0 = [t for t in pred.fundamentals if t.mode.endswith(',0)')]
    assert len(axial0) >= 5
    for t in axial0:
        assert t.limit_cycle == 'stable cycle'
        assert 0.01 <= t.slip_velocity_m_s <= 0.1
        assert 100.0 <= t.lw_db <= 125.0
    # the cycle cannot slide faster than it creeps: A stays below alpha V (review sec. 2.3)
    op = pred.operating_point
    assert all(t.slip_velocity_m_s < op.creepage * op.speed_m_s for t in pred.fundamentals)


def test_levels_recomputed_independently(metro):
    sc, pred = metro
    rad = radiator_of(sc)
    rec = pred.receiver
    cyc = next(c for c in pred.cycles if c.exists and c.mode == '(4,0)')
    tone = next(t for t in pred.fundamentals if t.mode == '(4,0)')
    power = 0.0
    for mode, q in zip(sc.wheel.modes, cyc.modal_velocities):
        family = 'axial' if mode.family in ('axial', 'rigid') else mode.family
        area = rad.radiating_area_m2 if family == 'axial' else 2 * math.pi * rad.radius_m * rad.tyre_width_m
        sigma = float(radiation_efficiency(cyc.frequency_hz, mode.nodal_diameters, rad.radius_m, family))
        power += AIR_DENSITY_KG_M3 * SPEED_OF_SOUND_M_S * area * sigma * abs(q) ** 2 / (2 * rad.mass_kg)
    lw = 10 * math.log10(power / 1e-12)
    assert tone.lw_db == pytest.approx(lw, abs=1e-9)
    assert tone.spl_db == pytest.approx(lw - 10 * math.log10(2 * math.pi * rec.distance_m**2), abs=1e-9)
    assert tone.spl_dba == pytest.approx(tone.spl_db + float(a_weighting_db(tone.frequency_hz)), abs=1e-9)
    # the tangential force of the cycle is -A / Y_eq
    ynn, ynt, ytt = sc.system().components(np.array([cyc.omega]))
    y_eq = ytt - ynt**2 / ynn
    assert tone.contact_force_n == pytest.approx(abs(cyc.slip_velocity_m_s / y_eq[0]), rel=1e-6)


def test_harmonics_linked_to_fundamentals(metro):
    _, pred = metro
    fund = {t.frequency_hz: t for t in pred.fundamentals}
    harmonics = [t for t in pred.tones if t.harmonic_of is not None]
    assert harmonics
    for h in harmonics:
        assert h.harmonic_of in fund
        assert h.frequency_hz == pytest.approx(h.order * h.harmonic_of, rel=1e-12)
        assert 2 <= h.order <= 5 and h.mode == fund[h.harmonic_of].mode
        assert h.spl_dba < fund[h.harmonic_of].spl_dba + 10  # a harmonic does not dominate by far


def test_rows_layout(metro):
    _, pred = metro
    rows = pred.rows()
    assert rows.shape == (len(pred.tones), len(PREDICTED_COLUMNS))
    col = {c: i for i, c in enumerate(PREDICTED_COLUMNS)}
    fund_rows = rows[np.isnan(rows[:, col['harmonic_of_hz']])]
    assert np.all(fund_rows[:, col['loop_gain']] > 1)
    harm_rows = rows[~np.isnan(rows[:, col['harmonic_of_hz']])]
    assert np.all(np.isnan(harm_rows[:, col['loop_gain']]))


def test_friction_modifier_removes_or_lowers_every_tone(metro):
    sc, pred = metro
    base, variants = what_if(sc)
    fm = next(v for v in variants if v.name == 'friction_modifier')
    assert set(fm.changes_db) == {t.mode for t in base.fundamentals}
    assert all(c <= -10.0 for c in fm.changes_db.values())  # control-measures paper: 10-25 dB
    # dampers lower, never raise, the total
    damp = next(v for v in variants if v.name == 'wheel_damping')
    assert damp.total_change_db < 0


def test_predictor_curving_cache_and_tangent_track():
    sc = load_scenario('metro_wheel')
    p = SquealPredictor(sc)
    a = p.predict_for(8.33, 120.0)
    b = p.predict_for(8.34, 120.1)  # within the rounding of the cache
    assert a is b and p.evaluations == 1
    assert a.operating_point.creepage == pytest.approx(1.15 / 120.0, rel=0.01)
    sharp, wide = p.predict_for(8.33, 80.0), p.predict_for(8.33, 600.0)
    assert sharp.total_spl_dba() > 80.0 and wide.tones == ()
    tangent = p.predict_for(8.33, math.inf)
    assert tangent.tones == () and tangent.operating_point is None and 'tangent' in tangent.note
    stopped = p.predict_for(0.0, 100.0)
    assert stopped.tones == () and 'standstill' in stopped.note
    fm = p.predict_for(8.33, 120.0, friction_modifier_on=True)
    assert fm.friction_modifier_on and fm.total_spl_dba() < a.total_spl_dba() - 10


@pytest.mark.parametrize('speed,radius,field', [
    (float('nan'), 100.0, 'speed_m_s'), (-1.0, 100.0, 'speed_m_s'), (151.0, 100.0, 'speed_m_s'),
    (5.0, 0.0, 'radius_m'), (5.0, -20.0, 'radius_m'), (5.0, float('nan'), 'radius_m')])
def test_bad_operating_points_named(speed, radius, field):
    p = SquealPredictor(load_scenario('metro_wheel'))
    with pytest.raises(ParameterError) as err:
        p.predict_for(speed, radius)
    assert err.value.field == field


# ----------------------------------------------------------------------------
# Ranking: which tone is heard (mode competition)

def _tone(f, sigma, h=10.0, spl=90.0):
    from squeal_ros.model.prediction import Tone
    return Tone(f, 'x', 1, h, sigma, 0.05, 100.0, 110.0, spl, spl, None, 'stable cycle')


def test_rank_likelihoods_follow_the_growth_lag():
    from squeal_ros.model.prediction import GROWTH_LOG_RATIO, Tone, rank_fundamentals
    tones = [_tone(500.0, 150.0), _tone(1000.0, 150.0, spl=95.0), _tone(2000.0, 100.0),
             Tone(1500.0, 'y', 1, 3.0, 20.0, limit_cycle='no cycle'),
             Tone(2000.0 * 2, 'x', 2, harmonic_of=2000.0, spl_dba=70.0)]
    out = {(t.frequency_hz, t.order): t for t in rank_fundamentals(tones, {500.0: 0.005})}
    # Independent: weights 1, 1, e^-(1/3) ln 1e3 = 1e-1, normalised.
    w = np.array([1.0, 1.0, 1e3 ** (-1.0 / 3.0)])
    p = w / w.sum()
    assert out[(500.0, 1)].likelihood == pytest.approx(p[0], rel=1e-12)
    assert out[(2000.0, 1)].likelihood == pytest.approx(p[2], rel=1e-12)
    assert math.log(1e3) == GROWTH_LOG_RATIO
    # Equal likelihood: the louder ranks first; both dominant; the slow one is not.
    assert (out[(1000.0, 1)].rank, out[(500.0, 1)].rank, out[(2000.0, 1)].rank) == (1, 2, 3)
    assert out[(1000.0, 1)].dominant and out[(500.0, 1)].dominant and not out[(2000.0, 1)].dominant
    # No cycle: likelihood 0, ranked last, not dominant; the harmonic carries its fundamental's.
    assert (out[(1500.0, 1)].likelihood, out[(1500.0, 1)].rank, out[(1500.0, 1)].dominant) == (0.0, 4, False)
    h = out[(4000.0, 2)]
    assert (h.rank, h.likelihood, h.dominant) == (3, out[(2000.0, 1)].likelihood, False)
    # Uncertainty: the mode's own where given, else the 2 % default.
    assert out[(500.0, 1)].relative_uncertainty == 0.005
    assert out[(1000.0, 1)].relative_uncertainty == 0.02 == h.relative_uncertainty


def test_rank_falls_back_to_loop_gain_without_growth_rates():
    from squeal_ros.model.prediction import rank_fundamentals
    out = rank_fundamentals([_tone(1984.0, math.nan, 16.0, 96.0), _tone(2274.0, math.nan, 24.5, 82.0)])
    big, small = sorted(out, key=lambda t: t.rank)
    assert big.frequency_hz == 2274.0 and big.dominant
    lag = (1 - math.log(16.0) / math.log(24.5)) * math.log(1e3)
    assert small.likelihood == pytest.approx(math.exp(-lag) / (1 + math.exp(-lag)), rel=1e-12)


def test_metro_prediction_ranks_by_growth_rate_and_carries_the_columns():
    sc = load_scenario('metro_wheel')
    pred = SquealPredictor(sc).predict_for(8.33, 100.0)
    funds = pred.fundamentals
    assert len(funds) >= 10
    assert sum(t.likelihood for t in funds) == pytest.approx(1.0, rel=1e-12)
    first = min(funds, key=lambda t: t.rank)
    assert first.growth_rate_per_s == max(t.growth_rate_per_s for t in funds) and first.dominant
    assert sorted(t.rank for t in funds) == list(range(1, len(funds) + 1))
    rows = pred.rows()
    col = {c: i for i, c in enumerate(PREDICTED_COLUMNS)}
    assert PREDICTED_COLUMNS[:7] == ('frequency_hz', 'spl_db', 'spl_dba', 'lw_db', 'slip_velocity_m_s',
                                     'loop_gain', 'harmonic_of_hz')
    for t, r in zip(pred.tones, rows):
        assert r[col['rank']] == t.rank and r[col['dominant']] == float(t.dominant)
        assert r[col['relative_uncertainty']] == 0.02
    js = pred.to_json()['tones']
    assert all({'rank', 'likelihood', 'dominant', 'relative_uncertainty'} <= set(j) for j in js)
    # A mode's own frequency_uncertainty reaches its tone and harmonics.
    from dataclasses import replace
    modes = tuple(replace(m, frequency_uncertainty=0.004) if m.label == first.mode else m for m in sc.wheel.modes)
    pred2 = SquealPredictor(replace(sc, wheel=replace(sc.wheel, modes=modes, _arrays={}))).predict_for(8.33, 100.0)
    own = [t for t in pred2.tones if t.mode == first.mode]
    assert own and all(t.relative_uncertainty == 0.004 for t in own)


def test_rank_one_is_the_time_domain_winner_of_the_two_mode_wheel():
    # The mode-competition study's two-mode case (bench/bench_mode_competition.py): the coupled
    # pair of the review's Table 2 on a rigid rail; the time domain from a small perturbation
    # settles on the higher crossing, the one the ranking puts first (not the louder one).
    from dataclasses import replace

    from squeal_ros.model.prediction import operating_point_for
    from squeal_ros.model.rail import Rail
    from squeal_ros.model.time_domain import simulate
    from squeal_ros.model.wheel import load_wheel
    base = load_scenario('metro_wheel')
    sc = replace(base, wheel=load_wheel('review_two_mode'), rail=Rail(None, None, beam='rigid'),
                 contact=replace(base.contact, tangential_stiffness='rigid'))
    op, _, _ = operating_point_for(sc, 8.33, 100.0)
    pred = predict(sc, op, harmonics=False)
    funds = [t for t in pred.fundamentals if t.limit_cycle == 'stable cycle']
    assert len(funds) == 2
    first = min(funds, key=lambda t: t.rank)
    td = simulate(sc.system(op), sc.friction, op, frequency_hint_hz=first.frequency_hz, block_periods=20,
                  max_periods=1000)
    assert td.oscillating
    assert td.fundamental_hz == pytest.approx(first.frequency_hz, rel=0.03)
    assert first.spl_dba < max(t.spl_dba for t in funds)
