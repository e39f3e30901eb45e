"""Playback time: which part of a bag to play, and when each message is due.

The player maps bag time to wall time linearly, as ``ros2 bag play`` does:
a message recorded ``dt`` after the start of the played window is published
``dt / rate`` after playback started. No ROS imports here.
"""
from __future__ import annotations

from dataclasses import dataclass

from squeal_ros.validation import ParameterError, check_real

NS_PER_S = 1_000_000_000


@dataclass(frozen=True)
class Window:
    """Played part of a bag, [start_ns, stop_ns) in bag time (ns since epoch)."""

    start_ns: int
    stop_ns: int

    @property
    def duration_s(self) -> float:
        """Length of the window, s."""
        return (self.stop_ns - self.start_ns) / NS_PER_S


def play_window(bag_start_ns: int, bag_end_ns: int, start_s: float = 0.0,
                duration_s: float | None = None) -> Window:
    """The window of ``--start S --duration D``.

    Args:
        bag_start_ns, bag_end_ns: first and last message times of the bag, ns.
        start_s: offset of the window from the first message, s of bag time.
        duration_s: length of the window, s of bag time (None: to the end).

    Raises:
        ParameterError: negative offset or duration, or an offset past the
            end of the bag.
    """
    length_s = (bag_end_ns - bag_start_ns) / NS_PER_S
    start_s = check_real('start', start_s, 0.0, unit='s')
    if start_s > length_s:
        raise ParameterError('start', start_s, f'[0, {length_s:g}] s (the bag lasts {length_s:g} s)')
    start = bag_start_ns + round(start_s * NS_PER_S)
    if duration_s is None:
        return Window(start, bag_end_ns + 1)
    duration_s = check_real('duration', duration_s, 0.0, lo_open=True, unit='s')
    return Window(start, min(start + round(duration_s * NS_PER_S), bag_end_ns + 1))


@dataclass(frozen=True)
class PlaybackClock:
    """Linear map between bag time and wall (monotonic) time.

    Attributes:
        bag_origin_ns: bag time played at ``wall_origin_ns``, ns.
        wall_origin_ns: monotonic time at which playback of the origin starts, ns.
        rate: playback speed factor (2 plays twice as fast).
    """

    bag_origin_ns: int
    wall_origin_ns: int
    rate: float = 1.0

    def __post_init__(self) -> None:
        check_real('rate', self.rate, 0.0, lo_open=True)

    def wall_ns(self, bag_ns: int) -> int:
        """Wall time at which bag time ``bag_ns`` is due, ns."""
        return self.wall_origin_ns + round((bag_ns - self.bag_origin_ns) / self.rate)

    def bag_ns(self, wall_ns: int) -> int:
        """Bag time being played at wall time ``wall_ns``, ns."""
        return self.bag_origin_ns + round((wall_ns - self.wall_origin_ns) * self.rate)
