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
