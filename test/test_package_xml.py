"""package.xml declares a rosdep key for every third-party module squeal_ros imports.

The imports are collected with ``ast`` from every module of the package (function-level imports
included), the standard library left out (``sys.stdlib_module_names``). A ROS package's Python
module has the package's name (``rclpy``, ``std_msgs``, ...); Python libraries map to the keys below:
those of ros/rosdistro ``rosdep/python.yaml`` and, for the three it lacks, the project's own rosdep
source ``resource/rosdep.yaml``.
"""
from __future__ import annotations

import ast
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: Top-level Python module -> rosdep key.
PYTHON_KEYS = {
    'numpy': 'python3-numpy',
    'scipy': 'python3-scipy',
    'yaml': 'python3-yaml',
    'matplotlib': 'python3-matplotlib',
    'soundfile': 'python3-soundfile',
    'lz4': 'python3-lz4',
    'ruamel': 'python3-ruamel.yaml',
    # rosbags is on PyPI only: the rosdistro key is the pip one (there is no python3-rosbags).
    'rosbags': 'python3-rosbags-pip',
    # backports.zstd (Python < 3.14) has no rosdep key; it is a requirement of rosbags, which pip
    # installs with it.
    'backports': 'python3-rosbags-pip',
}
#: ROS 2 packages whose Python module is imported under the package's name.
ROS_PACKAGES = {'rclpy', 'rcl_interfaces', 'lifecycle_msgs', 'std_msgs', 'std_srvs', 'sensor_msgs',
                'geometry_msgs', 'diagnostic_msgs', 'rosgraph_msgs', 'builtin_interfaces'}
#: Standard library of newer Pythons, imported behind a version check.
NEWER_STDLIB = {'compression'}


def imported_modules(package: Path) -> dict[str, set[str]]:
    """Third-party top-level module -> files of ``package`` importing it."""
    out: dict[str, set[str]] = {}
    for path in sorted(package.rglob('*.py')):
        tree = ast.parse(path.read_text(), str(path))
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            else:
                continue
            for name in names:
                top = name.split('.')[0]
                if top in sys.stdlib_module_names or top in NEWER_STDLIB or top in ('squeal_ros', '__future__'):
                    continue
                out.setdefault(top, set()).add(str(path.relative_to(package.parent)))
    return out


def declared_keys(xml_text: str) -> set[str]:
    root = ET.fromstring(xml_text)
    tags = ('depend', 'exec_depend', 'build_export_depend')
    return {el.text.strip() for tag in tags for el in root.iter(tag) if el.text}


def missing_keys(modules: dict[str, set[str]], keys: set[str]) -> list[str]:
    """One line per imported module without a declared key (or without any known key)."""
    problems = []
    for module, files in sorted(modules.items()):
        key = module if module in ROS_PACKAGES else PYTHON_KEYS.get(module)
        where = ', '.join(sorted(files)[:3])
        if key is None:
            problems.append(f'{module} (imported in {where}): no rosdep key known; add it here and to package.xml')
        elif key not in keys:
            problems.append(f'{module} (imported in {where}): package.xml lacks <exec_depend>{key}</exec_depend>')
    return problems


def test_every_imported_module_has_a_declared_key():
    modules = imported_modules(ROOT / 'squeal_ros')
    # The collector sees what the package really uses (a check of the check).
    assert {'numpy', 'scipy', 'rclpy', 'rosbags', 'yaml', 'rcl_interfaces', 'lz4'} <= set(modules)
    keys = declared_keys((ROOT / 'package.xml').read_text())
    assert missing_keys(modules, keys) == []


def test_declared_keys_are_known_and_correct():
    keys = declared_keys((ROOT / 'package.xml').read_text())
    assert 'python3-rosbags' not in keys
    unknown = {k for k in keys if k not in ROS_PACKAGES and k not in PYTHON_KEYS.values()}
    assert unknown == set()
    for key in ('rcl_interfaces', 'lifecycle_msgs', 'std_srvs', 'sensor_msgs', 'diagnostic_msgs',
                'python3-numpy', 'python3-scipy', 'python3-yaml', 'python3-matplotlib', 'python3-soundfile',
                'python3-rosbags-pip'):
        assert key in keys, key


@pytest.mark.parametrize('drop', ['rcl_interfaces', 'python3-rosbags-pip', 'python3-lz4'])
def test_a_missing_key_is_caught(drop):
    text = (ROOT / 'package.xml').read_text().replace(f'<exec_depend>{drop}</exec_depend>', '')
    problems = missing_keys(imported_modules(ROOT / 'squeal_ros'), declared_keys(text))
    assert problems and all(drop in p for p in problems)


#: Keys checked to exist in ros/rosdistro's rosdep/python.yaml (resource/rosdep.yaml says when).
ROSDISTRO_PYTHON_KEYS = {'python3-numpy', 'python3-scipy', 'python3-yaml', 'python3-matplotlib', 'python3-pytest'}


def _requirement_names() -> set[str]:
    names = set()
    for line in (ROOT / 'requirements.txt').read_text().splitlines():
        line = line.split('#')[0].strip()
        if line and not line.startswith('-'):
            names.add(line.split('==')[0].split('[')[0].strip().lower())
    return names


def test_the_keys_rosdistro_lacks_are_defined_in_the_project_rosdep_source():
    import yaml
    source = yaml.safe_load((ROOT / 'resource' / 'rosdep.yaml').read_text())
    keys = declared_keys((ROOT / 'package.xml').read_text())
    keys |= {el.text.strip() for el in ET.fromstring((ROOT / 'package.xml').read_text()).iter('test_depend')
             if el.text}
    own = {k for k in keys if k not in ROS_PACKAGES and k not in ROSDISTRO_PYTHON_KEYS}
    assert own == {'python3-lz4', 'python3-soundfile', 'python3-rosbags-pip'}
    assert set(source) == own   # nothing defined that package.xml does not use
    pins = _requirement_names()
    for key in own:
        rules = source[key]
        for os_name in ('debian', 'ubuntu'):
            rule = rules[os_name]
            if isinstance(rule, dict):   # pip: the distributions requirements.txt pins
                assert set(rule) == {'pip'} and rule['pip']['packages'], (key, os_name)
                assert {p.lower() for p in rule['pip']['packages']} <= pins, (key, rule)
            else:   # the distribution's own package: the key's name (python3-<module>)
                assert rule == [key], (key, os_name, rule)
    # a key named -pip is installed by pip everywhere
    assert all(isinstance(r, dict) and 'pip' in r for r in source['python3-rosbags-pip'].values())
