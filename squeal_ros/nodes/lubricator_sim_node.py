"""``lubricator_sim``: a reference lubrication controller for demos and tests.

Topics and services (relative names: resolved in the node's namespace; remappable; QoS overridable
with ``qos_overrides.<topic>.<publisher|subscription>.<policy>``):

- subscribes ``friction_modifier/request`` std_msgs/Bool (best effort,
  volatile: matches any publisher): a rising edge (False or unknown -> True)
  requests an application;
- offers ``friction_modifier/apply`` std_srvs/Trigger: requests an
  application; success is true when one was started or is running, the
  message says which and, on refusal, why (lockout, hourly limit, inactive);
- publishes ``friction_modifier/state`` std_msgs/Bool (reliable,
  transient-local, depth 1): True while the modifier is on the rail,
  i.e. for ``apply_duration_s`` after an accepted request; published on
  every change and republished every 1 s;
- ``/diagnostics`` at 1 Hz.

Managed node (lifecycle): only an active controller starts applications;
unconfigured or inactive, it refuses requests (the service answers why) and
lets a running application end. It starts active unless ``autostart`` is false.

The state machine is :class:`squeal_ros.runtime.lubrication.Lubricator`.
"""
from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from std_msgs.msg import Bool
from std_srvs.srv import Trigger

from squeal_ros.nodes.base import ManagedSquealNode, callback_or_log
from squeal_ros.nodes.diagnostics import OK, WARN, Health
from squeal_ros.nodes.params import Param
from squeal_ros.nodes.qos import LATCHED, SENSOR, Endpoint
from squeal_ros.nodes.runner import spin_node
from squeal_ros.runtime.lubrication import Lubricator, LubricatorConfig
from squeal_ros.runtime.monitor import InputMonitor
from squeal_ros.wire import FM_APPLY_SERVICE, FM_STATE_TOPIC, REQUEST_TOPIC

__all__ = ['PARAMS', 'LubricatorSimNode', 'main']

PARAMS = (
    Param.from_field(LubricatorConfig, 'apply_duration_s'),
    Param.from_field(LubricatorConfig, 'lockout_s'),
    Param.from_field(LubricatorConfig, 'max_per_hour'),
)

ENDPOINTS = (
    Endpoint('subscription', REQUEST_TOPIC, 'std_msgs/msg/Bool', SENSOR,
             "the detector's request; a rising edge asks for an application"),
    Endpoint('publisher', FM_STATE_TOPIC, 'std_msgs/msg/Bool', LATCHED,
             'true while the modifier is on the rail; on a change and every 1 s'),
    Endpoint('service', FM_APPLY_SERVICE, 'std_srvs/srv/Trigger', None,
             'asks for an application; the answer says whether one runs and why not'),
)


#: Republication period of an unchanged friction-modifier state, s.
_REPUBLISH_S = 1.0


class LubricatorSimNode(ManagedSquealNode):
    """The reference controller node."""

    COMMAND = 'squeal-lubricator-sim'
    SUMMARY = 'reference lubrication controller: friction-modifier request in, state out'
    NODE_NAME = 'lubricator_sim'
    PARAMS = PARAMS
    ENDPOINTS = ENDPOINTS

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('lubricator_sim', **kwargs)
        self.last_error = ''
        self.lubricator = Lubricator(self._config(self.params))
        self.request_in = InputMonitor('request', timeout_s=3600.0)
        self._state_pub = self.make_publisher(Bool, FM_STATE_TOPIC)
        self.make_subscription(Bool, REQUEST_TOPIC, callback_or_log(self, self._on_request))
        self.create_service(Trigger, FM_APPLY_SERVICE, self._on_apply)
        self._state: bool | None = None
        self._state_s = -math.inf
        self._last_outcome = 'none'
        self.create_timer(0.05, self._tick)
        self.start_diagnostics()
        self._publish_state()
        self.start_lifecycle()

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
        if self.lifecycle_state() != 'active':
            if msg.data:
                self._log_outcome('request topic', False, f'inactive (lifecycle {self.lifecycle_state()})')
            return
        outcome = self.lubricator.request(now, bool(msg.data))
        if outcome is not None:
            self._log_outcome('request topic', outcome.accepted, outcome.reason)
        self._publish_state()

    def _on_apply(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        now = self.now_s()
        if self.lifecycle_state() != 'active':
            reason = f'inactive (lifecycle {self.lifecycle_state()}): no application'
            self._log_outcome('apply service', False, reason)
            response.success, response.message = False, reason
            return response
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
        now = self.now_s()
        state = self.lubricator.active(now)
        # At once on a change, and every _REPUBLISH_S: the predictor subscribes volatile (so that it matches
        # any controller), so a predictor started later learns the state from the next republication.
        if state != self._state or now - self._state_s >= _REPUBLISH_S:
            self._state = state
            self._state_s = now
            self._state_pub.publish(Bool(data=state))

    def health(self) -> Health:
        now = self.now_s()
        lub = self.lubricator
        h = Health(OK, 'applying' if lub.active(now) else 'idle')
        if self.lifecycle_state() != 'active':
            h.raise_to(WARN, f'lifecycle {self.lifecycle_state()}: requests refused')
        h.values.update(self.request_in.summary(now))
        h.values.update({
            'friction modifier on': str(lub.active(now)).lower(),
            'remaining [s]': f'{lub.remaining_s(now):.2f}',
            'applications': str(lub.applications),
            'refusals': str(lub.refusals),
            'last outcome': self._last_outcome,
            'lifecycle state': self.lifecycle_state(),
            'last error': self.last_error or 'none',
        })
        return h


def main(args: Sequence[str] | None = None) -> int:
    """``squeal-lubricator-sim [--ros-args ...]``."""
    return spin_node(LubricatorSimNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
