"""``squeal-record``: record live topics to a rosbag2 bag.

Usage::

    squeal-record -o BAG TOPIC [TOPIC ...] [--storage mcap|sqlite3]
                  [--duration S] [--checkpoint S]

Subscribes to every TOPIC as soon as it appears in the ROS graph (its type is
taken from the graph), and writes the raw serialised messages with their
receive time (ns since epoch) to BAG, MCAP by default. The bag stores the QoS
the publishers offered, the type hash the graph reports and the message
definition of every type, as ``ros2 bag record`` does. The subscription QoS
follows the publishers: reliable only if all of them are reliable,
transient-local only if all are (so latched messages are recorded too).

Recording stops on SIGINT/SIGTERM or after --duration seconds. The bag is
closed in every case, and everything is made durable every --checkpoint
seconds (default 1), so even a killed recorder leaves a bag that
``squeal_ros.bags.BagReader`` reads up to the last checkpoint.

Exit codes: 0 recorded (topics that never appeared are warned about),
2 bad arguments or an existing output path.
"""
from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from typing import Any

from squeal_ros.bags.qos import TopicQos, topic_qos
from squeal_ros.bags.writer import BagWriter
from squeal_ros.cli.errors import check_output_dir
from squeal_ros.validation import ParameterError, check_real

#: Subscription history depth: deep enough for bursts of audio frames
#: between two executor turns.
SUB_DEPTH = 100
#: How often the graph is polled for topics not yet subscribed, s.
DISCOVERY_PERIOD_S = 0.2


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog='squeal-record',
                                description='Record live topics to a rosbag2 bag (MCAP or sqlite3).')
    p.add_argument('-o', '--output', required=True, metavar='BAG', help='bag directory to create')
    p.add_argument('topics', nargs='+', metavar='TOPIC', help='topics to record')
    p.add_argument('--storage', choices=('mcap', 'sqlite3'), default='mcap', help='storage format (default mcap)')
    p.add_argument('--duration', type=float, default=None, metavar='S', help='stop after S seconds')
    p.add_argument('--checkpoint', type=float, default=1.0, metavar='S',
                   help='make the recorded messages durable every S seconds (default 1)')
    return p


class Recorder:
    """Subscribes to topics as they appear and writes what arrives to a bag.

    Args:
        node: rclpy node owning the subscriptions.
        writer: open bag writer.
        topics: topic names to record.
        log: where warnings go.
    """

    def __init__(self, node, writer: BagWriter, topics: Sequence[str], log=sys.stderr) -> None:
        self.node = node
        self.writer = writer
        self.wanted = list(dict.fromkeys(topics))
        self.subscriptions: dict[str, Any] = {}
        self.counts: dict[str, int] = {}
        self.unusable: dict[str, str] = {}
        self.log = log

    def discover(self) -> None:
        """Subscribe to the wanted topics that have appeared since the last call."""
        from squeal_ros.bags.convert import from_rclpy_qos, installed_definition, message_class, to_rclpy_qos

        graph = dict(self.node.get_topic_names_and_types())
        for topic in self.wanted:
            if topic in self.subscriptions or topic in self.unusable or topic not in graph:
                continue
            types = graph[topic]
            infos = [i for i in self.node.get_publishers_info_by_topic(topic) if i.topic_type == types[0]]
            if not infos:
                continue  # only subscribers so far: wait for a publisher and its QoS
            msgtype = types[0]
            if len(types) > 1:
                print(f'squeal-record: warning: {topic} has several types {types}; recording {msgtype}', file=self.log)
            try:
                cls = message_class(msgtype)
            except (LookupError, ParameterError) as err:
                self.unusable[topic] = str(err)
                print(f'squeal-record: warning: cannot record {topic}: {err}', file=self.log)
                continue
            offered = [from_rclpy_qos(i.qos_profile) for i in infos]
            type_hash = str(infos[0].topic_type_hash or '') or None
            msgdef = None
            if msgtype not in self.writer.typestore.fielddefs:
                found = installed_definition(msgtype, self.writer.typestore)
                msgdef = found[0] if found else ''
            self.writer.add_topic(topic, msgtype, qos=offered, msgdef=msgdef,
                                  type_hash=type_hash if type_hash and type_hash.startswith('RIHS01_') else None)
            sub_qos = topic_qos(offered)
            sub_qos = TopicQos(sub_qos.reliable, sub_qos.transient_local, max(sub_qos.depth, SUB_DEPTH))
            self.counts[topic] = 0
            self.subscriptions[topic] = self.node.create_subscription(
                cls, topic, self._callback(topic), to_rclpy_qos(sub_qos), raw=True)

    def _callback(self, topic: str):
        def on_message(data: bytes, info: dict) -> None:
            # The rmw receive time (system clock, ns), as ros2 bag record stores.
            stamp = info.get('received_timestamp', 0) if isinstance(info, dict) else 0
            self.writer.write(topic, stamp or time.time_ns(), data)
            self.counts[topic] += 1
        return on_message


def _check_topic_names(topics: Sequence[str]) -> None:
    """ParameterError for a name that is no ROS topic name (it could never appear: recording it
    would wait the whole duration for nothing), checked by rcl's own rules."""
    from rclpy.exceptions import InvalidTopicNameException
    from rclpy.validate_topic_name import validate_topic_name
    for i, topic in enumerate(topics):
        try:
            validate_topic_name(topic)
        except InvalidTopicNameException as exc:
            why = str(exc).splitlines()[0].removeprefix('Invalid topic name: ').rstrip(':')
            raise ParameterError(f'topics[{i}]', topic, 'a ROS topic name', why) from None


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        duration = None if args.duration is None else check_real('duration', args.duration, 0.0, lo_open=True, unit='s')
        checkpoint = check_real('checkpoint', args.checkpoint, 0.0, lo_open=True, unit='s')
        _check_topic_names(args.topics)
        check_output_dir('output', args.output)
        writer = BagWriter(args.output, storage=args.storage).open()
    except (ParameterError, OSError) as err:
        print(f'squeal-record: error: {err}', file=sys.stderr)
        return 2

    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    from squeal_ros.cli.replay import StopFlag

    # A flag, not a threading.Event: the handler must not take a lock the main thread may hold.
    stop = StopFlag().install()
    recorder = None
    try:
        rclpy.init(args=None, signal_handler_options=SignalHandlerOptions.NO)
        node = rclpy.create_node('squeal_record')
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        recorder = Recorder(node, writer, args.topics)
        t_end = None if duration is None else time.monotonic() + duration
        next_discovery = next_checkpoint = time.monotonic()
        try:
            while not stop.is_set() and (t_end is None or time.monotonic() < t_end):
                now = time.monotonic()
                pending = len(recorder.wanted) - len(recorder.subscriptions) - len(recorder.unusable)
                if now >= next_discovery and pending:
                    recorder.discover()
                    next_discovery = now + DISCOVERY_PERIOD_S
                if now >= next_checkpoint:
                    writer.checkpoint()
                    next_checkpoint = now + checkpoint
                executor.spin_once(timeout_sec=0.05)
        finally:
            executor.shutdown(timeout_sec=1.0)
            node.destroy_node()
    finally:
        writer.close()
        rclpy.try_shutdown()
        stop.close()
    missing = [t for t in args.topics if recorder is None or t not in recorder.subscriptions]
    for topic in missing:
        if recorder is None or topic not in recorder.unusable:
            print(f'squeal-record: warning: {topic} never appeared (no publisher); not recorded', file=sys.stderr)
    counts = recorder.counts if recorder else {}
    print(f'squeal-record: recorded {sum(counts.values())} messages on {len(counts)} topics to {args.output}',
          file=sys.stderr)
    return 0


if __name__ == '__main__':
    sys.exit(main())
