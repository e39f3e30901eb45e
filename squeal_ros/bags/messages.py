"""Messages of the squeal_ros topics built from plain Python values.

Each function returns a ``rosbags`` message object of the named ROS 2 type,
ready for :meth:`squeal_ros.bags.writer.BagWriter.write_message` or for
``typestore.serialize_cdr``. Arrays become numpy arrays of the exact element
type of the message field. No ROS imports here.
"""
from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any

import numpy as np
from rosbags.typesys.store import Typestore

from squeal_ros.bags.reader import jazzy_typestore
from squeal_ros.validation import ParameterError, check_choice, check_real

#: diagnostic_msgs/msg/DiagnosticStatus levels.
DIAGNOSTIC_LEVELS = {'OK': 0, 'WARN': 1, 'ERROR': 2, 'STALE': 3}


@lru_cache(maxsize=1)
def _jazzy_classes() -> Typestore:
    # Only used to construct messages (never registered into), so one shared
    # store is safe; building a store costs about 10 ms.
    return jazzy_typestore()


def _store(typestore: Typestore | None) -> Typestore:
    return typestore if typestore is not None else _jazzy_classes()


def stamp(timestamp_ns: int, typestore: Typestore | None = None) -> Any:
    """builtin_interfaces/msg/Time of a time in ns since the Unix epoch."""
    ts = _store(typestore)
    sec, nanosec = divmod(int(timestamp_ns), 1_000_000_000)
    return ts.types['builtin_interfaces/msg/Time'](sec=sec, nanosec=nanosec)


def header(timestamp_ns: int, frame_id: str = '', typestore: Typestore | None = None) -> Any:
    """std_msgs/msg/Header with the stamp of ``timestamp_ns`` (ns since epoch)."""
    ts = _store(typestore)
    return ts.types['std_msgs/msg/Header'](stamp=stamp(timestamp_ns, ts), frame_id=frame_id)


def _multi_array(msgtype: str, dtype: type, values: Sequence[float] | np.ndarray,
                 labels: Sequence[str], typestore: Typestore | None) -> Any:
    ts = _store(typestore)
    data: np.ndarray = np.ascontiguousarray(values, dtype=dtype)
    shape = data.shape if data.ndim else (1,)
    if labels and len(labels) != len(shape):
        raise ParameterError('labels', list(labels), f'one label per array dimension ({len(shape)})')
    dims = []
    for i, size in enumerate(shape):
        stride = math.prod(shape[i:])   # np.prod costs 20 us a call on a tuple: 1000 tables in a result bag
        dims.append(ts.types['std_msgs/msg/MultiArrayDimension'](
            label=labels[i] if labels else '', size=int(size), stride=stride))
    layout = ts.types['std_msgs/msg/MultiArrayLayout'](dim=dims if labels or data.ndim > 1 else [], data_offset=0)
    return ts.types[msgtype](layout=layout, data=data.reshape(-1))


def float32_multi_array(values: Sequence[float] | np.ndarray, labels: Sequence[str] = (),
                        typestore: Typestore | None = None) -> Any:
    """std_msgs/msg/Float32MultiArray of ``values`` (row-major when 2-D or more).

    A layout dimension per axis is stored when ``labels`` are given or the
    array has more than one axis (size and stride as in MultiArrayLayout.msg).
    """
    return _multi_array('std_msgs/msg/Float32MultiArray', np.float32, values, labels, typestore)


def float64_multi_array(values: Sequence[float] | np.ndarray, labels: Sequence[str] = (),
                        typestore: Typestore | None = None) -> Any:
    """std_msgs/msg/Float64MultiArray of ``values``; see :func:`float32_multi_array`."""
    return _multi_array('std_msgs/msg/Float64MultiArray', np.float64, values, labels, typestore)


def float64(value: float, typestore: Typestore | None = None) -> Any:
    """std_msgs/msg/Float64."""
    return _store(typestore).types['std_msgs/msg/Float64'](data=float(value))


def boolean(value: bool, typestore: Typestore | None = None) -> Any:
    """std_msgs/msg/Bool."""
    return _store(typestore).types['std_msgs/msg/Bool'](data=bool(value))


def imu(timestamp_ns: int, frame_id: str, angular_velocity: Sequence[float],
        linear_acceleration: Sequence[float], orientation: Sequence[float] | None = None,
        angular_velocity_covariance: Sequence[float] | None = None,
        linear_acceleration_covariance: Sequence[float] | None = None,
        typestore: Typestore | None = None) -> Any:
    """sensor_msgs/msg/Imu.

    Args:
        timestamp_ns: header stamp, ns since epoch.
        frame_id: sensor frame (REP-103: x forward, y left, z up).
        angular_velocity: (x, y, z), rad/s.
        linear_acceleration: (x, y, z), m/s^2.
        orientation: quaternion (x, y, z, w); None = no orientation
            estimate, stored as orientation_covariance[0] = -1 (Imu.msg).
        angular_velocity_covariance, linear_acceleration_covariance: 9 values,
            row-major; None = unknown (all zero, as Imu.msg asks).
    """
    ts = _store(typestore)
    vec = ts.types['geometry_msgs/msg/Vector3']
    quat = ts.types['geometry_msgs/msg/Quaternion']

    def cov(values: Sequence[float] | None, name: str) -> np.ndarray:
        out = np.zeros(9) if values is None else np.asarray(values, dtype=np.float64)
        if out.shape != (9,):
            raise ParameterError(name, list(np.ravel(out)), '9 values (3x3 row-major)')
        return out

    def xyz(values: Sequence[float], name: str) -> Any:
        if len(values) != 3:
            raise ParameterError(name, list(values), '3 values (x, y, z)')
        return vec(x=check_real(f'{name}[0]', float(values[0])), y=check_real(f'{name}[1]', float(values[1])),
                   z=check_real(f'{name}[2]', float(values[2])))

    if orientation is None:
        q = quat(x=0.0, y=0.0, z=0.0, w=1.0)
        ocov = np.zeros(9)
        ocov[0] = -1.0
    else:
        if len(orientation) != 4:
            raise ParameterError('orientation', list(orientation), '4 values (x, y, z, w)')
        q = quat(x=float(orientation[0]), y=float(orientation[1]), z=float(orientation[2]), w=float(orientation[3]))
        ocov = np.zeros(9)
    return ts.types['sensor_msgs/msg/Imu'](
        header=header(timestamp_ns, frame_id, ts), orientation=q, orientation_covariance=ocov,
        angular_velocity=xyz(angular_velocity, 'angular_velocity'),
        angular_velocity_covariance=cov(angular_velocity_covariance, 'angular_velocity_covariance'),
        linear_acceleration=xyz(linear_acceleration, 'linear_acceleration'),
        linear_acceleration_covariance=cov(linear_acceleration_covariance, 'linear_acceleration_covariance'))


@dataclass(frozen=True)
class Status:
    """One diagnostic_msgs/msg/DiagnosticStatus in plain values.

    Attributes:
        name: component name, e.g. ``squeal_detector: mic0``.
        level: ``'OK'``, ``'WARN'``, ``'ERROR'`` or ``'STALE'``.
        message: human-readable summary.
        hardware_id: hardware identifier.
        values: key/value pairs, stored in order.
    """

    name: str
    level: str = 'OK'
    message: str = ''
    hardware_id: str = ''
    values: Mapping[str, str] = field(default_factory=dict)


def diagnostic_array(timestamp_ns: int, statuses: Sequence[Status],
                     typestore: Typestore | None = None) -> Any:
    """diagnostic_msgs/msg/DiagnosticArray of ``statuses`` stamped ``timestamp_ns``."""
    ts = _store(typestore)
    kv = ts.types['diagnostic_msgs/msg/KeyValue']
    status = ts.types['diagnostic_msgs/msg/DiagnosticStatus']
    items = []
    for i, st in enumerate(statuses):
        level = DIAGNOSTIC_LEVELS[check_choice(f'statuses[{i}].level', st.level, DIAGNOSTIC_LEVELS)]
        items.append(status(level=level, name=st.name, message=st.message, hardware_id=st.hardware_id,
                            values=[kv(key=str(k), value=str(v)) for k, v in st.values.items()]))
    return ts.types['diagnostic_msgs/msg/DiagnosticArray'](header=header(timestamp_ns, '', ts), status=items)
