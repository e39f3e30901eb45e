"""Quasi-static curving: angle of attack, creepages, load transfer, validation."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from squeal_ros.model.curving import (
    G_M_S2,
    Track,
    Vehicle,
    balance_speed_m_s,
    curving_operating_point,
    load_vehicle,
    track_from_dict,
    vehicle_from_dict,
)
from squeal_ros.validation import ParameterError

METRO = load_vehicle('metro_bogie')


def test_metro_preset_carries_chiello_load_and_wheel():
    # Chiello et al. 2022 sec. 3.1: N = 51 kN per wheel, 86 cm wheel.
    assert METRO.static_wheel_load_n == pytest.approx(51e3)
    assert METRO.wheel_radius_m == pytest.approx(0.43)
    assert METRO.bogie_wheelbase_m == pytest.approx(2.3)


def test_metro_bogie_in_100_m_curve_has_about_10_mrad():
    p = curving_operating_point(100.0, 30 / 3.6, METRO)
    # Mid-chord rigid bogie: alpha = (2.3 / 2) / 100 = 11.5 mrad (9-12 mrad expected for a 100 m curve).
    assert 9e-3 <= p.angle_of_attack_rad <= 12e-3
    assert p.angle_of_attack_rad == pytest.approx(1.15 / 100.0, rel=1e-12)
    assert p.lateral_creepage == p.angle_of_attack_rad  # doc/model.md: s0 = alpha
    # Chiello's 11 mrad is reached at R = 1.15 / 0.011 = 104.5 m.
    r_chiello = 1.15 / 0.011
    assert curving_operating_point(r_chiello, 8.0, METRO).angle_of_attack_rad == pytest.approx(0.011, rel=1e-12)


def test_mid_chord_angle_matches_exact_circle_geometry():
    # Bogie centre on a circle of radius R with its frame along the tangent
    # there; the leading axle, a ahead, sees the track tangent turned by
    # atan(a / R) at its nearest track point: that is its angle of attack.
    a = 1.15
    for r in (30.0, 100.0, 1000.0):
        exact = math.atan2(a, r)
        got = curving_operating_point(r, 5.0, METRO).angle_of_attack_rad
        assert got == pytest.approx(exact, rel=(a / r) ** 2)


def test_angle_of_attack_is_inverse_in_radius():
    radii = np.geomspace(50.0, 1000.0, 15)
    p = curving_operating_point(radii, 10.0, METRO)
    alpha = np.asarray(p.angle_of_attack_rad)
    assert alpha.shape == radii.shape
    np.testing.assert_allclose(alpha * radii, 1.15, rtol=1e-12)
    slope = np.polyfit(np.log(radii), np.log(alpha), 1)[0]
    assert slope == pytest.approx(-1.0, abs=1e-9)
    # The curving factor scales it: trailing axle radial (factor 2) doubles alpha.
    free = Vehicle(**{**METRO.__dict__, 'curving_factor': 2.0})
    assert curving_operating_point(100.0, 10.0, free).angle_of_attack_rad == pytest.approx(0.023)


def test_tangent_track_has_no_creepage():
    p = curving_operating_point(math.inf, 20.0, METRO)
    assert p.angle_of_attack_rad == 0.0
    assert p.lateral_creepage == 0.0
    assert p.longitudinal_creepage == 0.0
    assert p.wheelset_shift_m == 0.0
    assert p.lateral_contact_offset_m == 0.0
    assert p.normal_load_n == pytest.approx(51e3)
    # Track default is tangent track too (radius None -> track.curve_radius_m).
    assert curving_operating_point(None, 20.0, METRO).angle_of_attack_rad == 0.0


def test_balance_speed_gives_equal_wheel_loads():
    track = Track(cant_m=0.1)
    r = 150.0
    vb = balance_speed_m_s(r, track)
    # Independent arithmetic: V_b^2 / (g R) = D / s.
    assert vb == pytest.approx(math.sqrt(9.80665 * 150.0 * 0.1 / 1.5), rel=1e-12)
    p = curving_operating_point(r, vb, METRO, track)
    assert p.normal_load_n == pytest.approx(51e3, rel=1e-12)
    assert p.outer_normal_load_n == pytest.approx(51e3, rel=1e-12)
    assert p.cant_deficiency_m == pytest.approx(0.0, abs=1e-12)


def test_above_balance_speed_the_inner_wheel_unloads():
    track = Track(cant_m=0.1)
    p = curving_operating_point(100.0, 15.0, METRO, track)
    # By hand: a_q = 15^2/100 - 9.80665 * 0.1 / 1.5 = 1.596223 m/s^2,
    # transfer = 2 * 1.3 * a_q / (9.80665 * 1.5) = 0.282134, Q_in = 51 kN * (1 - 0.282134).
    assert p.lateral_acceleration_m_s2 == pytest.approx(1.596223, rel=1e-6)
    assert p.normal_load_n == pytest.approx(51000.0 * (1.0 - 0.282134), rel=1e-5)
    assert p.normal_load_n < 51e3 < p.outer_normal_load_n
    assert p.normal_load_n + p.outer_normal_load_n == pytest.approx(102e3, rel=1e-12)
    # Below balance speed (cant excess) the inner wheel carries more.
    slow = curving_operating_point(100.0, 2.0, METRO, track)
    assert slow.normal_load_n > 51e3 and slow.lateral_acceleration_m_s2 < 0.0
    # EN 13803 practical form: I [mm] = 11.8 V[km/h]^2 / R - D [mm].
    v_kmh = 15.0 * 3.6
    assert p.cant_deficiency_m * 1e3 == pytest.approx(11.8 * v_kmh**2 / 100.0 - 100.0, rel=2e-3)


def test_overturning_load_is_clipped_and_flagged():
    speeds = np.array([5.0, 20.0, 40.0])
    p = curving_operating_point(100.0, speeds, METRO)
    # Q_in <= 0 when V^2 / R >= g s / (2 h) = 5.657 m/s^2, i.e. V >= 23.8 m/s at R = 100 m.
    v_limit = math.sqrt(100.0 * G_M_S2 * 1.5 / (2 * 1.3))
    assert 20.0 < v_limit < 40.0
    np.testing.assert_array_equal(p.inner_wheel_unloaded, [False, False, True])
    assert p.normal_load_n[2] == 0.0 and p.normal_load_n[1] > 0.0


def test_wheelset_shift_longitudinal_creepage_and_contact_offset():
    # Large radius: pure rolling, y = r0 l0 / (lambda R), no longitudinal creepage.
    p = curving_operating_point(2000.0, 20.0, METRO)
    assert p.wheelset_shift_m == pytest.approx(0.43 * 0.75 / (0.2 * 2000.0), rel=1e-12)
    assert p.longitudinal_creepage == pytest.approx(0.0, abs=1e-15)
    # Sharp curve: flange contact caps the shift at the clearance; the radius
    # difference no longer compensates: xi = l0/R - lambda c / r0.
    q = curving_operating_point(100.0, 8.0, METRO)
    assert q.wheelset_shift_m == pytest.approx(0.005)
    assert q.longitudinal_creepage == pytest.approx(0.75 / 100.0 - 0.2 * 0.005 / 0.43, rel=1e-12)
    # Contact moves towards the field side (De Beer sign: x s0 > 0 squeals).
    assert q.lateral_contact_offset_m == pytest.approx(0.005)
    none = curving_operating_point(100.0, 8.0, METRO, contact_offset_model='none')
    assert none.lateral_contact_offset_m == 0.0


def test_vectorised_over_radius_and_speed_grid():
    radii = np.array([[50.0], [100.0], [np.inf]])
    speeds = np.array([2.0, 5.0, 10.0, 15.0])
    p = curving_operating_point(radii, speeds, METRO, Track(cant_m=0.05))
    assert np.shape(p.normal_load_n) == (3, 4)
    for i, r in enumerate(radii[:, 0]):
        for j, v in enumerate(speeds):
            single = curving_operating_point(r, v, METRO, Track(cant_m=0.05))
            assert p.normal_load_n[i, j] == pytest.approx(single.normal_load_n, rel=1e-14)
            assert p.angle_of_attack_rad[i, j] == pytest.approx(single.angle_of_attack_rad, rel=1e-14)
    json.dumps(p.as_dict())


@pytest.mark.parametrize('radius', [0.0, -50.0, float('nan')])
def test_bad_radius_names_the_field(radius):
    with pytest.raises(ParameterError) as err:
        curving_operating_point(radius, 10.0, METRO)
    assert err.value.field == 'radius_m'


@pytest.mark.parametrize('speed', [-1.0, float('nan'), float('inf'), 'fast'])
def test_bad_speed_names_the_field(speed):
    with pytest.raises(ParameterError) as err:
        curving_operating_point(100.0, speed, METRO)
    assert err.value.field == 'speed_m_s'


def test_bad_element_of_an_array_is_reported_with_its_index():
    with pytest.raises(ParameterError) as err:
        curving_operating_point(100.0, [1.0, 2.0, -3.0], METRO)
    assert err.value.field == 'speed_m_s[2]' and err.value.value == -3.0
    with pytest.raises(ParameterError) as err:
        curving_operating_point(100.0, 10.0, METRO, contact_offset_model='flange')
    assert err.value.field == 'contact_offset_model'


def test_bad_vehicle_and_track_fields_are_named():
    with pytest.raises(ParameterError) as err:
        vehicle_from_dict({'preset': 'metro_bogie', 'axle_load_n': 0.0})
    assert err.value.field == 'vehicle.axle_load_n'
    with pytest.raises(ParameterError) as err:
        vehicle_from_dict({'preset': 'metro_bogie', 'axle_load_n': -5.0}, 'scenario.vehicle')
    assert err.value.field == 'scenario.vehicle.axle_load_n'
    with pytest.raises(ParameterError) as err:
        vehicle_from_dict({'preset': 'metro_bogie', 'wheelbase_m': 2.0})  # typo
    assert err.value.field == 'vehicle.wheelbase_m'
    with pytest.raises(ParameterError) as err:
        vehicle_from_dict({'preset': 'no_such_vehicle'})
    assert err.value.field == 'vehicle.preset' and 'metro_bogie' in err.value.allowed
    with pytest.raises(ParameterError) as err:
        track_from_dict({'curve_radius_m': -10.0})
    assert err.value.field == 'track.curve_radius_m'
    with pytest.raises(ParameterError) as err:
        track_from_dict({'cant': 0.1})
    assert err.value.field == 'track.cant'
    assert track_from_dict({'curve_radius_m': 'inf', 'cant_m': 0.08}).curve_radius_m == math.inf


def test_all_vehicle_presets_load_and_scale_sensibly():
    tram = load_vehicle('tram_bogie')
    main = load_vehicle('mainline_coach')
    r = 200.0
    alphas = [curving_operating_point(r, 10.0, v).angle_of_attack_rad for v in (tram, METRO, main)]
    # alpha = a / R with a = 0.9, 1.15, 1.25 m.
    np.testing.assert_allclose(alphas, [0.9 / r, 1.15 / r, 1.25 / r], rtol=1e-12)
