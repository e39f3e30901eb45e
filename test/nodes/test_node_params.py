"""Parameter specs, descriptors, the set-parameters callback and the shipped params files."""
import math
from pathlib import Path

import pytest
import yaml
from rclpy.parameter import Parameter

from squeal_ros.nodes import curvature_estimator_node, detector_node, lubricator_sim_node, predictor_node
from squeal_ros.nodes.base import HARDWARE_ID
from squeal_ros.nodes.params import Param, check_value, on_set_callback
from squeal_ros.validation import ParameterError

CONFIG = Path(__file__).resolve().parents[2] / 'config' / 'nodes'
SPECS = {'predictor': predictor_node.PARAMS, 'detector': detector_node.PARAMS,
         'lubricator_sim': lubricator_sim_node.PARAMS, 'curvature_estimator': curvature_estimator_node.PARAMS}


def test_descriptor_has_unit_and_range():
    p = Param('min_duration_s', 2.0, 'squeal duration', 's', 0.0, 3600.0)
    d = p.descriptor()
    assert d.description == 'squeal duration [s]'
    assert d.floating_point_range[0].from_value == 0.0 and d.floating_point_range[0].to_value == 3600.0
    i = Param('recurrence_n', 3, 'N', '', 1, 100).descriptor()
    assert (i.integer_range[0].from_value, i.integer_range[0].to_value) == (1, 100)
    r = Param('curve_radius_m', 150.0, 'radius', 'm', 0.0, None, lo_open=True, allow_inf=True).descriptor()
    assert math.isinf(r.floating_point_range[0].to_value)


def test_check_value_converts_and_refuses():
    p = Param('sample_rate_hz', 48000.0, 'rate', 'Hz', 8000.0, 96000.0)
    assert check_value(p, 16000) == 16000.0 and isinstance(check_value(p, 16000), float)
    with pytest.raises(ParameterError) as err:
        check_value(p, 200000.0)
    assert 'sample_rate_hz' in str(err.value) and '96000' in str(err.value)
    m = Param('mounting', 'wayside', 'm', choices=('wayside', 'onboard'))
    with pytest.raises(ParameterError):
        check_value(m, 'roof')
    with pytest.raises(ParameterError):
        check_value(Param('flag', True, 'f'), 1)


def test_on_set_callback_reason_and_apply():
    specs = (Param('a', 1.0, 'a', 'm', 0.0, 10.0), Param('b', 2.0, 'b', 'm', 0.0, 10.0))
    state = {'a': 1.0, 'b': 2.0}
    applied = []

    def cross(v):
        if v['a'] > v['b']:
            raise ParameterError('a', v['a'], f'<= b = {v["b"]}')

    cb = on_set_callback(specs, lambda: state, applied.append, cross)
    ok = cb([Parameter('b', Parameter.Type.DOUBLE, 5.0)])
    assert ok.successful and applied[-1] == {'a': 1.0, 'b': 5.0}
    bad = cb([Parameter('a', Parameter.Type.DOUBLE, 11.0)])
    assert not bad.successful and 'a = 11.0 is invalid' in bad.reason and '[0, 10] m' in bad.reason
    cross_bad = cb([Parameter('a', Parameter.Type.DOUBLE, 3.0)])
    assert not cross_bad.successful and '<= b = 2.0' in cross_bad.reason
    assert len(applied) == 1


@pytest.mark.parametrize('node', sorted(SPECS))
def test_shipped_params_files_match_the_declarations(node):
    data = yaml.safe_load((CONFIG / f'{node}.yaml').read_text())
    values = data[node]['ros__parameters']
    specs = {p.name: p for p in SPECS[node] + (HARDWARE_ID,)}
    assert set(values) == set(specs), 'every declared parameter is in the file and nothing else'
    for name, value in values.items():
        # The files list the defaults, and each passes the node's own check.
        assert check_value(specs[name], value) == specs[name].default, name


def test_site_file_sections_are_known_parameters():
    data = yaml.safe_load((CONFIG / 'wayside_site.yaml').read_text())
    for node, section in data.items():
        specs = {p.name: p for p in SPECS[node]}
        for name, value in section['ros__parameters'].items():
            check_value(specs[name], value)
