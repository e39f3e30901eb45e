"""Checks and physical limits shared by the model, the detection library, the runtime and the nodes.

Every bad value raises :class:`ParameterError`, whose message names the field,
the value and the allowed range, so that a user editing a YAML file sees at
once what to fix. Every physical limit that more than one part of the
package checks is defined here once. Imports nothing of the package, and no ROS.
"""
from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

#: Highest plausible train speed, m/s (540 km/h, above every train in service); above it the input is a fault.
MAX_SPEED_M_S = 150.0
#: Sample-rate range of the microphone input, Hz (telephone-band recorders to 96 kHz sound level meters).
SAMPLE_RATE_RANGE_HZ = (8000.0, 96000.0)


class ParameterError(ValueError):
    """A parameter is missing, unknown, of the wrong type or out of range.

    Attributes:
        field: dotted path of the parameter, e.g. ``wheel.modes[3].damping_ratio``.
        value: the offending value (``None`` when missing).
        allowed: human-readable allowed range or set.
    """

    def __init__(self, field: str, value: Any, allowed: str, detail: str = '') -> None:
        self.field = field
        self.value = value
        self.allowed = allowed
        msg = f'{field} = {value!r} is invalid: allowed {allowed}'
        if detail:
            msg += f' ({detail})'
        super().__init__(msg)


def _interval(lo: float | None, hi: float | None, lo_open: bool, hi_open: bool) -> str:
    left = '(' if lo_open else '['
    right = ')' if hi_open else ']'
    lo_s = '-inf' if lo is None else f'{lo:g}'
    hi_s = 'inf' if hi is None else f'{hi:g}'
    return f'{left}{lo_s}, {hi_s}{right}'


def _allowed(lo: float | None, hi: float | None, lo_open: bool, hi_open: bool, unit: str) -> str:
    return _interval(lo, hi, lo_open, hi_open) + (f' {unit}' if unit else '')


def check_real(
    field: str,
    value: Any,
    lo: float | None = None,
    hi: float | None = None,
    *,
    lo_open: bool = False,
    hi_open: bool = False,
    allow_inf: bool = False,
    unit: str = '',
) -> float:
    """Return ``value`` as a float after checking type, finiteness and range.

    Args:
        field: dotted name used in the error message.
        value: the candidate value (bool is refused, ints are accepted).
        lo, hi: bounds, ``None`` for unbounded.
        lo_open, hi_open: whether the bounds are excluded.
        allow_inf: accept +-inf (e.g. curve radius of tangent track).
        unit: unit appended to the allowed range in the message.
    """
    # The allowed range is formatted only for an error: the hot paths validate on every call.
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(field, value, 'a real number in ' + _allowed(lo, hi, lo_open, hi_open, unit))
    v = float(value)
    if math.isnan(v) or (math.isinf(v) and not allow_inf):
        raise ParameterError(field, value, 'a finite real number in ' + _allowed(lo, hi, lo_open, hi_open, unit))
    if lo is not None and (v < lo or (lo_open and v == lo)):
        raise ParameterError(field, value, _allowed(lo, hi, lo_open, hi_open, unit))
    if hi is not None and (v > hi or (hi_open and v == hi)):
        raise ParameterError(field, value, _allowed(lo, hi, lo_open, hi_open, unit))
    return v


def check_int(field: str, value: Any, lo: int | None = None, hi: int | None = None) -> int:
    """Return ``value`` as an int after checking type and range."""
    if isinstance(value, bool) or not isinstance(value, int):
        if isinstance(value, float) and value.is_integer():
            value = int(value)
        else:
            raise ParameterError(field, value, f'an integer in {_interval(lo, hi, False, False)}')
    if (lo is not None and value < lo) or (hi is not None and value > hi):
        raise ParameterError(field, value, f'an integer in {_interval(lo, hi, False, False)}')
    return int(value)


def check_choice(field: str, value: Any, choices: Iterable[str]) -> str:
    """Return ``value`` if it is one of ``choices``."""
    options = tuple(choices)
    if not isinstance(value, str) or value not in options:
        raise ParameterError(field, value, 'one of ' + ', '.join(options))
    return value


def check_keys(
    field: str,
    data: Any,
    required: Iterable[str],
    optional: Iterable[str] = (),
) -> Mapping[str, Any]:
    """Check that ``data`` is a mapping with exactly the known keys.

    Unknown keys are refused (no silent defaults for typos) and missing
    required keys are reported one at a time with their field path.
    """
    req = tuple(required)
    opt = tuple(optional)
    if not isinstance(data, Mapping):
        raise ParameterError(field or '<root>', type(data).__name__, 'a mapping with keys ' + ', '.join(req + opt))
    known = set(req) | set(opt)
    for key in data:
        if key not in known:
            raise ParameterError(
                f'{field}.{key}' if field else str(key), data[key],
                'no such key; known keys: ' + ', '.join(sorted(known)))
    for key in req:
        if key not in data:
            raise ParameterError(f'{field}.{key}' if field else key, None, 'a value (required key is missing)')
    return data


def join(field: str, key: str | int) -> str:
    """Dotted/indexed field path: join('wheel', 'modes') -> 'wheel.modes'."""
    if isinstance(key, int):
        return f'{field}[{key}]'
    return f'{field}.{key}' if field else key


def check_real_array(
    field: str,
    value: Any,
    lo: float | None = None,
    hi: float | None = None,
    *,
    lo_open: bool = False,
    hi_open: bool = False,
    allow_inf: bool = False,
    unit: str = '',
) -> NDArray[np.float64]:
    """Array version of :func:`~squeal_ros.validation.check_real`.

    Returns ``value`` as a float array (any shape, 0-d for a scalar). The first
    offending element is reported with its index, e.g. ``speed_m_s[3]``.
    """
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        return np.asarray(check_real(field, value, lo, hi, lo_open=lo_open, hi_open=hi_open,
                                     allow_inf=allow_inf, unit=unit))
    if np.asarray(value).dtype == bool:
        check_real(field, bool(np.asarray(value).flat[0]))  # bool is refused with a clear message
    bad = np.isnan(arr)
    if not allow_inf:
        bad |= np.isinf(arr)
    if lo is not None:
        bad |= (arr <= lo) if lo_open else (arr < lo)
    if hi is not None:
        bad |= (arr >= hi) if hi_open else (arr > hi)
    if np.any(bad):
        idx = int(np.flatnonzero(bad)[0])
        name = field if arr.ndim == 0 else f'{field}[{idx}]'
        check_real(name, float(arr.flat[idx]), lo, hi, lo_open=lo_open, hi_open=hi_open,
                   allow_inf=allow_inf, unit=unit)
    return arr


def build_rooted(cls: type, kwargs: Mapping[str, Any], root: str, fld: str) -> Any:
    """``cls(**kwargs)`` with the field paths of its errors re-rooted from ``root`` to ``fld``.

    The dataclasses report e.g. ``vehicle.axle_load_n``; inside a scenario the
    same error reads ``scenario.vehicle.axle_load_n``.
    """
    try:
        return cls(**kwargs)
    except ParameterError as exc:
        if fld == root or not exc.field.startswith(root):
            raise
        raise ParameterError(fld + exc.field[len(root):], exc.value, exc.allowed) from None


def check_speed(value: Any, field: str = 'speed_m_s') -> float:
    """Train speed in m/s, finite and in [0, :data:`MAX_SPEED_M_S`]; :class:`ParameterError` otherwise."""
    return check_real(field, value, 0.0, MAX_SPEED_M_S, unit='m/s')


def check_sample_rate(value: Any, field: str = 'sample_rate_hz') -> float:
    """A microphone sample rate in Hz within :data:`SAMPLE_RATE_RANGE_HZ`; :class:`ParameterError` otherwise."""
    return check_real(field, value, *SAMPLE_RATE_RANGE_HZ, unit='Hz')


def check_radius(value: Any, field: str = 'radius_m') -> float:
    """Curve radius in m, > 0, ``inf`` for tangent track; :class:`ParameterError` otherwise."""
    return check_real(field, value, 0.0, None, lo_open=True, allow_inf=True, unit='m')


# --- declared ranges of dataclass fields ----------------------------------------------------------
#: Key of a :class:`FieldSpec` in a dataclass field's metadata.
SPEC = 'squeal_ros.spec'


@dataclasses.dataclass(frozen=True)
class FieldSpec:
    """What a parameter is and which values it takes: the one declaration its check and its docs read.

    Attributes:
        description: what it does (one line, no unit).
        unit: SI unit ('' for a ratio or a count).
        lo, hi: bounds of a number (None: unbounded).
        lo_open, hi_open: the bound is excluded.
        allow_inf: +-inf is accepted (e.g. a radius of tangent track).
        choices: allowed strings.
    """

    description: str
    unit: str = ''
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    allow_inf: bool = False
    choices: tuple[str, ...] = ()

    def check(self, field: str, value: Any, kind: type) -> Any:
        """``value`` checked (and converted) as a ``kind`` (bool, int, float or str); :class:`ParameterError`."""
        if kind is bool:
            if not isinstance(value, bool):
                raise ParameterError(field, value, 'true or false')
            return value
        if kind is float:
            return check_real(field, value, self.lo, self.hi, lo_open=self.lo_open, hi_open=self.hi_open,
                              allow_inf=self.allow_inf, unit=self.unit)
        if kind is int:
            return check_int(field, value, None if self.lo is None else int(self.lo),
                             None if self.hi is None else int(self.hi))
        if not isinstance(value, str):
            raise ParameterError(field, value, 'a string')
        return check_choice(field, value, self.choices) if self.choices else value


def spec(default: Any, description: str, unit: str = '', lo: float | None = None, hi: float | None = None, *,
         lo_open: bool = False, hi_open: bool = False, allow_inf: bool = False,
         choices: Iterable[str] = ()) -> Any:
    """A dataclass field with its default and its :class:`FieldSpec` (checked by :func:`check_fields`)."""
    meta = FieldSpec(description, unit, lo, hi, lo_open, hi_open, allow_inf, tuple(choices))
    return dataclasses.field(default=default, metadata={SPEC: meta})


def field_spec(cls: type, name: str) -> tuple[Any, FieldSpec]:
    """(default, spec) of field ``name`` of dataclass ``cls``; :class:`ParameterError` when it has none."""
    for f in dataclasses.fields(cls):
        if f.name == name and SPEC in f.metadata:
            return f.default, f.metadata[SPEC]
    raise ParameterError(f'{cls.__name__}.{name}', None, 'a field declared with spec()')


def check_fields(obj: Any, prefix: str) -> None:
    """Check every field of dataclass ``obj`` declared with :func:`spec`; errors name ``prefix.field``."""
    for f in dataclasses.fields(obj):
        meta = f.metadata.get(SPEC)
        if meta is not None:
            meta.check(f'{prefix}.{f.name}', getattr(obj, f.name), type(f.default))
