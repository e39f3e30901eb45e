"""QoS profiles as rosbag2 stores them, and the profile to replay or record with.

rosbag2 keeps, for every topic, the QoS profiles offered by the publishers it
recorded (``offered_qos_profiles``). The player and the recorder both reduce
that list to one profile the same way ``ros2 bag`` does
(rosbag2_transport ``Rosbag2QoS::adapt_offer_to_recorded_offers`` and
``adapt_request_to_offers``): reliable only if every offer was reliable,
transient-local only if every offer was transient-local. No ROS imports here;
``squeal_ros.bags.convert`` turns these into rclpy profiles.
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from rosbags.interfaces import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)

from squeal_ros.validation import check_int

#: rmw's ``RMW_DURATION_INFINITE`` (2**63 - 1 ns) split as rosbag2 writes it.
INFINITE = QosTime(9223372036, 854775807)

#: Depth used when the offers do not tell it (rmw reports depth 0 for remote
#: publishers); 10 is rclcpp's and rclpy's default.
DEFAULT_DEPTH = 10


@dataclass(frozen=True)
class TopicQos:
    """The QoS to publish or subscribe a topic with.

    Attributes:
        reliable: reliable (True) or best effort (False).
        transient_local: transient-local (True, late joiners get the last
            ``depth`` messages) or volatile (False).
        depth: history depth of a keep-last history, messages.
    """

    reliable: bool = True
    transient_local: bool = False
    depth: int = DEFAULT_DEPTH


def make_qos(*, reliable: bool = True, transient_local: bool = False, depth: int = DEFAULT_DEPTH) -> Qos:
    """A rosbags ``Qos`` record of a keep-last publisher.

    Deadline, lifespan and liveliness lease are infinite and liveliness is
    automatic, as for every rclcpp/rclpy publisher that does not set them.

    Args:
        reliable: reliable (True) or best effort (False).
        transient_local: transient-local (True, late joiners get the last
            ``depth`` messages) or volatile (False) durability.
        depth: history depth, messages (0: unknown, as rmw reports remote
            publishers).

    Raises:
        ParameterError: negative depth.
    """
    return Qos(
        QosHistory.KEEP_LAST,
        check_int('depth', depth, 0),
        QosReliability.RELIABLE if reliable else QosReliability.BEST_EFFORT,
        QosDurability.TRANSIENT_LOCAL if transient_local else QosDurability.VOLATILE,
        INFINITE,
        INFINITE,
        QosLiveliness.AUTOMATIC,
        INFINITE,
        False,
    )


def topic_qos(offered: Sequence[Qos], default: TopicQos = TopicQos()) -> TopicQos:
    """Reduce the offered profiles of one topic to the profile to use.

    Args:
        offered: profiles offered by the recorded (or live) publishers.
        default: used when ``offered`` is empty (bags of old rosbag2 versions).

    Returns:
        Reliable if every offer is reliable, transient-local if every offer is
        transient-local; the depth is the largest known keep-last depth, or
        ``default.depth`` when no offer tells it.
    """
    if not offered:
        return default
    reliable = all(q.reliability == QosReliability.RELIABLE for q in offered)
    transient_local = all(q.durability == QosDurability.TRANSIENT_LOCAL for q in offered)
    depths = [q.depth for q in offered if q.history == QosHistory.KEEP_LAST and q.depth > 0]
    return TopicQos(reliable, transient_local, max(depths) if depths else default.depth)
