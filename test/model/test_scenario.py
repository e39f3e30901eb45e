"""Tests of squeal_ros.model.scenario: loading and validation of scenario files."""
import copy
import math

import pytest
import yaml

from squeal_ros.model import presets
from squeal_ros.model.scenario import load_scenario, scenario_from_dict
from squeal_ros.validation import ParameterError

BASE = yaml.safe_load(open(presets.find('scenarios', 'metro_wheel'), encoding='utf-8'))


def test_every_scenario_preset_loads():
    names = presets.available('scenarios')
    assert 'metro_wheel' in names
    for name in names:
        sc = load_scenario(name)
        assert sc.name
        kn, kt = sc.contact.stiffnesses(sc.operating_point.normal_load_n)
        assert kn > 0 and kt > 0


def test_metro_scenario_values_are_chiello_case():
    sc = load_scenario('metro_wheel')
    op = sc.operating_point
    assert op.speed_m_s == pytest.approx(30 / 3.6, rel=1e-3)
    assert op.creepage == pytest.approx(0.011)
    assert op.normal_load_n == pytest.approx(51e3)
    # Hertz k_H = 3N / (2 delta) at 51 kN is of order 1e9 N/m for a 0.43 m wheel on a 0.3 m crown
    kn, kt = sc.contact.stiffnesses(op.normal_load_n)
    assert 0.8e9 < kn < 1.5e9 and 0.6e9 < kt < kn
    # creep_stiffness_n: hertz -> G a b C22 at the operating load: initial slope C / N
    v = sc.friction.evaluate(1e-7, op.normal_load_n, op.speed_m_s)
    assert v.dmu_ds * op.normal_load_n == pytest.approx(sc.friction.creep_stiffness_n, rel=1e-3)


def mutate(path, value):
    data = copy.deepcopy(BASE)
    target = data
    for key in path[:-1]:
        target = target[key]
    if value is KeyError:
        del target[path[-1]]
    else:
        target[path[-1]] = value
    return data


@pytest.mark.parametrize('path,value,field', [
    (('operating_point', 'speed_m_s'), float('nan'), 'operating_point.speed_m_s'),
    (('operating_point', 'speed_m_s'), -3.0, 'operating_point.speed_m_s'),
    (('operating_point', 'normal_load_n'), 0.0, 'operating_point.normal_load_n'),
    (('operating_point', 'creepage'), 'high', 'operating_point.creepage'),
    (('operating_point', 'creepage'), KeyError, 'operating_point.creepage'),
    (('operating_point', 'lateral_ofset_m'), 0.01, 'operating_point.lateral_ofset_m'),
    (('contact', 'contact_angle_rad'), 3.0, 'contact.contact_angle_rad'),
    (('contact', 'normal_stiffness'), 'soft', 'contact.normal_stiffness'),
    (('contact', 'normal_stiffness'), -1e9, 'contact.normal_stiffness'),
    (('contact', 'rail_transverse_radius_m'), 0.0, 'contact.rail_transverse_radius_m'),
    (('friction', 'mu_static'), -0.1, 'friction.mu_static'),
    (('friction', 'law'), 'magic', 'friction.law'),
    (('friction', 'mu_statik'), 0.3, 'friction.mu_statik'),
    (('wheel',), {'preset': 'metro_monobloc', 'diameter_m': -1.0}, 'wheel.diameter_m'),
    (('rail',), {'preset': 'uic60_medium', 'support': {'sleeper_mass_kg_m': -5.0}}, 'rail.support.sleeper_mass_kg_m'),
    (('analysis', 'f_max_hz'), 10.0, 'analysis.f_max_hz'),
    (('name',), '', 'name'),
    (('wheeel',), {}, 'wheeel'),
])
def test_each_bad_field_has_its_own_error(path, value, field):
    with pytest.raises(ParameterError) as err:
        scenario_from_dict(mutate(path, value))
    assert err.value.field == field
    assert field in str(err.value) and 'allowed' in str(err.value)


def test_bad_wheel_mode_inside_a_scenario():
    data = mutate(('wheel',), {'name': 'w', 'diameter_m': 0.9, 'modes': [
        {'family': 'axial', 'n': 2, 'frequency_hz': 500.0, 'damping_ratio': 1.5, 'phi_lateral': 0.1}]})
    with pytest.raises(ParameterError, match=r'wheel.modes\[0\].damping_ratio'):
        scenario_from_dict(data)


def test_hertz_creep_stiffness_only_for_laws_with_adhesion():
    data = mutate(('friction',), {'law': 'constant', 'mu': 0.3, 'creep_stiffness_n': 'hertz'})
    with pytest.raises(ParameterError, match='friction.creep_stiffness_n'):
        scenario_from_dict(data)


def test_missing_file_and_bad_yaml(tmp_path):
    with pytest.raises(ParameterError, match='scenario'):
        load_scenario(tmp_path / 'nope.yaml')
    bad = tmp_path / 'bad.yaml'
    bad.write_text('name: [unclosed\n')
    with pytest.raises(ParameterError, match='valid YAML'):
        load_scenario(bad)


def test_with_operating_point_keeps_validation():
    sc = load_scenario('metro_wheel')
    assert sc.with_operating_point(speed_m_s=5.0).operating_point.speed_m_s == 5.0
    with pytest.raises(ParameterError):
        sc.with_operating_point(speed_m_s=math.inf)


def test_wheel_and_rail_files_relative_to_scenario(tmp_path):
    (tmp_path / 'parts').mkdir()
    wheel = yaml.safe_load(open(presets.find('wheels', 'review_single_mode'), encoding='utf-8'))
    (tmp_path / 'parts' / 'my_wheel.yaml').write_text(yaml.safe_dump(wheel))
    data = mutate(('wheel',), 'parts/my_wheel.yaml')
    data['rail'] = 'uic60_soft'
    path = tmp_path / 'sc.yaml'
    path.write_text(yaml.safe_dump(data))
    sc = load_scenario(path)
    assert sc.wheel.name == 'review_single_mode' and sc.rail.name == 'uic60_soft'
    data['wheel'] = 'parts/missing.yaml'
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ParameterError, match='wheel'):
        load_scenario(path)
