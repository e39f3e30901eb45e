"""A small diagnostic_updater: one DiagnosticStatus per node on /diagnostics at 1 Hz.

rclpy has no diagnostic_updater here, so each node gives a function that
returns its current :class:`Health` (level, message, key/values); the
:class:`Diagnostics` helper stamps it with the node's name and hardware id
and publishes a ``diagnostic_msgs/DiagnosticArray`` on a timer. Levels are
those of ``DiagnosticStatus``: OK 0, WARN 1, ERROR 2, STALE 3.
"""
from __future__ import annotations

import socket
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node

from squeal_ros.nodes.qos import EVENTS, overriding

__all__ = ['ERROR', 'LEVEL_NAMES', 'OK', 'STALE', 'WARN', 'Diagnostics', 'Health', 'worst']

OK, WARN, ERROR, STALE = 0, 1, 2, 3
#: Names of the levels, for messages and tests.
LEVEL_NAMES = {OK: 'OK', WARN: 'WARN', ERROR: 'ERROR', STALE: 'STALE'}


@dataclass
class Health:
    """What a node reports: level, a one-line message, key/values."""

    level: int = OK
    message: str = 'ok'
    values: dict[str, str] = field(default_factory=dict)

    def raise_to(self, level: int, message: str) -> None:
        """Raise the level to ``level`` (never lower it) and add ``message``."""
        if self.level == OK:
            self.message = message
        else:
            self.message = f'{self.message}; {message}'
        self.level = max(self.level, level)


def worst(levels: list[int]) -> int:
    """The most severe level (STALE counts above ERROR, as in diagnostic_aggregator)."""
    return max(levels, default=OK)


class Diagnostics:
    """Publishes the node's :class:`Health` on ``/diagnostics`` every ``period_s``.

    Args:
        node: the node.
        hardware_id: hardware id of the status ('' -> the host name).
        health: returns the current health.
        period_s: publication period, s (1 s: the diagnostic_updater default).
    """

    def __init__(self, node: Node, hardware_id: str, health: Callable[[], Health], period_s: float = 1.0,
                 callback_group=None) -> None:
        self._node = node
        self.hardware_id = hardware_id or socket.gethostname()
        self._health = health
        self._pub = node.create_publisher(DiagnosticArray, '/diagnostics', EVENTS, qos_overriding_options=overriding())
        self._timer = node.create_timer(period_s, self.publish, callback_group=callback_group)

    def status(self) -> DiagnosticStatus:
        """The current status message."""
        try:
            h = self._health()
        except Exception as exc:  # a diagnostics bug must not kill the node; report it instead
            h = Health(ERROR, f'diagnostics failed: {type(exc).__name__}: {exc}')
        return DiagnosticStatus(level=bytes([h.level]), name=self._node.get_fully_qualified_name(),
                                message=h.message, hardware_id=self.hardware_id,
                                values=[KeyValue(key=k, value=str(v)) for k, v in h.values.items()])

    def publish(self) -> None:
        """Publish one DiagnosticArray with this node's status."""
        msg = DiagnosticArray()
        msg.header.stamp = self._node.get_clock().now().to_msg()
        msg.status = [self.status()]
        self._pub.publish(msg)


def status_values(status: DiagnosticStatus) -> Mapping[str, str]:
    """The key/values of a received status as a dict (for tests and tools)."""
    return {kv.key: kv.value for kv in status.values}
