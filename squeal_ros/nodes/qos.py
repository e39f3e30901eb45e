"""QoS profiles of the squeal topics, the endpoint table of each node, QoS overrides.

Profiles:

- :data:`SENSOR`: every *input* subscription. Best effort, volatile, keep
  last. By the DDS request/offer rules a best-effort volatile subscription
  matches every publisher: reliable or best effort, volatile or
  transient-local. So a driver or controller publishing with the ROS 2
  default QoS (reliable, volatile, depth 10) or with the sensor-data QoS
  (best effort) is received alike. A transient-local subscription would not
  match a volatile publisher (the offered durability must be at least the
  requested one), and a reliable one would not match a best-effort one.
  Best effort costs little on the state-like inputs: the predicted tones are
  republished every ``1 / publish_rate_hz``; the friction-modifier request is
  doubled by the detector's call of the (reliable) ``friction_modifier/apply``
  service; an integrator who wants a reliable subscription sets it with an
  override (below), at the price of no longer matching best-effort publishers.
- :data:`LATCHED`: state-like *outputs* (predicted tones, friction-modifier
  request and state). Reliable, transient-local, depth 1: a late-joining
  subscriber that asks for transient-local receives the current value at
  once; a volatile subscriber also matches and gets the next one.
- :data:`EVENTS`: detections, the radius estimate and diagnostics.
  Reliable, volatile, depth 10 (the ROS 2 default).

Every publisher and subscription is created with :func:`overriding`, i.e.
``QoSOverridingOptions`` for history, depth, reliability and durability:
``--ros-args -p qos_overrides./mic/audio.subscription.reliability:=reliable``
(the topic as resolved, namespace included) sets it at start-up.
"""
from __future__ import annotations

from dataclasses import dataclass

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSPolicyKind, QoSProfile, ReliabilityPolicy
from rclpy.qos_overriding_options import QoSOverridingOptions

__all__ = ['EVENTS', 'LATCHED', 'SENSOR', 'Endpoint', 'describe', 'format_endpoints', 'overriding', 'sensor']


def sensor(depth: int = 10) -> QoSProfile:
    """Best-effort, volatile, keep-last ``depth`` (matches reliable and best-effort publishers)."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.VOLATILE)


SENSOR = sensor(10)
LATCHED = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
EVENTS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.VOLATILE)

#: Policies a user can override per endpoint.
OVERRIDABLE = (QoSPolicyKind.HISTORY, QoSPolicyKind.DEPTH, QoSPolicyKind.RELIABILITY, QoSPolicyKind.DURABILITY)


def overriding() -> QoSOverridingOptions:
    """Options that declare ``qos_overrides.<topic>.<publisher|subscription>.<policy>`` parameters."""
    return QoSOverridingOptions(OVERRIDABLE)


def describe(qos: QoSProfile, depth_param: str = '') -> str:
    """``reliable, transient local, keep last 1`` (``depth_param`` names a parameter that sets the depth)."""
    rel = {ReliabilityPolicy.RELIABLE: 'reliable', ReliabilityPolicy.BEST_EFFORT: 'best effort'}.get(
        qos.reliability, str(qos.reliability))
    dur = {DurabilityPolicy.VOLATILE: 'volatile', DurabilityPolicy.TRANSIENT_LOCAL: 'transient local'}.get(
        qos.durability, str(qos.durability))
    depth = depth_param or str(qos.depth)
    hist = f'keep last {depth}' if qos.history == HistoryPolicy.KEEP_LAST else 'keep all'
    return f'{rel}, {dur}, {hist}'


@dataclass(frozen=True)
class Endpoint:
    """One topic or service of a node, for creating it and for ``--help``.

    Attributes:
        kind: ``'publisher'``, ``'subscription'``, ``'service'`` or ``'client'``.
        name: topic or service name (relative: resolved in the node's namespace).
        type_name: interface, e.g. ``std_msgs/msg/Bool``.
        qos: profile (None for services).
        description: what flows, with units.
        depth_param: parameter that sets the depth ('' for none).
    """

    kind: str
    name: str
    type_name: str
    qos: QoSProfile | None
    description: str
    depth_param: str = ''

    def line(self) -> str:
        qos = '' if self.qos is None else f' [{describe(self.qos, self.depth_param)}]'
        return f'  {self.kind:<12} {self.name}  {self.type_name}{qos}\n      {self.description}'


def format_endpoints(endpoints: tuple[Endpoint, ...]) -> list[str]:
    """Lines for ``--help``."""
    return [e.line() for e in endpoints]
