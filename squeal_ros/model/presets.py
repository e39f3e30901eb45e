"""Location of the parameter presets shipped in ``config/``.

Presets (``config/rails/uic60_medium.yaml``, ``config/wheels/...``) live in
the source tree next to the package and are installed by ``setup.py`` to
``<prefix>/share/squeal_ros/config``. This module finds that directory
without importing any ROS package, so that the model library works from a
source checkout, an editable or plain pip install, and a colcon workspace.

Example::

    from squeal_ros.model import presets
    path = presets.find('rails', 'uic60_medium')  # .../config/rails/uic60_medium.yaml
"""
from __future__ import annotations

import os
import sys
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import yaml

from squeal_ros.validation import ParameterError, join

PACKAGE = 'squeal_ros'
PRESET_SUFFIX = '.yaml'


def _candidates() -> list[Path]:
    """Config directories to try, most specific first."""
    here = Path(__file__).resolve()
    found = []
    # Source tree (and editable install): <repo>/squeal_ros/model/presets.py.
    repo = here.parents[2]
    if (repo / 'package.xml').is_file():
        found.append(repo / 'config')
    # colcon/ament install: <prefix>/lib/pythonX.Y/site-packages/squeal_ros/model/.
    if len(here.parents) > 5:
        found.append(here.parents[5] / 'share' / PACKAGE / 'config')
    # Sourced ROS workspaces list their prefixes here; no ament_index import needed.
    for prefix in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        if prefix:
            found.append(Path(prefix) / 'share' / PACKAGE / 'config')
    # pip install into a venv or system prefix (setup.py data_files).
    found.append(Path(sys.prefix) / 'share' / PACKAGE / 'config')
    return found


def config_dir() -> Path:
    """Return the ``config`` directory holding the presets.

    Raises:
        FileNotFoundError: when neither the source tree nor an installed
            ``share/squeal_ros/config`` exists (broken installation).
    """
    tried = _candidates()
    for path in tried:
        if path.is_dir():
            return path
    raise FileNotFoundError('squeal_ros config directory not found; tried ' + ', '.join(map(str, tried)))


def available(kind: str) -> list[str]:
    """Names (file stems) of the presets of one kind, e.g. ``available('rails')``."""
    folder = config_dir() / kind
    return sorted(p.stem for p in folder.glob('*' + PRESET_SUFFIX)) if folder.is_dir() else []


def find(kind: str, name: str, field: str = 'preset') -> Path:
    """Path of preset ``name`` of ``kind`` (``'rails'``, ``'wheels'``, ``'scenarios'``).

    Args:
        kind: sub-directory of ``config``.
        name: preset name without the ``.yaml`` suffix.
        field: dotted field path reported in the error, e.g. ``rail.preset``.

    Raises:
        ParameterError: when ``name`` is not a plain name or no such preset exists;
            the message lists the available presets.
    """
    choices = available(kind)
    allowed = 'one of ' + ', '.join(choices) if choices else f'a preset in config/{kind} (none installed)'
    if not isinstance(name, str) or not name or Path(name).name != name or name.startswith('.'):
        raise ParameterError(field, name, allowed)
    path = config_dir() / kind / (name + PRESET_SUFFIX)
    if not path.is_file():
        raise ParameterError(field, name, allowed)
    return path


def merge_preset(data: Any, kind: str, fld: str) -> Any:
    """Resolve ``{preset: NAME, ...overrides}`` against ``config/<kind>/NAME.yaml``.

    Other mappings are returned unchanged. Used by the wheel, vehicle and
    receiver loaders (the rail loader also allows chains of presets).
    """
    if not (isinstance(data, Mapping) and 'preset' in data):
        return data
    name = data['preset']
    with open(find(kind, name, join(fld, 'preset')), encoding='utf-8') as fh:
        merged = dict(yaml.safe_load(fh))
    merged.update({k: v for k, v in data.items() if k != 'preset'})
    merged.pop('preset', None)
    return merged


def load_source(source: str | Path | Mapping[str, Any], from_dict: Callable[[Any], Any]) -> Any:
    """Apply ``from_dict`` to a mapping, a YAML file path or a preset name.

    A string without suffix that is not an existing path is a preset name,
    passed on as ``{'preset': name}``.
    """
    if isinstance(source, Mapping):
        return from_dict(source)
    path = Path(source)
    if not path.exists() and path.suffix == '':
        return from_dict({'preset': str(source)})
    with open(path, encoding='utf-8') as fh:
        return from_dict(yaml.safe_load(fh))
