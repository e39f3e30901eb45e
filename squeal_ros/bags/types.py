"""The message types of the squeal_ros topics as a typestore, without rosbags' ROS 2 Jazzy store.

Building rosbags' Jazzy typestore loads its module and those of the six distributions before it,
which define some 180 message classes as dataclasses: 0.05 s (0.09 s on a slow core) of a process
that reads or writes a bag. :func:`squeal_typestore` holds only the types squeal_ros reads and
writes (the audio and table multi-arrays, speed, radius, friction-modifier state, IMU, the meta
topic's String), with the field definitions of the Jazzy store, in 4 ms; the message definitions
and type hashes written from them are the Jazzy store's (test/bags/test_types.py compares them).

squeal-analyze reads its input and writes its result bag with it: a bag's other topics are not
decoded there (a definition the bag stores for them is still registered, as in the Jazzy store).
:class:`~squeal_ros.bags.reader.BagReader` and :class:`~squeal_ros.bags.writer.BagWriter` keep the
whole Jazzy store by default. No ROS imports here.
"""
from __future__ import annotations

from typing import Any

from rosbags.interfaces import Nodetype as T
from rosbags.typesys import Stores, get_typestore
from rosbags.typesys.store import Typestore

#: Field definitions of rosbags' ROS 2 Jazzy store (rosbags 0.11) for the types of :func:`squeal_typestore`,
#: nested types first (builtin_interfaces/msg/Time and Duration come with rosbags' empty store).
FIELDDEFS: dict[str, Any] = {
    'std_msgs/msg/MultiArrayDimension': ([], [
        ('label', (T.BASE, ('string', 0))),
        ('size', (T.BASE, ('uint32', 0))),
        ('stride', (T.BASE, ('uint32', 0))),
    ]),
    'std_msgs/msg/MultiArrayLayout': ([], [
        ('dim', (T.SEQUENCE, ((T.NAME, 'std_msgs/msg/MultiArrayDimension'), 0))),
        ('data_offset', (T.BASE, ('uint32', 0))),
    ]),
    'std_msgs/msg/Float32MultiArray': ([], [
        ('layout', (T.NAME, 'std_msgs/msg/MultiArrayLayout')),
        ('data', (T.SEQUENCE, ((T.BASE, ('float32', 0)), 0))),
    ]),
    'std_msgs/msg/Float64MultiArray': ([], [
        ('layout', (T.NAME, 'std_msgs/msg/MultiArrayLayout')),
        ('data', (T.SEQUENCE, ((T.BASE, ('float64', 0)), 0))),
    ]),
    'std_msgs/msg/Float64': ([], [('data', (T.BASE, ('float64', 0)))]),
    'std_msgs/msg/Bool': ([], [('data', (T.BASE, ('bool', 0)))]),
    'std_msgs/msg/String': ([], [('data', (T.BASE, ('string', 0)))]),
    'std_msgs/msg/Header': ([], [
        ('stamp', (T.NAME, 'builtin_interfaces/msg/Time')),
        ('frame_id', (T.BASE, ('string', 0))),
    ]),
    'geometry_msgs/msg/Quaternion': ([], [
        ('x', (T.BASE, ('float64', 0))),
        ('y', (T.BASE, ('float64', 0))),
        ('z', (T.BASE, ('float64', 0))),
        ('w', (T.BASE, ('float64', 0))),
    ]),
    'geometry_msgs/msg/Vector3': ([], [
        ('x', (T.BASE, ('float64', 0))),
        ('y', (T.BASE, ('float64', 0))),
        ('z', (T.BASE, ('float64', 0))),
    ]),
    'sensor_msgs/msg/Imu': ([], [
        ('header', (T.NAME, 'std_msgs/msg/Header')),
        ('orientation', (T.NAME, 'geometry_msgs/msg/Quaternion')),
        ('orientation_covariance', (T.ARRAY, ((T.BASE, ('float64', 0)), 9))),
        ('angular_velocity', (T.NAME, 'geometry_msgs/msg/Vector3')),
        ('angular_velocity_covariance', (T.ARRAY, ((T.BASE, ('float64', 0)), 9))),
        ('linear_acceleration', (T.NAME, 'geometry_msgs/msg/Vector3')),
        ('linear_acceleration_covariance', (T.ARRAY, ((T.BASE, ('float64', 0)), 9))),
    ]),
}


def squeal_typestore() -> Typestore:
    """A new typestore of the types in :data:`FIELDDEFS` (plus builtin_interfaces Time and Duration)."""
    store = get_typestore(Stores.EMPTY)
    store.register(FIELDDEFS)
    return store
