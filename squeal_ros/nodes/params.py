"""Declared, described and validated node parameters.

Each node lists its parameters as :class:`Param` specs. :func:`declare`
declares them with a ``ParameterDescriptor`` (description with the unit, a
``FloatingPointRange``/``IntegerRange`` or the allowed strings) and checks
the values that came from the command line or a ``--params-file``;
:func:`on_set_callback` builds the ``add_on_set_parameters_callback``
callback that refuses a bad new value with the reason (field, value,
allowed range) of :class:`~squeal_ros.validation.ParameterError`.

Parameters that configure a library dataclass are generated from its
fields (:meth:`Param.from_field`): the name, default, range, unit and
description are declared once, with :func:`squeal_ros.validation.spec`, and
the dataclass's own check and the ROS descriptor both read that declaration.

A ``double`` stays a ``double``: an integer given for it (a YAML ``10``,
``-p release_s:=10`` or ``ros2 param set ... 10``) is converted to 10.0
before rclpy checks the type (:func:`promote_overrides` at start-up, the
pre-set callback of :func:`pre_set_callback` afterwards), so the parameter
is never retyped to an integer.

:func:`unknown_overrides` lists the start-up overrides (``-p`` and
``--params-file`` sections that apply to the node) that name no declared
parameter, each with the nearest declared name, for a WARN at start.
"""
from __future__ import annotations

import difflib
import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter

from squeal_ros.validation import FieldSpec, ParameterError, field_spec

__all__ = ['Param', 'check_value', 'declare', 'format_params', 'on_set_callback', 'pre_set_callback',
           'promote_overrides', 'unknown_overrides']


@dataclass(frozen=True)
class Param:
    """One parameter.

    Attributes:
        name: parameter name.
        default: default value; its type fixes the parameter type (float, int, str, bool).
        description: what it does.
        unit: unit shown in the description ('' for none).
        lo, hi: range for numbers (None: unbounded).
        lo_open, hi_open: exclude ``lo`` / ``hi``.
        allow_inf: accept +inf (floats).
        choices: allowed strings ('' tuple: any string).
        read_only: can only be set at start-up.
    """

    name: str
    default: Any
    description: str
    unit: str = ''
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    allow_inf: bool = False
    choices: tuple[str, ...] = ()
    read_only: bool = False
    hi_open: bool = False

    @classmethod
    def from_field(cls, config: type, field: str, name: str | None = None) -> Param:
        """The parameter of field ``field`` of dataclass ``config`` (declared with ``spec()``), as ``name``."""
        default, fs = field_spec(config, field)
        return cls(name or field, default, fs.description, fs.unit, fs.lo, fs.hi, fs.lo_open, fs.allow_inf,
                   fs.choices, hi_open=fs.hi_open)

    @property
    def spec(self) -> FieldSpec:
        return FieldSpec(self.description, self.unit, self.lo, self.hi, self.lo_open, self.hi_open,
                         self.allow_inf, self.choices)

    @property
    def type_name(self) -> str:
        """ROS parameter type: bool, double, integer or string."""
        return {bool: 'bool', float: 'double', int: 'integer'}.get(type(self.default), 'string')

    def range_text(self) -> str:
        """Allowed values for humans, e.g. ``(0, 3600] s``, ``one of matched, any_tonal``, ``true|false``."""
        if isinstance(self.default, bool):
            return 'true|false'
        if isinstance(self.default, (int, float)):
            return _range_text(self)
        return 'one of ' + ', '.join(self.choices) if self.choices else 'any string'

    def descriptor(self) -> ParameterDescriptor:
        """The ROS descriptor: description with unit and range."""
        text = self.description + (f' [{self.unit}]' if self.unit else '')
        d = ParameterDescriptor(name=self.name, description=text, read_only=self.read_only)
        if isinstance(self.default, bool):
            return d
        if isinstance(self.default, float):
            lo = -math.inf if self.lo is None else float(self.lo)
            hi = math.inf if self.hi is None or self.allow_inf else float(self.hi)
            if self.lo is not None or self.hi is not None:
                d.floating_point_range = [FloatingPointRange(from_value=lo, to_value=hi, step=0.0)]
                d.additional_constraints = _range_text(self)
        elif isinstance(self.default, int):
            d.additional_constraints = _range_text(self)
            if self.lo is not None or self.hi is not None:
                d.integer_range = [IntegerRange(from_value=int(self.lo if self.lo is not None else -2**62),
                                                to_value=int(self.hi if self.hi is not None else 2**62), step=1)]
        elif self.choices:
            d.additional_constraints = 'one of ' + ', '.join(self.choices)
        return d


def _range_text(p: Param) -> str:
    left = '(' if p.lo_open else '['
    right = ')' if p.hi_open else ']'
    lo = '-inf' if p.lo is None else f'{p.lo:g}'
    hi = 'inf' if p.hi is None or p.allow_inf else f'{p.hi:g}'
    return f'{left}{lo}, {hi}{right}' + (f' {p.unit}' if p.unit else '')


def check_value(p: Param, value: Any) -> Any:
    """``value`` converted to the parameter's type, or :class:`ParameterError` naming the range."""
    return p.spec.check(p.name, value, type(p.default))


def promote_overrides(node: Node, specs: Iterable[Param]) -> None:
    """Turn integer start-up overrides of ``double`` parameters into doubles (10 -> 10.0) before declaring.

    Without this, rclpy refuses ``-p release_s:=10`` for a double parameter, or (with dynamic typing)
    retypes the parameter to an integer.
    """
    # rclpy keeps the start-up overrides of the node in this dict until declare_parameter reads them.
    overrides = getattr(node, '_parameter_overrides', {})
    for p in specs:
        o = overrides.get(p.name)
        if isinstance(p.default, float) and o is not None and o.type_ == Parameter.Type.INTEGER:
            overrides[p.name] = Parameter(p.name, Parameter.Type.DOUBLE, float(o.value))


def pre_set_callback(specs: Iterable[Param]) -> Callable[[list[Parameter]], list[Parameter]]:
    """A pre-set-parameters callback that converts an integer given for a ``double`` parameter."""
    doubles = {p.name for p in specs if isinstance(p.default, float)}

    def callback(params: list[Parameter]) -> list[Parameter]:
        return [Parameter(q.name, Parameter.Type.DOUBLE, float(q.value))
                if q.name in doubles and q.type_ == Parameter.Type.INTEGER else q for q in params]

    return callback


def unknown_overrides(overrides: Iterable[str], declared: Sequence[str]) -> list[str]:
    """One line per override that names no declared parameter, with the nearest declared name."""
    known = set(declared)
    lines = []
    for key in sorted(set(overrides) - known):
        near = difflib.get_close_matches(key, list(declared), n=1, cutoff=0.6)
        hint = f"did you mean '{near[0]}'?" if near else 'no declared parameter is close (see --help)'
        lines.append(f"unknown parameter '{key}' ignored: {hint}")
    return lines


def format_params(specs: Iterable[Param]) -> list[str]:
    """Lines for ``--help``: name, type, default, range with unit, description."""
    out = []
    for p in specs:
        default = repr(p.default) if isinstance(p.default, str) else str(p.default).lower() \
            if isinstance(p.default, bool) else repr(p.default) if isinstance(p.default, float) else str(p.default)
        out.append(f'  {p.name} ({p.type_name}, default {default}, {p.range_text()})')
        out.append(f'      {p.description}')
    return out


def declare(node: Node, specs: Iterable[Param],
            check_all: Callable[[Mapping[str, Any]], None] | None = None) -> dict[str, Any]:
    """Declare ``specs`` on ``node`` and return the checked values by name.

    Raises:
        ParameterError: a start-up value (command line or params file) is bad.
    """
    specs = tuple(specs)
    promote_overrides(node, specs)
    overrides = getattr(node, '_parameter_overrides', {})
    values = {}
    for p in specs:
        if p.name in overrides:
            # Our check first, so that a bad start-up value is reported in the package's one form
            # (name, value, allowed range with unit) rather than in rclpy's descriptor wording.
            check_value(p, overrides[p.name].value)
        value = node.declare_parameter(p.name, p.default, p.descriptor()).value
        values[p.name] = check_value(p, value)
    if check_all is not None:
        check_all(values)
    return values


def on_set_callback(specs: Iterable[Param], current: Callable[[], Mapping[str, Any]],
                    apply: Callable[[dict[str, Any]], None],
                    check_all: Callable[[Mapping[str, Any]], None] | None = None,
                    ) -> Callable[[list[Parameter]], SetParametersResult]:
    """A set-parameters callback: check every new value, then the whole set, then ``apply`` it.

    Args:
        specs: the node's parameters.
        current: returns the values now in force.
        apply: receives the new complete value dict once every check passed.
        check_all: cross-parameter check on the complete dict (raises ParameterError).
    """
    by_name = {p.name: p for p in specs}

    def callback(params: list[Parameter]) -> SetParametersResult:
        new = dict(current())
        try:
            for param in params:
                spec = by_name.get(param.name)
                if spec is None:
                    continue  # e.g. use_sim_time, handled by rclpy
                new[param.name] = check_value(spec, param.value)
            if check_all is not None:
                check_all(new)
            apply(new)
        except ParameterError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    return callback
