"""``lubricator_sim``: a reference lubrication controller for demos and tests.

Topics and services (names remappable):

- subscribes ``/friction_modifier/request`` std_msgs/Bool (reliable,
  transient-local, depth 1): a rising edge (False or unknown -> True)
  requests an application;
- offers ``/friction_modifier/apply`` std_srvs/Trigger: requests an
  application; success is true when one was started or is running, the
  message says which and, on refusal, why (lockout, hourly limit);
- publishes ``/friction_modifier/state`` std_msgs/Bool (reliable,
  transient-local, depth 1): True while the modifier is on the rail,
  i.e. for ``apply_duration_s`` after an accepted request;
- ``/diagnostics`` at 1 Hz.

The state machine is :class:`squeal_ros.runtime.lubrication.Lubricator`.
"""
from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from std_msgs.msg import Bool
from std_srvs.srv import Trigger

from squeal_ros.nodes.base import SquealNode, callback_or_log
from squeal_ros.nodes.diagnostics import OK, Health
from squeal_ros.nodes.params import Param
from squeal_ros.nodes.qos import LATCHED
from squeal_ros.nodes.runner import spin_node
from squeal_ros.runtime.lubrication import Lubricator, LubricatorConfig
from squeal_ros.runtime.monitor import InputMonitor

__all__ = ['PARAMS', 'LubricatorSimNode', 'main']

PARAMS = (
    Param('apply_duration_s', 30.0, 'time the friction modifier stays on the rail after a request', 's',
          0.0, 3600.0, lo_open=True),
    Param('lockout_s', 10.0, 'minimum time from the end of an application to the next', 's', 0.0, 3600.0),
    Param('max_per_hour', 20, 'most applications in any 3600 s', '', 1, 3600),
)


class LubricatorSimNode(SquealNode):
    """The reference controller node."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('lubricator_sim', PARAMS, **kwargs)
        self.last_error = ''
        self.lubricator = Lubricator(self._config(self.params))
        self.request_in = InputMonitor('request', timeout_s=3600.0)
        self._state_pub = self.create_publisher(Bool, '/friction_modifier/state', LATCHED)
        self.create_subscription(Bool, '/friction_modifier/request', callback_or_log(self, self._on_request), LATCHED)
        self.create_service(Trigger, '/friction_modifier/apply', self._on_apply)
        self._state: bool | None = None
        self._last_outcome = 'none'
        self.create_timer(0.05, self._tick)
        self.start_diagnostics()
        self._publish_state()

    @staticmethod
    def _config(values: Mapping[str, Any]) -> LubricatorConfig:
        return LubricatorConfig(values['apply_duration_s'], values['lockout_s'], values['max_per_hour'])

    def check_params(self, values: Mapping[str, Any]) -> None:
        self._config(values)

    def apply_params(self, values: Mapping[str, Any], old: Mapping[str, Any]) -> None:
        # The running application keeps its end time; the new timing applies from the next one.
        self.lubricator.config = self._config(values)

    def _on_request(self, msg: Bool) -> None:
        now = self.now_s()
        self.request_in.accept(now, bool(msg.data))
        outcome = self.lubricator.request(now, bool(msg.data))
        if outcome is not None:
            self._log_outcome('request topic', outcome.accepted, outcome.reason)
        self._publish_state()

    def _on_apply(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        now = self.now_s()
        outcome = self.lubricator.apply(now)
        self._log_outcome('apply service', outcome.accepted, outcome.reason)
        self._publish_state()
        # A call during a running application is answered by it: the modifier is on the rail.
        response.success = outcome.accepted or self.lubricator.active(now)
        response.message = outcome.reason
        return response

    def _log_outcome(self, source: str, accepted: bool, reason: str) -> None:
        self._last_outcome = f'{source}: {reason}'
        # rclpy refuses two severities from one call site: one call per severity.
        if accepted:
            self.get_logger().info(f'{source}: applied ({reason})')
        else:
            self.get_logger().warning(f'{source}: refused ({reason})')

    def _tick(self) -> None:
        self._publish_state()

    def _publish_state(self) -> None:
        state = self.lubricator.active(self.now_s())
        if state != self._state:
            self._state = state
            self._state_pub.publish(Bool(data=state))

    def health(self) -> Health:
        now = self.now_s()
        lub = self.lubricator
        h = Health(OK, 'applying' if lub.active(now) else 'idle')
        h.values.update(self.request_in.summary(now))
        h.values.update({
            'friction modifier on': str(lub.active(now)).lower(),
            'remaining [s]': f'{lub.remaining_s(now):.2f}',
            'applications': str(lub.applications),
            'refusals': str(lub.refusals),
            'last outcome': self._last_outcome,
            'last error': self.last_error or 'none',
        })
        return h


def main(args: Sequence[str] | None = None) -> int:
    """``squeal-lubricator-sim [--ros-args ...]``."""
    return spin_node(LubricatorSimNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
