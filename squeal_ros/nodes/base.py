"""Common base of the squeal nodes: parameters, endpoints, clock, diagnostics, lifecycle.

Each node class states what it is once, as class attributes that both the
running node and its ``--help`` read:

- ``COMMAND``: the console script, ``SUMMARY``: one line;
- ``PARAMS``: its :class:`~squeal_ros.nodes.params.Param` specs
  (``hardware_id`` is added; managed nodes add ``autostart``);
- ``ENDPOINTS``: its topics and services
  (:class:`~squeal_ros.nodes.qos.Endpoint`; ``/diagnostics`` is added).

:meth:`SquealNode.make_publisher` and :meth:`SquealNode.make_subscription`
create an endpoint of that table with its QoS, overridable from parameters
(:func:`~squeal_ros.nodes.qos.overriding`).
"""
from __future__ import annotations

import socket
from collections.abc import Callable, Mapping, Sequence
from typing import Any, ClassVar

from rclpy.lifecycle import LifecycleNodeMixin, LifecycleState, TransitionCallbackReturn
from rclpy.node import Node
from rclpy.qos import QoSProfile

from squeal_ros.nodes.diagnostics import Diagnostics, Health
from squeal_ros.nodes.params import (
    Param,
    declare,
    format_params,
    on_set_callback,
    pre_set_callback,
    unknown_overrides,
)
from squeal_ros.nodes.qos import EVENTS, Endpoint, format_endpoints, overriding
from squeal_ros.runtime.monitor import InputMonitor
from squeal_ros.validation import ParameterError

__all__ = ['AUTOSTART', 'DIAGNOSTICS', 'HARDWARE_ID', 'ManagedSquealNode', 'SquealNode', 'node_help']

#: Parameter every node has.
HARDWARE_ID = Param('hardware_id', '', 'hardware_id of the diagnostic status (empty: the host name)')
#: Parameter of the managed nodes.
AUTOSTART = Param('autostart', True, 'configure and activate at start-up (false: wait unconfigured for a '
                                     'lifecycle manager)', read_only=True)
#: Endpoint every node has.
DIAGNOSTICS = Endpoint('publisher', '/diagnostics', 'diagnostic_msgs/msg/DiagnosticArray', EVENTS,
                       'one DiagnosticStatus of this node at 1 Hz (absolute name: one aggregator for all)')


def _type_name(msg_type: type) -> str:
    module = msg_type.__module__.split('.')
    return f'{module[0]}/{module[1]}/{msg_type.__name__}'


class SquealNode(Node):
    """A node with declared, validated parameters, a table of endpoints and a 1 Hz diagnostic status.

    Subclasses set the class attributes of the module docstring, implement
    :meth:`health` and :meth:`apply_params` (called with the complete checked
    value dict on every accepted change), and optionally :meth:`check_params`.

    Args:
        name: default node name (remappable with ``-r __node:=NAME``).
        specs: the parameters (default: ``PARAMS``; ``hardware_id`` is added).
    """

    COMMAND: ClassVar[str] = ''
    SUMMARY: ClassVar[str] = ''
    NODE_NAME: ClassVar[str] = ''
    PARAMS: ClassVar[tuple[Param, ...]] = ()
    ENDPOINTS: ClassVar[tuple[Endpoint, ...]] = ()

    @classmethod
    def all_params(cls) -> tuple[Param, ...]:
        return tuple(cls.PARAMS) + (HARDWARE_ID,)

    @classmethod
    def all_endpoints(cls) -> tuple[Endpoint, ...]:
        return tuple(cls.ENDPOINTS) + (DIAGNOSTICS,)

    def __init__(self, name: str, specs: Sequence[Param] | None = None, **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        self.param_specs = (tuple(specs) + (HARDWARE_ID,)) if specs is not None else self.all_params()
        self.params: dict[str, Any] = declare(self, self.param_specs, self.check_params)
        self.add_pre_set_parameters_callback(pre_set_callback(self.param_specs))
        self.add_on_set_parameters_callback(
            on_set_callback(self.param_specs, lambda: self.params, self._apply, self.check_params))
        self.diagnostics: Diagnostics | None = None

    # --- endpoints ----------------------------------------------------------------------
    def _endpoint(self, kind: str, name: str, msg_type: type) -> Endpoint:
        for e in self.all_endpoints():
            if e.kind == kind and e.name == name:
                if e.type_name != _type_name(msg_type):
                    raise TypeError(f'{kind} {name}: {_type_name(msg_type)} but the table says {e.type_name}')
                return e
        raise KeyError(f'{kind} {name} is not in {type(self).__name__}.ENDPOINTS')

    def make_publisher(self, msg_type: type, name: str, qos: Any = None, **kwargs: Any) -> Any:
        """A publisher of ``ENDPOINTS`` with its QoS (or ``qos``), overridable from parameters."""
        e = self._endpoint('publisher', name, msg_type)
        profile: QoSProfile = qos or e.qos or EVENTS
        return self.create_publisher(msg_type, name, profile, qos_overriding_options=overriding(), **kwargs)

    def make_subscription(self, msg_type: type, name: str, callback: Callable[..., None], qos: Any = None,
                          **kwargs: Any) -> Any:
        """A subscription of ``ENDPOINTS`` with its QoS (or ``qos``), overridable from parameters."""
        e = self._endpoint('subscription', name, msg_type)
        profile: QoSProfile = qos or e.qos or EVENTS
        return self.create_subscription(msg_type, name, callback, profile, qos_overriding_options=overriding(),
                                        **kwargs)

    # --- start-up ----------------------------------------------------------------------------
    def start_diagnostics(self, callback_group=None) -> None:
        """Start publishing :meth:`health` on /diagnostics at 1 Hz."""
        self.diagnostics = Diagnostics(self, self.params['hardware_id'], self.health, callback_group=callback_group)

    def override_keys(self) -> set[str]:
        """Names of the start-up overrides that apply to this node (``-p``, params-file sections, site file)."""
        # rclpy keeps them in this dict (declared or not); there is no public accessor.
        return set(getattr(self, '_parameter_overrides', {}))

    def override_warnings(self) -> list[str]:
        """Start-up overrides naming no declared parameter, with the nearest declared name."""
        return unknown_overrides(self.override_keys(), sorted(self._parameters))

    def ready_line(self) -> str:
        """The start-up INFO line."""
        names = sorted({self.resolve_topic_name(e.name) for e in self.all_endpoints()
                        if e.kind in ('publisher', 'subscription')})
        return f'{self.get_fully_qualified_name()} ready ({self.lifecycle_state()}): topics {", ".join(names)}'

    def lifecycle_state(self) -> str:
        """'active' for a plain node; the lifecycle state of a managed one."""
        return 'active'

    def _apply(self, values: dict[str, Any]) -> None:
        old = self.params
        self.params = values
        try:
            self.apply_params(values, old)
        except Exception:
            self.params = old
            raise
        if self.diagnostics is not None:
            self.diagnostics.hardware_id = values['hardware_id'] or socket.gethostname()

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


class ManagedSquealNode(LifecycleNodeMixin, SquealNode):
    """A :class:`SquealNode` that is also a managed (lifecycle) node.

    The lifecycle services (``<node>/change_state``, ``<node>/get_state``, ...)
    are offered; with ``autostart`` true (the default) the node configures and
    activates itself at the end of its construction, so that plain use is
    unchanged. Subclasses implement :meth:`on_lifecycle` (called with
    'unconfigured', 'inactive' or 'active' on every change) and call
    :meth:`start_lifecycle` last in their ``__init__``.
    """

    @classmethod
    def all_params(cls) -> tuple[Param, ...]:
        return tuple(cls.PARAMS) + (AUTOSTART, HARDWARE_ID)

    def __init__(self, name: str, **kwargs: Any) -> None:
        SquealNode.__init__(self, name, None, **kwargs)
        LifecycleNodeMixin.__init__(self, enable_communication_interface=True)
        self._lifecycle = 'unconfigured'

    def start_lifecycle(self) -> None:
        self.on_lifecycle('unconfigured')
        if self.params['autostart']:
            self.trigger_configure()
            self.trigger_activate()

    def lifecycle_state(self) -> str:
        return self._lifecycle

    def _to(self, state: str) -> TransitionCallbackReturn:
        try:
            self.on_lifecycle(state)
        except Exception as exc:  # a failed transition is reported by the state machine, not fatal
            self.get_logger().error(f'transition to {state} failed: {type(exc).__name__}: {exc}')
            return TransitionCallbackReturn.FAILURE
        self._lifecycle = state
        self.get_logger().info(f'lifecycle: {state}')
        return TransitionCallbackReturn.SUCCESS

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        return self._to('inactive')

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        return self._to('active')

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        return self._to('inactive')

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        return self._to('unconfigured')

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        return self._to('finalized')

    def on_lifecycle(self, state: str) -> None:
        """Take the lifecycle state into use (``'unconfigured'``, ``'inactive'``, ``'active'``, ``'finalized'``)."""


def node_help(cls: type[SquealNode]) -> str:
    """The ``--help`` text of a node command: parameters with ranges and units, topics with types and QoS."""
    lines = [f'usage: {cls.COMMAND} [-h|--help] [--ros-args ...]', '', f'{cls.COMMAND}: {cls.SUMMARY}', '',
             f"Parameters of node '{cls.NODE_NAME}' (-p NAME:=VALUE or --params-file FILE with a section "
             f"'/**:' or '/<namespace>/{cls.NODE_NAME}:'; a remapped node name needs its own section):"]
    lines += format_params(cls.all_params())
    lines += ['', 'Topics and services (relative names resolve in the node namespace, -r __ns:=/site1; '
                  'remap with -r NAME:=NEW):']
    lines += format_endpoints(cls.all_endpoints())
    first = next(e for e in cls.all_endpoints() if e.kind in ('publisher', 'subscription'))
    lines += ['', 'QoS of every topic can be overridden at start-up, e.g. '
                  f'-p qos_overrides./{first.name.lstrip("/")}.{first.kind}.reliability:=reliable '
                  '(policies history, depth, reliability, durability; the topic name as resolved, '
                  'namespace included).']
    if issubclass(cls, ManagedSquealNode):
        lines += ['', 'Managed (lifecycle) node: unconfigured -> inactive -> active through '
                      f'{cls.NODE_NAME}/change_state; autostart:=false waits unconfigured.']
    return '\n'.join(lines) + '\n'


def callback_or_log(node: Node, fn: Callable[..., None]) -> Callable[..., None]:
    """Wrap a subscription callback so that an unexpected exception is logged, never fatal."""
    def wrapped(*args: Any) -> None:
        try:
            fn(*args)
        except Exception as exc:  # a bad message must never end the node
            node.get_logger().error(f'{fn.__name__}: {type(exc).__name__}: {exc}')
            node.last_error = f'{type(exc).__name__}: {exc}'  # type: ignore[attr-defined]
    return wrapped
