"""ROS adapter of the bag library: rclpy messages, QoS and type definitions.

- :func:`message_class`: the rclpy Python class of ``pkg/msg/Type``, found
  with importlib (no rosidl_runtime_py needed).
- :func:`to_cdr` / :func:`from_cdr`: rclpy message <-> CDR bytes, the bytes
  a bag stores and a raw subscription receives.
- :func:`to_rclpy_qos` / :func:`from_rclpy_qos`: bag QoS <-> rclpy QoS.
- :func:`installed_definition`: the rosbag2 message definition and RIHS01
  hash of an installed type the Jazzy typestore lacks, from its ``.msg``
  file under ``share/<pkg>/msg``.

This module imports rclpy; the rest of ``squeal_ros.bags`` does not.
"""
from __future__ import annotations

import importlib
import os
import sys
from pathlib import Path
from typing import Any

from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.typesys import get_types_from_msg
from rosbags.typesys.base import Nodetype
from rosbags.typesys.store import Typestore

from squeal_ros.bags.qos import INFINITE, TopicQos
from squeal_ros.bags.reader import jazzy_typestore
from squeal_ros.validation import ParameterError

_INFINITE_NS = 2**63 - 1


def message_class(msgtype: str) -> type:
    """The Python class of ``pkg/msg/Type`` (also ``pkg/srv/...``, ``pkg/action/...``).

    Raises:
        ParameterError: the name is not of the form ``pkg/kind/Type``.
        LookupError: no Python type of that name is installed (message says
            which module was looked for).
    """
    parts = msgtype.split('/')
    if len(parts) != 3 or not all(parts):
        raise ParameterError('msgtype', msgtype, "a ROS 2 type name 'package/msg/Type'")
    pkg, kind, name = parts
    try:
        cls = getattr(importlib.import_module(f'{pkg}.{kind}'), name)
    except (ImportError, AttributeError):
        raise LookupError(f'no Python type {msgtype} installed (module {pkg}.{kind} has no {name}); '
                          f'install or source the package that provides it') from None
    return cls


def to_cdr(message: object) -> bytes:
    """Serialise an rclpy message to CDR bytes (with the encapsulation header)."""
    return serialize_message(message)


def from_cdr(data: bytes, msgtype: str) -> object:
    """Deserialise CDR bytes into an instance of the rclpy class of ``msgtype``."""
    return deserialize_message(data, message_class(msgtype))


def to_rclpy_qos(qos: TopicQos) -> QoSProfile:
    """rclpy profile of a :class:`~squeal_ros.bags.qos.TopicQos` (keep-last history)."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=qos.depth,
        reliability=ReliabilityPolicy.RELIABLE if qos.reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if qos.transient_local else DurabilityPolicy.VOLATILE)


def _qos_time(d: Duration) -> QosTime:
    ns = d.nanoseconds
    if ns >= _INFINITE_NS or ns <= 0:
        # rmw reports unset durations as infinite; rosbag2 stores both as infinite.
        return INFINITE
    return QosTime(*divmod(ns, 1_000_000_000))


def from_rclpy_qos(profile: QoSProfile) -> Qos:
    """rosbags ``Qos`` record (as stored in a bag) of an rclpy profile."""
    def enum(cls: Any, value: int, fallback: Any) -> Any:
        try:
            return cls(int(value))
        except ValueError:
            return fallback

    return Qos(
        enum(QosHistory, profile.history, QosHistory.UNKNOWN),
        int(profile.depth),
        enum(QosReliability, profile.reliability, QosReliability.UNKNOWN),
        enum(QosDurability, profile.durability, QosDurability.UNKNOWN),
        _qos_time(profile.deadline),
        _qos_time(profile.lifespan),
        enum(QosLiveliness, profile.liveliness, QosLiveliness.UNKNOWN),
        _qos_time(profile.liveliness_lease_duration),
        bool(profile.avoid_ros_namespace_conventions),
    )


def _share_dirs() -> list[Path]:
    prefixes = [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    prefixes.append(sys.prefix)
    return [Path(p) / 'share' for p in dict.fromkeys(prefixes)]


def _msg_file(msgtype: str) -> Path | None:
    pkg, kind, name = msgtype.split('/')
    for share in _share_dirs():
        path = share / pkg / kind / f'{name}.msg'
        if path.is_file():
            return path
    return None


def _referenced(fielddef: tuple) -> list[str]:
    """Type names referenced by the fields of one rosbags field definition."""
    out = []
    for _name, (node, detail) in fielddef[1]:
        if node in (Nodetype.ARRAY, Nodetype.SEQUENCE):
            node, detail = detail[0]
        if node == Nodetype.NAME:
            out.append(detail)
    return out


def installed_definition(msgtype: str, typestore: Typestore | None = None) -> tuple[str, str] | None:
    """Message definition and RIHS01 hash of an installed type, for a bag.

    Types of the typestore are answered from it; others are parsed from their
    ``.msg`` files (searched in ``share/`` of AMENT_PREFIX_PATH and of the
    Python prefix), with the types they use, and registered in ``typestore``.

    Returns:
        (definition in rosbag2's concatenated ``.msg`` format, ``RIHS01_...``),
        or None when a definition cannot be found.
    """
    ts = typestore if typestore is not None else jazzy_typestore()
    pending, types = [msgtype], {}
    while pending:
        name = pending.pop()
        if name in ts.fielddefs or name in types:
            continue
        path = _msg_file(name)
        if path is None:
            return None
        try:
            parsed = get_types_from_msg(path.read_text(), name)
        except Exception:  # noqa: BLE001 - unparsable file: no definition
            return None
        types.update(parsed)
        for fields in parsed.values():
            pending.extend(_referenced(fields))
    try:
        if types:
            ts.register(types)
        text, _ = ts.generate_msgdef(msgtype, ros_version=2)
        return text, ts.hash_rihs01(msgtype)
    except Exception:  # noqa: BLE001 - inconsistent definitions: none
        return None
