"""The parameter presets shipped in ``config/``: where they are, and the one loader of every preset kind.

Presets (``config/rails/uic60_medium.yaml``, ``config/wheels/...``) live in
the source tree next to the package and are installed by ``setup.py`` to
``<prefix>/share/squeal_ros/config``. This module finds that directory
without importing any ROS package, so that the model library works from a
source checkout, an editable or plain pip install, and a colcon workspace.

Every YAML file of the package (scenarios, wheels, rails, vehicles,
receivers, synthetic sites) is read by :func:`read_yaml` and every
``preset: NAME`` reference is resolved by :func:`resolve_preset`: presets may
build on other presets (chains up to :data:`MAX_PRESET_DEPTH`), overrides
merge key by key into nested mappings (lists are replaced whole), and every
error is a :class:`~squeal_ros.validation.ParameterError` naming the file or
field, the value and what is allowed. Numbers in exponent form without a
dot or exponent sign (``2.1e11``, ``1e5``) are floats, as YAML 1.2 and every
engineer reads them (PyYAML's YAML 1.1 rules would make them strings).

Example::

    from squeal_ros.model import presets
    path = presets.find('rails', 'uic60_medium')  # .../config/rails/uic60_medium.yaml
"""
from __future__ import annotations

import os
import re
import sys
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import yaml

from squeal_ros.validation import ParameterError, join

PACKAGE = 'squeal_ros'
PRESET_SUFFIX = '.yaml'
#: Longest chain of presets building on presets.
MAX_PRESET_DEPTH = 8


class _Loader(yaml.SafeLoader):
    """SafeLoader that also reads ``2.1e11`` and ``1e5`` as floats (YAML 1.2 core schema)."""


_Loader.add_implicit_resolver(
    'tag:yaml.org,2002:float',
    re.compile(r'^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$'),
    list('-+0123456789.'))


def read_yaml(path: str | os.PathLike[str], field: str) -> Any:
    """The parsed content of a YAML file; :class:`ParameterError` naming ``field`` and the file otherwise."""
    try:
        with open(path, encoding='utf-8') as fh:
            return yaml.load(fh, Loader=_Loader)  # noqa: S506 (a SafeLoader subclass)
    except UnicodeDecodeError:
        raise ParameterError(field, str(path), 'a YAML text file (this one is binary or not UTF-8)') from None
    except OSError as exc:
        raise ParameterError(field, str(path), 'a readable YAML file', exc.strerror or str(exc)) from None
    except yaml.YAMLError as exc:
        raise ParameterError(field, str(path), 'a valid YAML file', str(exc).replace('\n', ' ')) from None


def deep_merge(base: Mapping[str, Any], over: Mapping[str, Any]) -> dict[str, Any]:
    """``base`` overridden by ``over``; nested mappings merge key by key, anything else is replaced."""
    out = dict(base)
    for key, value in over.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), Mapping):
            out[key] = deep_merge(out[key], value)
        else:
            out[key] = value
    return out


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


def resolve_preset(data: Any, kind: str, fld: str, name_key: str | None = None, _depth: int = 0) -> Any:
    """Resolve ``{preset: NAME, ...overrides}`` against ``config/<kind>/NAME.yaml``.

    The preset may itself name a preset (a chain); the overrides merge into it
    with :func:`deep_merge`. Other values are returned unchanged.

    Args:
        data: the mapping (or any value) as written by the user.
        kind: sub-directory of ``config``.
        fld: dotted field path of ``data`` for the error messages.
        name_key: key that defaults to the preset's name (e.g. a rail's ``name``), or None.
    """
    if not (isinstance(data, Mapping) and 'preset' in data):
        return data
    if _depth >= MAX_PRESET_DEPTH:
        raise ParameterError(join(fld, 'preset'), data['preset'], f'a chain of at most {MAX_PRESET_DEPTH} presets')
    name = data['preset']
    base = read_yaml(find(kind, name, join(fld, 'preset')), join(fld, 'preset'))
    if not isinstance(base, Mapping):
        raise ParameterError(join(fld, 'preset'), name, f'a preset file holding a mapping (config/{kind}/{name}.yaml)')
    base = resolve_preset(base, kind, fld, name_key, _depth + 1)
    if name_key is not None:
        base = {name_key: name, **base}
    return deep_merge(base, {k: v for k, v in data.items() if k != 'preset'})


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
    return from_dict(read_yaml(path, str(source)))
