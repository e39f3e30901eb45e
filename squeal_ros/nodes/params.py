"""Declared, described and validated node parameters.

Each node lists its parameters as :class:`Param` specs. :func:`declare`
declares them with a ``ParameterDescriptor`` (description with the unit, a
``FloatingPointRange``/``IntegerRange`` or the allowed strings) and checks
the values that came from the command line or a ``--params-file``;
:func:`on_set_callback` builds the ``add_on_set_parameters_callback``
callback that refuses a bad new value with the reason (field, value,
allowed range) of :class:`~squeal_ros.validation.ParameterError`.

Floating-point parameters are declared with ``dynamic_typing`` so that a
YAML ``10`` (an integer) is accepted for a ``double``; the validation
converts it and checks the range itself.
"""
from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from typing import Any

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter

from squeal_ros.validation import ParameterError, check_choice, check_int, check_real

__all__ = ['Param', 'check_value', 'declare', 'on_set_callback']


@dataclass(frozen=True)
class Param:
    """One parameter.

    Attributes:
        name: parameter name.
        default: default value; its type fixes the parameter type (float, int, str, bool).
        description: what it does.
        unit: unit shown in the description ('' for none).
        lo, hi: range for numbers (None: unbounded).
        lo_open: exclude ``lo``.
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

    def descriptor(self) -> ParameterDescriptor:
        """The ROS descriptor: description with unit and range."""
        text = self.description + (f' [{self.unit}]' if self.unit else '')
        d = ParameterDescriptor(name=self.name, description=text, read_only=self.read_only)
        if isinstance(self.default, bool):
            return d
        if isinstance(self.default, float):
            d.dynamic_typing = True
            lo = -math.inf if self.lo is None else float(self.lo)
            hi = math.inf if self.hi is None or self.allow_inf else float(self.hi)
            if self.lo is not None or self.hi is not None:
                d.floating_point_range = [FloatingPointRange(from_value=lo, to_value=hi, step=0.0)]
                d.additional_constraints = _range_text(self)
        elif isinstance(self.default, int):
            if self.lo is not None or self.hi is not None:
                d.integer_range = [IntegerRange(from_value=int(self.lo if self.lo is not None else -2**62),
                                                to_value=int(self.hi if self.hi is not None else 2**62), step=1)]
        elif self.choices:
            d.additional_constraints = 'one of ' + ', '.join(self.choices)
        return d


def _range_text(p: Param) -> str:
    left = '(' if p.lo_open else '['
    lo = '-inf' if p.lo is None else f'{p.lo:g}'
    hi = 'inf' if p.hi is None or p.allow_inf else f'{p.hi:g}'
    return f'{left}{lo}, {hi}]' + (f' {p.unit}' if p.unit else '')


def check_value(p: Param, value: Any) -> Any:
    """``value`` converted to the parameter's type, or :class:`ParameterError` naming the range."""
    if isinstance(p.default, bool):
        if not isinstance(value, bool):
            raise ParameterError(p.name, value, 'true or false')
        return value
    if isinstance(p.default, float):
        hi = None if p.allow_inf and p.hi is None else p.hi
        return check_real(p.name, value, p.lo, hi, lo_open=p.lo_open, allow_inf=p.allow_inf, unit=p.unit)
    if isinstance(p.default, int):
        lo = None if p.lo is None else int(p.lo)
        hi = None if p.hi is None else int(p.hi)
        return check_int(p.name, value, lo, hi)
    if not isinstance(value, str):
        raise ParameterError(p.name, value, 'a string')
    return check_choice(p.name, value, p.choices) if p.choices else value


def declare(node: Node, specs: Iterable[Param],
            check_all: Callable[[Mapping[str, Any]], None] | None = None) -> dict[str, Any]:
    """Declare ``specs`` on ``node`` and return the checked values by name.

    Raises:
        ParameterError: a start-up value (command line or params file) is bad.
    """
    values = {}
    for p in specs:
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
