"""Parameter specs, descriptors, the set-parameters callback and the shipped params files."""
import math
from pathlib import Path

import pytest
import yaml
from rclpy.parameter import Parameter

from squeal_ros.detection.decision import DecisionConfig
from squeal_ros.detection.matching import MatchingConfig
from squeal_ros.nodes import curvature_estimator_node, detector_node, lubricator_sim_node, predictor_node
from squeal_ros.nodes.params import Param, check_value, on_set_callback, pre_set_callback, unknown_overrides
from squeal_ros.nodes.runner import StartError, params_files, section_matches, wants_help
from squeal_ros.runtime.curvature import CurvatureConfig
from squeal_ros.runtime.lubrication import LubricatorConfig
from squeal_ros.validation import ParameterError

CONFIG = Path(__file__).resolve().parents[2] / 'config' / 'nodes'
CLASSES = {'predictor': predictor_node.PredictorNode, 'detector': detector_node.DetectorNode,
           'lubricator_sim': lubricator_sim_node.LubricatorSimNode,
           'curvature_estimator': curvature_estimator_node.CurvatureEstimatorNode}
SPECS = {name: cls.all_params() for name, cls in CLASSES.items()}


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
    specs = {p.name: p for p in SPECS[node]}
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


# The node parameters that configure a library dataclass are generated from its fields: each default
# and range exists once. Checked here against the dataclass itself: the default is the dataclass
# default, and a value just inside / just outside the generated range is accepted / refused by both the
# node's check and the dataclass's own __post_init__.
GENERATED = [(detector_node.DetectorNode, DecisionConfig, ('policy', 'min_duration_s', 'release_s', 'use_recurrence',
                                                             'recurrence_m', 'min_interval_s', 'max_per_hour',
                                                             'stale_after_s', 'min_match_confidence',
                                                             'train_gap_s')),
             (detector_node.DetectorNode, MatchingConfig, ('mounting', 'relative_uncertainty', 'receiver_distance_m',
                                                           'audible_range_m', 'speed_tolerance_rel', 'glide_distance_factor')),
             (curvature_estimator_node.CurvatureEstimatorNode, CurvatureConfig,
              ('time_constant_s', 'min_speed_m_s', 'max_radius_m', 'hysteresis', 'max_yaw_rate_rad_s')),
             (lubricator_sim_node.LubricatorSimNode, LubricatorConfig, ('apply_duration_s', 'lockout_s',
                                                                         'max_per_hour'))]


def _edges(p: Param):
    """(inside, outside) values at the bounds of a numeric parameter."""
    cases = []
    for bound, open_, step in ((p.lo, p.lo_open, -1.0), (p.hi, p.hi_open, 1.0)):
        if bound is None:
            continue
        if isinstance(p.default, int):
            cases.append((int(bound), int(bound + step)))   # integer ranges are closed
        else:
            eps = 1e-9 * max(1.0, abs(bound))
            inside = bound - step * eps if open_ else bound
            outside = bound if open_ else bound + step * eps
            cases.append((inside, outside))
    return cases


@pytest.mark.parametrize('node_cls,config,names', GENERATED, ids=lambda x: getattr(x, '__name__', ''))
def test_generated_params_follow_the_dataclass(node_cls, config, names):
    specs = {p.name: p for p in node_cls.all_params()}
    base = config()
    for name in names:
        p = specs[name]
        assert p.default == getattr(base, name) and type(p.default) is type(getattr(base, name)), name
        assert p.description and p.descriptor().description.startswith(p.description)
        if isinstance(p.default, bool):
            continue
        if isinstance(p.default, str):
            assert p.choices and all(config(**{name: c}) for c in p.choices)
            with pytest.raises(ParameterError):
                config(**{name: 'nonsense'})
            with pytest.raises(ParameterError):
                check_value(p, 'nonsense')
            continue
        for inside, outside in _edges(p):
            check_value(p, inside)
            config(**({name: inside, 'recurrence_n': 1} if name == 'recurrence_m' else {name: inside}))
            with pytest.raises(ParameterError) as node_err:
                check_value(p, outside)
            with pytest.raises(ParameterError) as lib_err:
                config(**{name: outside})
            # One range, one message: the library names its prefix, the node the bare parameter.
            assert lib_err.value.allowed == node_err.value.allowed, name


def test_units_in_the_descriptor():
    d = {p.name: p for p in detector_node.DetectorNode.all_params()}['min_duration_s'].descriptor()
    assert d.description.endswith('[s]') and d.additional_constraints == '[0, 3600] s'
    assert d.floating_point_range[0].to_value == 3600.0 and not d.dynamic_typing


def test_integer_for_a_double_is_converted_not_retyped():
    cb = pre_set_callback(detector_node.DetectorNode.all_params())
    out = cb([Parameter('release_s', Parameter.Type.INTEGER, 10), Parameter('queue_blocks', Parameter.Type.INTEGER, 8)])
    assert out[0].type_ == Parameter.Type.DOUBLE and out[0].value == 10.0
    assert out[1].type_ == Parameter.Type.INTEGER and out[1].value == 8


def test_unknown_overrides_name_the_nearest_declared_parameter():
    declared = [p.name for p in detector_node.DetectorNode.all_params()] + ['use_sim_time']
    lines = unknown_overrides(['min_duratoin_s', 'release_s', 'zzz'], declared)
    assert lines == ["unknown parameter 'min_duratoin_s' ignored: did you mean 'min_duration_s'?",
                     "unknown parameter 'zzz' ignored: no declared parameter is close (see --help)"]


@pytest.mark.parametrize('key,fqn,applies', [
    ('detector', '/detector', True), ('/detector', '/detector', True), ('detector', '/site1/detector', False),
    ('detector', '/mic2_detector', False), ('/**', '/site1/mic2_detector', True),
    ('/**/detector', '/site1/detector', True), ('/**/detector', '/detector', True),
    ('/site1/*', '/site1/mic1_detector', True), ('/site1/*', '/site2/mic1_detector', False),
    ('/*/detector', '/a/b/detector', False)])
def test_params_file_section_rule(key, fqn, applies):
    assert section_matches(key, fqn) is applies


def test_params_file_errors_are_one_line(tmp_path):
    good = tmp_path / 'good.yaml'
    good.write_text('/**:\n  ros__parameters:\n    hardware_id: x\n')
    assert params_files(['x', '--ros-args', '--params-file', str(good)]) == {str(good): {'/**': {'hardware_id': 'x'}}}
    cases = {'missing.yaml': (None, 'cannot read it'), 'bad.yaml': ('a: [1,\n', 'not valid YAML'),
             'list.yaml': ('- 1\n', 'not a ros2 params file'),
             'flat.yaml': ('detector:\n  min_duration_s: 1.0\n', "section 'detector' has no 'ros__parameters'"),
             'binary.yaml': (b'\xff\xfe\x00\x01', 'not valid YAML')}
    for name, (text, why) in cases.items():
        path = tmp_path / name
        if isinstance(text, bytes):
            path.write_bytes(text)
        elif text is not None:
            path.write_text(text)
        with pytest.raises(StartError) as err:
            params_files(['--ros-args', '-p', 'a:=1', '--params-file', str(path)])
        assert why in str(err.value) and '\n' not in str(err.value), name


def test_help_flag_only_before_ros_args():
    assert wants_help(['--help']) and wants_help(['-h'])
    assert not wants_help(['--ros-args', '-p', 'x:=1']) and not wants_help(['--ros-args', '--help'])


COMMANDS = {'predictor_node': 'squeal-predictor', 'detector_node': 'squeal-detector',
            'lubricator_sim_node': 'squeal-lubricator-sim', 'curvature_estimator_node': 'squeal-curvature'}


def _run(module, *args, timeout=60):
    import os
    import subprocess
    import sys
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', ROS_DOMAIN_ID='231')
    return subprocess.run([sys.executable, '-m', f'squeal_ros.nodes.{module}', *args], capture_output=True,
                          text=True, timeout=timeout, env=env, cwd=CONFIG.parents[1])


@pytest.mark.parametrize('module', sorted(COMMANDS))
def test_node_help_lists_parameters_topics_and_qos(module):
    res = _run(module, '--help')
    assert res.returncode == 0 and res.stderr == ''
    out = res.stdout
    assert out.startswith(f'usage: {COMMANDS[module]}')
    cls = next(c for c in CLASSES.values() if c.COMMAND == COMMANDS[module])
    for p in cls.all_params():
        assert f'  {p.name} ({p.type_name}, default ' in out
        if p.unit:
            assert f'{p.range_text()})' in out and p.range_text().endswith(p.unit)
    for e in cls.all_endpoints():
        assert f' {e.name}  {e.type_name}' in out
    assert '[best effort, volatile, keep last' in out and 'qos_overrides.' in out
    assert ('change_state' in out) == (module in ('detector_node', 'lubricator_sim_node'))


def test_squeal_run_help_lists_the_node_commands():
    res = _run('run_all', '--help')
    assert res.returncode == 0
    assert '--site FILE' in res.stdout and all(c in res.stdout for c in COMMANDS.values())
    for cls in CLASSES.values():   # every node's parameters and topics, as in its own --help
        assert all(f'  {p.name} ({p.type_name}, default ' in res.stdout for p in cls.all_params())
        assert all(f' {e.name}  {e.type_name}' in res.stdout for e in cls.all_endpoints())


@pytest.mark.parametrize('content', [None, 'detector: [1,\n', 'just text\n'])
def test_node_bad_params_file_exits_2_with_one_line(tmp_path, content):
    path = tmp_path / 'p.yaml'
    if content is not None:
        path.write_text(content)
    res = _run('detector_node', '--ros-args', '--params-file', str(path))
    assert res.returncode == 2 and res.stdout == ''
    assert res.stderr.count('\n') == 1 and res.stderr.startswith(f'error: --params-file {path}')
    assert 'Traceback' not in res.stderr


def test_squeal_run_bad_site_exits_2(tmp_path):
    path = tmp_path / 'site.yaml'
    path.write_text('nodes:\n  mic1:\n    kind: detektor\n')
    res = _run('run_all', '--site', str(path))
    assert res.returncode == 2 and 'site.nodes.mic1.kind' in res.stderr and 'Traceback' not in res.stderr


@pytest.mark.parametrize('arg,message', [
    ('min_duration_s:=-1', 'min_duration_s = -1.0 is invalid: allowed [0, 3600] s'),
    ('release_s:=abc', "release_s = 'abc' is invalid: allowed a real number in [0, 3600] s"),
    ('recurrence_n:=7', 'decision.recurrence_n = 7 is invalid: allowed an integer in [1, 5]')])
def test_bad_start_up_value_exits_2_naming_the_range(arg, message):
    res = _run('detector_node', '--ros-args', '-p', arg)
    assert res.returncode == 2 and res.stderr == f'error: {message}\n', res.stderr
