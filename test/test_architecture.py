"""The rooms of the package and what each may import, checked on the import graph of the source.

Every ``import``/``from ... import`` of every module (also those inside functions) is read with
:mod:`ast`; a module of room A that imports room B where the table below does not allow it
fails the test with the file, the line and the rule.
"""
from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / 'squeal_ros'

#: Room of a module: its sub-package, or its own name for the neutral modules at the root.
NEUTRAL = {'validation', 'acoustics', 'wire'}
#: What each room may import of the package (besides itself); 'rclpy' stands for any ROS Python package.
ALLOWED: dict[str, set[str]] = {
    'validation': set(), 'acoustics': set(), 'wire': set(),
    'model': NEUTRAL,
    'detection': NEUTRAL,
    'bags': NEUTRAL,
    # bags/convert.py is the rclpy adapter of the bag library (rclpy messages and QoS for replay and record).
    'bags.ros': NEUTRAL | {'bags', 'rclpy'},
    'runtime': NEUTRAL | {'model', 'detection', 'bags'},
    'nodes': NEUTRAL | {'model', 'detection', 'runtime', 'bags', 'bags.ros', 'rclpy'},
    'cli': NEUTRAL | {'model', 'detection', 'bags', 'bags.ros', 'runtime', 'nodes', 'rclpy'},
}
ROS_MODULES = {'rclpy', 'std_msgs', 'std_srvs', 'sensor_msgs', 'diagnostic_msgs', 'rcl_interfaces', 'lifecycle_msgs',
               'builtin_interfaces', 'rosidl_runtime_py'}


ROS_ADAPTER = 'bags.convert'


def _room(path: Path) -> str:
    rel = path.relative_to(PACKAGE)
    if rel.with_suffix('').parts == tuple(ROS_ADAPTER.split('.')):
        return 'bags.ros'
    return rel.parts[0] if len(rel.parts) > 1 else rel.stem


def _imports(path: Path) -> list[tuple[int, str]]:
    tree = ast.parse(path.read_text(encoding='utf-8'), str(path))
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = list(path.relative_to(PACKAGE.parent).with_suffix('').parts)[:-node.level]
                mod = '.'.join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ''
            found.append((node.lineno, mod))
            if mod == 'squeal_ros':   # from squeal_ros import model
                found += [(node.lineno, f'squeal_ros.{a.name}') for a in node.names]
    return found


def _target_room(module: str) -> str | None:
    top = module.split('.')[0]
    if top in ROS_MODULES:
        return 'rclpy'
    if top != 'squeal_ros':
        return None
    parts = module.split('.')
    if '.'.join(parts[1:3]) == ROS_ADAPTER:
        return 'bags.ros'
    return parts[1] if len(parts) > 1 else None


def violations() -> list[str]:
    bad = []
    for path in sorted(PACKAGE.rglob('*.py')):
        room = _room(path)
        if room == '__init__':
            continue
        allowed = ALLOWED.get(room)
        if allowed is None:
            bad.append(f'{path.relative_to(PACKAGE.parent)}: room {room!r} is not in the table of rooms')
            continue
        for line, module in _imports(path):
            target = _target_room(module)
            if target is None or target == room or (room == 'bags.ros' and target == 'bags'):
                continue
            if target not in allowed:
                bad.append(f'{path.relative_to(PACKAGE.parent)}:{line}: {room} may not import {module}')
    return bad


def test_rooms_import_only_what_they_may():
    assert violations() == []


def test_the_checker_sees_a_violation(tmp_path, monkeypatch):
    # The rule table is enforced: a detection module that imports the model is reported.
    fake = tmp_path / 'squeal_ros'
    (fake / 'detection').mkdir(parents=True)
    (fake / 'detection' / 'bad.py').write_text('from squeal_ros.model.wheel import Wheel\nimport rclpy\n')
    (fake / 'runtime').mkdir()
    (fake / 'runtime' / 'core.py').write_text('def f():\n    from squeal_ros.bags.convert import to_cdr\n')
    (fake / 'validation.py').write_text('import numpy\n')
    monkeypatch.setattr(__import__(__name__), 'PACKAGE', fake)
    found = violations()
    assert len(found) == 3
    assert 'detection may not import squeal_ros.model.wheel' in found[0]
    assert 'detection may not import rclpy' in found[1]
    assert 'runtime may not import squeal_ros.bags.convert' in found[2]
