"""``squeal-replay``: publish a rosbag2 bag into the live ROS graph.

Usage::

    squeal-replay BAG [--rate X] [--loop] [--clock [HZ]] [--topics T ...]
                      [--start S] [--duration D] [--delay S]
                      [--wait-for-subscribers] [--wait-for-all-acked]

Plays BAG (a rosbag2 directory or one .mcap/.db3 file, written by ROS 2 or by
this package) with the recorded timing, like ``ros2 bag play``: a message
recorded ``dt`` after the start of the played window is published ``dt / X``
after playback started. Every message is published as the raw CDR bytes of
the bag, so types the reader cannot decode are replayed unchanged; a topic
whose type has no Python type installed cannot get a publisher and is
skipped with a warning. Each topic is published with the QoS its recorded
publishers offered (reliable only if all were reliable, transient-local only
if all were transient-local), so latched topics reach late joiners.

``--clock`` publishes rosgraph_msgs/Clock on /clock at HZ (default 40) with
the bag time being played, for nodes run with ``use_sim_time``.

DDS discovery takes from a fraction of a second to a few seconds: messages
published before a subscriber is matched are lost (unless transient-local).
``--delay`` waits a fixed time first; ``--wait-for-subscribers`` waits until
every played topic has a matched subscriber (use it when the consumers are
already running, as in tests and the demo).

When the publishers are ready it prints ``squeal-replay: playing N topics of BAG`` on stderr.
SIGINT and SIGTERM stop it within one wait: the handler only sets a flag, and every wait is a
``select`` on the wake-up pipe of ``signal.set_wakeup_fd``.

Exit codes: 0 played (or interrupted by SIGINT/SIGTERM), 1 played but the bag
is damaged (what could be read was played; the message names the file),
2 bad arguments, missing topics or an unreadable bag.
"""
from __future__ import annotations

import argparse
import os
import select
import signal
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

from squeal_ros.bags.qos import topic_qos
from squeal_ros.bags.reader import BagError, BagReader
from squeal_ros.bags.timing import NS_PER_S, PlaybackClock, Window, play_window
from squeal_ros.validation import ParameterError, check_real

#: Default /clock publication rate, Hz (``ros2 bag play --clock`` default).
CLOCK_HZ = 40.0
#: Longest wait of --wait-for-all-acked, s.
ACK_TIMEOUT_S = 5.0
#: Longest wait of --wait-for-subscribers, s.
WAIT_SUBSCRIBERS_S = 30.0
#: Grace after the last publisher matched, s: discovery is two-sided and the
#: subscriber may learn of the publisher a little after the reverse.
MATCH_GRACE_S = 0.5


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog='squeal-replay',
                                description='Publish a rosbag2 bag into the live ROS graph with the recorded timing.')
    p.add_argument('bag', help='rosbag2 directory, or a .mcap / .db3 file')
    p.add_argument('--rate', type=float, default=1.0, help='playback speed factor (default 1)')
    p.add_argument('--loop', action='store_true', help='play again from the start when the end is reached')
    p.add_argument('--clock', nargs='?', type=float, const=CLOCK_HZ, default=None, metavar='HZ',
                   help=f'publish /clock at HZ (default {CLOCK_HZ:g}) with the played bag time')
    p.add_argument('--topics', nargs='+', metavar='T', help='play only these topics')
    p.add_argument('--start', type=float, default=0.0, metavar='S',
                   help='start S seconds (bag time) after the first message')
    p.add_argument('--duration', type=float, default=None, metavar='D', help='play D seconds of bag time')
    p.add_argument('--delay', type=float, default=1.0, metavar='S',
                   help='wait S seconds after creating the publishers, for DDS discovery (default 1)')
    p.add_argument('--wait-for-subscribers', action='store_true',
                   help=f'after the delay, also wait (at most {WAIT_SUBSCRIBERS_S:g} s) until every played topic '
                        'has a matched subscriber')
    p.add_argument('--wait-for-all-acked', action='store_true',
                   help=f'at the end, wait (at most {ACK_TIMEOUT_S:g} s) until reliable subscribers acknowledged '
                        'every message (Fast DDS acknowledges on its heartbeat, up to 3 s later)')
    return p


class StopFlag:
    """Stop request set by SIGINT/SIGTERM, waited on without locks.

    A signal handler runs in the main thread between two bytecodes, possibly while that thread is
    inside a lock-taking call: a handler that calls ``threading.Event.set`` while the main thread
    waits on the same Event can deadlock on the Event's internal lock. Here the handler only
    assigns an attribute, and the waits are ``select`` on a pipe that the interpreter's C-level
    handler writes to (``signal.set_wakeup_fd``), so a signal ends a wait at once.
    """

    def __init__(self) -> None:
        self._set = False
        self._rfd = self._wfd = -1
        self._old_fd: int | None = None

    def install(self) -> StopFlag:
        """Handle SIGINT and SIGTERM (main thread only)."""
        self._rfd, self._wfd = os.pipe()
        os.set_blocking(self._rfd, False)
        os.set_blocking(self._wfd, False)
        self._old_fd = signal.set_wakeup_fd(self._wfd, warn_on_full_buffer=False)
        signal.signal(signal.SIGINT, self._handler)
        signal.signal(signal.SIGTERM, self._handler)
        return self

    def _handler(self, signum: int, frame: object) -> None:  # noqa: ARG002 - signal API
        self._set = True

    def set(self) -> None:
        """Request a stop from Python code (tests, callers)."""
        self._set = True
        if self._wfd >= 0:
            try:
                os.write(self._wfd, b'\0')
            except BlockingIOError:
                pass  # the pipe is full: a wake-up is already pending

    def is_set(self) -> bool:
        return self._set

    def wait(self, timeout_s: float) -> bool:
        """Sleep up to ``timeout_s`` (s) or until a stop is requested; True if it is."""
        if self._set or timeout_s <= 0:
            return self._set
        if self._rfd < 0:
            time.sleep(timeout_s)
            return self._set
        readable, _, _ = select.select([self._rfd], [], [], timeout_s)
        if readable:
            try:
                while os.read(self._rfd, 512):
                    pass
            except BlockingIOError:
                pass
        return self._set

    def close(self) -> None:
        """Restore the previous wake-up descriptor and close the pipe."""
        if self._rfd >= 0:
            signal.set_wakeup_fd(self._old_fd if self._old_fd is not None else -1)
            os.close(self._rfd)
            os.close(self._wfd)
            self._rfd = self._wfd = -1


@dataclass
class PlayStats:
    """What one playback did; lateness is publish time minus due time, ns."""

    published: dict[str, int] = field(default_factory=dict)
    lateness_ns: list[int] = field(default_factory=list)
    clock_ticks: int = 0


class Player:
    """Publishes the messages of a bag window on a node, on schedule.

    Args:
        node: rclpy node owning the publishers.
        bag: open reader.
        topics: topics to play (all playable topics of the bag when None).
        rate: playback speed factor.
        clock_hz: /clock publication rate, Hz (None: no /clock).
        log: where warnings go.
    """

    def __init__(self, node, bag: BagReader, topics: Sequence[str] | None, rate: float,
                 clock_hz: float | None, log=sys.stderr) -> None:
        from rclpy.qos import QoSProfile

        from squeal_ros.bags.convert import message_class, to_rclpy_qos

        self.bag = bag
        self.rate = rate
        self.clock_period_ns = round(NS_PER_S / clock_hz) if clock_hz else None
        self.publishers = {}
        self.skipped: dict[str, str] = {}
        for name, info in bag.topics.items():
            if topics is not None and name not in topics:
                continue
            try:
                cls = message_class(info.msgtype)
            except (LookupError, ParameterError) as err:
                self.skipped[name] = str(err)
                print(f'squeal-replay: warning: skipping {name}: {err}', file=log)
                continue
            self.publishers[name] = node.create_publisher(cls, name, to_rclpy_qos(topic_qos(info.offered_qos)))
        self.clock_pub = None
        if clock_hz:
            from rosgraph_msgs.msg import Clock

            self._clock_cls = Clock
            # Reliable publishers match both reliable and best-effort (rclpy
            # TimeSource) subscribers.
            self.clock_pub = node.create_publisher(Clock, '/clock', QoSProfile(depth=10))

    def wait_subscribers(self, stop: StopFlag, timeout_s: float) -> bool:
        """Wait until every publisher has a matched subscription; False on timeout or stop."""
        end = time.monotonic() + timeout_s
        while not all(pub.get_subscription_count() for pub in self.publishers.values()):
            if time.monotonic() > end or stop.wait(0.02):
                return False
        return not stop.wait(MATCH_GRACE_S)

    def wait_acked(self, timeout_s: float) -> bool:
        """Wait until reliable subscribers acknowledged everything published (as
        ``ros2 bag play --wait-for-all-acked``), so that exiting loses nothing."""
        from rclpy.duration import Duration

        end = time.monotonic() + timeout_s
        ok = True
        for pub in [*self.publishers.values(), *([self.clock_pub] if self.clock_pub else [])]:
            left = max(0.0, end - time.monotonic())
            ok = pub.wait_for_all_acked(Duration(nanoseconds=int(left * NS_PER_S))) and ok
        return ok

    def _tick(self, bag_ns: int) -> None:
        msg = self._clock_cls()
        msg.clock.sec, msg.clock.nanosec = divmod(int(bag_ns), NS_PER_S)
        self.clock_pub.publish(msg)

    def play_once(self, window: Window, stop: StopFlag, stats: PlayStats) -> bool:
        """Play ``window`` once; False if ``stop`` was set meanwhile."""
        clock = PlaybackClock(window.start_ns, time.monotonic_ns(), self.rate)
        next_tick = clock.wall_origin_ns
        for msg in self.bag.messages(list(self.publishers), window.start_ns, window.stop_ns, decode=False):
            due = clock.wall_ns(msg.timestamp_ns)
            while True:
                tick_first = self.clock_pub is not None and next_tick <= due
                target = next_tick if tick_first else due
                wait_ns = target - time.monotonic_ns()
                if wait_ns > 0 and stop.wait(wait_ns / NS_PER_S):
                    return False
                if stop.is_set():
                    return False
                if not tick_first:
                    break
                self._tick(clock.bag_ns(next_tick))
                stats.clock_ticks += 1
                next_tick += self.clock_period_ns
            self.publishers[msg.topic].publish(msg.rawdata)
            stats.lateness_ns.append(time.monotonic_ns() - due)
            stats.published[msg.topic] = stats.published.get(msg.topic, 0) + 1
        if self.clock_pub is not None:
            self._tick(min(clock.bag_ns(time.monotonic_ns()), window.stop_ns - 1))
            stats.clock_ticks += 1
        return True


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        rate = check_real('rate', args.rate, 0.0, lo_open=True)
        clock_hz = None if args.clock is None else check_real('clock', args.clock, 0.0, 1000.0, lo_open=True, unit='Hz')
        delay = check_real('delay', args.delay, 0.0, unit='s')
        bag = BagReader(args.bag).open()
    except (ParameterError, BagError) as err:
        print(f'squeal-replay: error: {err}', file=sys.stderr)
        return 2
    try:
        try:
            topics = bag.check_topics(args.topics) if args.topics else None
            window = play_window(bag.start_ns, bag.end_ns, args.start, args.duration)
        except ParameterError as err:
            print(f'squeal-replay: error: {err}', file=sys.stderr)
            return 2
        for problem in bag.problems:
            print(f'squeal-replay: warning: damaged bag: {problem}', file=sys.stderr)
        shown = len(bag.problems)
        rc = _play(args, bag, topics, window, rate, clock_hz, delay)
        for problem in bag.problems[shown:]:
            print(f'squeal-replay: error: damaged bag: {problem}', file=sys.stderr)
        return rc
    finally:
        bag.close()


def _play(args, bag: BagReader, topics, window: Window, rate: float, clock_hz, delay: float) -> int:
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    stop = StopFlag().install()
    rclpy.init(args=None, signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node('squeal_replay')
    stats = PlayStats()
    t0 = time.monotonic()
    try:
        player = Player(node, bag, topics, rate, clock_hz)
        if not player.publishers:
            why = 'see the warnings above' if player.skipped else 'the bag has no topics'
            print(f'squeal-replay: error: no topic can be played ({why})', file=sys.stderr)
            return 2
        if not stop.wait(delay):
            if (args.wait_for_subscribers and not player.wait_subscribers(stop, WAIT_SUBSCRIBERS_S)
                    and not stop.is_set()):
                lonely = [t for t, pub in player.publishers.items() if not pub.get_subscription_count()]
                print(f'squeal-replay: warning: no subscriber for {", ".join(lonely)}; playing anyway',
                      file=sys.stderr)
            print(f'squeal-replay: playing {len(player.publishers)} topics of {bag.path}'
                  + (' in a loop' if args.loop else ''), file=sys.stderr, flush=True)
            while player.play_once(window, stop, stats) and args.loop and stats.published:
                pass  # (an empty window is played once even with --loop)
            if args.wait_for_all_acked and not stop.is_set() and not player.wait_acked(ACK_TIMEOUT_S):
                print(f'squeal-replay: warning: some subscribers did not acknowledge every message '
                      f'within {ACK_TIMEOUT_S:g} s', file=sys.stderr)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        stop.close()
    total = sum(stats.published.values())
    late = sorted(stats.lateness_ns)
    median_ms = late[len(late) // 2] / 1e6 if late else 0.0
    print(f'squeal-replay: published {total} messages on {len(stats.published)} topics in '
          f'{time.monotonic() - t0:.2f} s (median lateness {median_ms:.3f} ms)'
          + (f', {stats.clock_ticks} /clock ticks' if clock_hz else '')
          + (' (interrupted)' if stop.is_set() else ''), file=sys.stderr)
    return 1 if bag.problems else 0


if __name__ == '__main__':
    sys.exit(main())
