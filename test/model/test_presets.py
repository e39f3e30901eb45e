"""The one preset loader: YAML reading, chains of presets, deep merge, one error style."""
import pytest

from squeal_ros.model import presets
from squeal_ros.model.curving import load_vehicle
from squeal_ros.model.radiation import load_receiver
from squeal_ros.model.scenario import load_scenario
from squeal_ros.model.wheel import load_wheel
from squeal_ros.validation import ParameterError


def test_exponent_without_dot_or_sign_is_a_float(tmp_path):
    path = tmp_path / 'numbers.yaml'
    path.write_text('a: 2.1e11\nb: 1e5\nc: -3E-2\nd: 12\ne: 2.1e+11\nf: 1.5\ng: 1e5x\n')
    data = presets.read_yaml(path, 'numbers')
    assert data == {'a': 2.1e11, 'b': 1e5, 'c': -0.03, 'd': 12, 'e': 2.1e11, 'f': 1.5, 'g': '1e5x'}
    assert isinstance(data['d'], int) and isinstance(data['b'], float)
    # the plain SafeLoader is untouched (the resolver belongs to the package's loader only)
    import yaml
    assert yaml.safe_load('a: 2.1e11') == {'a': '2.1e11'}


def test_read_errors_name_field_file_and_allowed(tmp_path):
    binary = tmp_path / 'scenario.yaml'
    binary.write_bytes(bytes(range(256)) * 4)
    with pytest.raises(ParameterError) as err:
        presets.read_yaml(binary, 'scenario')
    assert err.value.field == 'scenario' and 'binary' in err.value.allowed
    broken = tmp_path / 'broken.yaml'
    broken.write_text('a: [1, 2\n')
    with pytest.raises(ParameterError) as err:
        presets.read_yaml(broken, 'wheel')
    assert err.value.field == 'wheel' and err.value.value == str(broken) and 'valid YAML' in str(err.value)
    with pytest.raises(ParameterError) as err:
        presets.read_yaml(tmp_path / 'missing.yaml', 'rail')
    assert 'readable' in str(err.value)
    with pytest.raises(ParameterError) as err:
        load_scenario(binary)
    assert err.value.field == 'scenario'
    with pytest.raises(ParameterError) as err:
        load_scenario(tmp_path)
    assert 'folder' in str(err.value)


def test_deep_merge_and_chains_for_every_kind(tmp_path, monkeypatch):
    # A private config tree: a wheel preset that builds on a shipped one, and a vehicle preset chain.
    cfg = tmp_path / 'config'
    for kind in ('wheels', 'vehicles', 'receivers', 'rails', 'scenarios', 'synth'):
        (cfg / kind).mkdir(parents=True)
        for p in (presets.config_dir() / kind).glob('*.yaml'):
            (cfg / kind / p.name).write_text(p.read_text())
    (cfg / 'wheels' / 'damped_two_mode.yaml').write_text('preset: review_two_mode\nname: damped_two_mode\n')
    (cfg / 'vehicles' / 'heavy_metro.yaml').write_text('preset: metro_bogie\naxle_load_n: 120000.0\n')
    (cfg / 'vehicles' / 'heavier_metro.yaml').write_text('preset: heavy_metro\naxle_load_n: 130000.0\n')
    monkeypatch.setattr(presets, 'config_dir', lambda: cfg)
    base = load_wheel('review_two_mode')
    chained = load_wheel('damped_two_mode')
    assert chained.name == 'damped_two_mode' and len(chained.modes) == len(base.modes)
    assert [m.frequency_hz for m in chained.modes] == [m.frequency_hz for m in base.modes]
    metro = load_vehicle('metro_bogie')
    heavier = load_vehicle({'preset': 'heavier_metro'})
    assert heavier.axle_load_n == 130000.0
    assert heavier.bogie_wheelbase_m == metro.bogie_wheelbase_m   # from the end of the chain
    # a receiver override of one key keeps the others
    wayside = load_receiver('wayside')
    moved = load_receiver({'preset': 'wayside', 'distance_m': 10.0})
    assert moved.distance_m == 10.0 and moved.height_m == wayside.height_m
    # a chain that loops is refused with the depth rule
    (cfg / 'vehicles' / 'loop.yaml').write_text('preset: loop\n')
    with pytest.raises(ParameterError) as err:
        load_vehicle('loop')
    assert err.value.field == 'vehicle.preset' and 'chain of at most' in err.value.allowed


def test_deep_merge_merges_mappings_and_replaces_the_rest():
    base = {'a': {'x': 1, 'y': 2}, 'b': [1, 2], 'c': 3}
    assert presets.deep_merge(base, {'a': {'y': 5}, 'b': [9]}) == {'a': {'x': 1, 'y': 5}, 'b': [9], 'c': 3}
    assert base == {'a': {'x': 1, 'y': 2}, 'b': [1, 2], 'c': 3}
