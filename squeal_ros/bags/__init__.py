"""Rosbag2 reading and writing, independent of ROS (built on ``rosbags``).

- :mod:`~squeal_ros.bags.reader`: :class:`BagReader` (sqlite3 and MCAP,
  damaged bags read as far as possible), :func:`read_bag`.
- :mod:`~squeal_ros.bags.writer`: :class:`BagWriter` (MCAP or sqlite3 bags in
  the rosbag2 Jazzy layout).
- :mod:`~squeal_ros.bags.messages`: messages of the squeal_ros topics from
  plain values.
- :mod:`~squeal_ros.bags.types`: a typestore of the squeal_ros topics' types
  only (squeal-analyze's, without rosbags' whole Jazzy store);
  :mod:`~squeal_ros.bags.cdr`: direct decoding of the multi-array messages.
- :mod:`~squeal_ros.bags.qos`: offered QoS profiles and the profile to replay
  or record with.
- :mod:`~squeal_ros.bags.timing`: playback window and bag-to-wall time map.
- :mod:`~squeal_ros.bags.salvage`: record-level recovery of damaged files.

Only :mod:`~squeal_ros.bags.convert` imports rclpy (rclpy messages <-> CDR,
QoS profiles, message definitions of installed types); it is not imported
here, so the rest works without ROS.
"""
from squeal_ros.bags.qos import TopicQos, make_qos, topic_qos
from squeal_ros.bags.reader import BagError, BagMessage, BagReader, TopicInfo, jazzy_typestore, read_bag
from squeal_ros.bags.timing import PlaybackClock, Window, play_window
from squeal_ros.bags.writer import BagWriter

__all__ = [
    'BagError', 'BagMessage', 'BagReader', 'BagWriter', 'PlaybackClock', 'TopicInfo', 'TopicQos',
    'Window', 'jazzy_typestore', 'make_qos', 'play_window', 'read_bag', 'topic_qos',
]
