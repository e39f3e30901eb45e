"""Common base of the squeal nodes: parameters, clock, diagnostics."""
from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

from rclpy.node import Node

from squeal_ros.nodes.diagnostics import Diagnostics, Health
from squeal_ros.nodes.params import Param, declare, on_set_callback
from squeal_ros.runtime.monitor import InputMonitor
from squeal_ros.validation import ParameterError

__all__ = ['HARDWARE_ID', 'SquealNode']

#: Parameter every node has.
HARDWARE_ID = Param('hardware_id', '', 'hardware_id of the diagnostic status (empty: the host name)')


class SquealNode(Node):
    """A node with declared, validated parameters and a 1 Hz diagnostic status.

    Subclasses give their parameter specs, implement :meth:`health` and
    :meth:`apply_params` (called with the complete checked value dict at
    start-up and on every accepted change), and optionally :meth:`check_params`.

    Args:
        name: default node name (remappable with ``-r __node:=NAME``).
        specs: the parameters (``hardware_id`` is added).
    """

    def __init__(self, name: str, specs: Sequence[Param], **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        self.param_specs = tuple(specs) + (HARDWARE_ID,)
        self.params: dict[str, Any] = declare(self, self.param_specs, self.check_params)
        self.add_on_set_parameters_callback(
            on_set_callback(self.param_specs, lambda: self.params, self._apply, self.check_params))

    def start_diagnostics(self, callback_group=None) -> None:
        """Start publishing :meth:`health` on /diagnostics at 1 Hz."""
        self.diagnostics = Diagnostics(self, self.params['hardware_id'], self.health, callback_group=callback_group)

    def _apply(self, values: dict[str, Any]) -> None:
        old = self.params
        self.params = values
        try:
            self.apply_params(values, old)
        except Exception:
            self.params = old
            raise

    def take(self, monitor: InputMonitor, check: Callable[[Any], Any], value: Any) -> None:
        """Accept ``check(value)`` into ``monitor``, or reject it with the ParameterError's reason."""
        now = self.now_s()
        try:
            monitor.accept(now, check(value))
        except ParameterError as exc:
            monitor.reject(now, str(exc))

    def replace_timer(self, timer: Any, rate_hz: float, callback: Callable[[], None]) -> Any:
        """Destroy ``timer`` and return a new one at ``rate_hz`` calling ``callback``."""
        timer.cancel()
        self.destroy_timer(timer)
        return self.create_timer(1.0 / rate_hz, callback)

    def now_s(self) -> float:
        """Node clock (ROS time, sim time when use_sim_time), s."""
        return self.get_clock().now().nanoseconds * 1e-9

    # --- to override -----------------------------------------------------------------
    def check_params(self, values: Mapping[str, Any]) -> None:
        """Cross-parameter checks; raise ParameterError."""

    def apply_params(self, values: Mapping[str, Any], old: Mapping[str, Any]) -> None:
        """Take the new values into use (start-up: called by the subclass itself)."""

    def health(self) -> Health:
        """Current status for /diagnostics."""
        return Health()


def callback_or_log(node: Node, fn: Callable[..., None]) -> Callable[..., None]:
    """Wrap a subscription callback so that an unexpected exception is logged, never fatal."""
    def wrapped(*args: Any) -> None:
        try:
            fn(*args)
        except Exception as exc:  # a bad message must never end the node
            node.get_logger().error(f'{fn.__name__}: {type(exc).__name__}: {exc}')
            node.last_error = f'{type(exc).__name__}: {exc}'  # type: ignore[attr-defined]
    return wrapped
