"""Benchmark of squeal-replay timing at 1x (and optionally other rates).

Writes a bag like a wayside recording (48 kHz audio in frames of 2048 samples,
42.7 ms apart, and speed at 50 Hz), plays it with ``squeal-replay`` in a
subprocess over DDS and receives it in this process. For every message the
timing error is its receive time minus its scheduled time (bag time divided
by the rate), after removing the median latency; prints the median and the
99th percentile of the absolute error, in ms, with the load average and the
share of CPU time stolen by the hypervisor during the run (the machine may
be shared: scheduling delays of other processes show in the tail).

    .venv/bin/python bench/bench_replay.py [--seconds 10] [--rate 1]
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')

import rclpy  # noqa: E402
from rclpy.context import Context  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.signals import SignalHandlerOptions  # noqa: E402
from std_msgs.msg import Float32MultiArray, Float64  # noqa: E402

from squeal_ros.bags import BagWriter  # noqa: E402
from squeal_ros.bags import messages as M  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
DOMAIN = 160
FS = 48000.0
FRAME = 2048
T0 = 1_765_000_000_000_000_000


def write_bag(path: Path, seconds: float) -> dict[str, np.ndarray]:
    """The bag; returns the bag times (ns) of each topic."""
    rng = np.random.default_rng(0)
    audio = T0 + np.round(np.arange(int(seconds * FS / FRAME)) * FRAME / FS * 1e9).astype(np.int64)
    speed = T0 + np.arange(int(seconds * 50)) * 20_000_000
    with BagWriter(path) as w:
        events = sorted([(int(t), '/mic/audio') for t in audio] + [(int(t), '/speed') for t in speed])
        for t, topic in events:
            msg = M.float32_multi_array(rng.normal(0, 0.1, FRAME)) if topic == '/mic/audio' else M.float64(12.0)
            w.write_message(topic, t, msg)
    return {'/mic/audio': audio, '/speed': speed}


def cpu_times() -> tuple[int, int]:
    """(steal, total) jiffies of all CPUs, from /proc/stat (Linux; zeros elsewhere)."""
    try:
        fields = [int(x) for x in Path('/proc/stat').read_text().split('\n', 1)[0].split()[1:]]
    except (OSError, ValueError):
        return 0, 0
    return (fields[7] if len(fields) > 7 else 0), sum(fields)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--seconds', type=float, default=10.0, help='length of the played bag, s')
    ap.add_argument('--rate', type=float, default=1.0, help='playback rate')
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        bag = Path(tmp) / 'bench'
        stamps = write_bag(bag, args.seconds)
        ctx = Context()
        rclpy.init(context=ctx, domain_id=DOMAIN, signal_handler_options=SignalHandlerOptions.NO)
        node = rclpy.create_node('bench_probe', context=ctx)
        heard: dict[str, list[int]] = {t: [] for t in stamps}
        for topic, cls in (('/mic/audio', Float32MultiArray), ('/speed', Float64)):
            node.create_subscription(cls, topic, lambda m, t=topic: heard[t].append(time.monotonic_ns()), 100,
                                     raw=True)
        executor = SingleThreadedExecutor(context=ctx)
        executor.add_node(node)
        stop = threading.Event()
        def spin() -> None:
            while not stop.is_set():
                executor.spin_once(timeout_sec=0.02)
        spinner = threading.Thread(target=spin)
        spinner.start()
        env = dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN))
        load = os.getloadavg()[0]
        steal0, total0 = cpu_times()
        proc = subprocess.run([sys.executable, '-m', 'squeal_ros.cli.replay', str(bag), '--rate', str(args.rate),
                               '--delay', '0', '--wait-for-subscribers', '--wait-for-all-acked'],
                              cwd=ROOT, env=env, capture_output=True, text=True, timeout=args.seconds / args.rate + 60)
        steal1, total1 = cpu_times()
        time.sleep(0.2)
        stop.set()
        spinner.join()
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
    if proc.returncode != 0:
        print(proc.stderr, file=sys.stderr)
        return 1
    print(proc.stderr.strip())
    steal = (steal1 - steal0) / (total1 - total0) if total1 > total0 else 0.0
    print(f'replay timing at {args.rate:g}x, {args.seconds:g} s bag, load average {load:.2f} '
          f'on {os.cpu_count()} cores, CPU stolen by the hypervisor {100 * steal:.0f} %')
    print(f'{"topic":<12} {"msgs":>6} {"received":>9} {"median |err| [ms]":>18} {"p99 |err| [ms]":>15}')
    all_err = []
    for topic, bag_ns in stamps.items():
        recv = np.array(heard[topic], dtype=float)
        if len(recv) != len(bag_ns):
            print(f'{topic:<12} {len(bag_ns):6d} {len(recv):9d}  (messages lost: no timing)')
            continue
        offset = recv - (bag_ns - bag_ns[0]) / args.rate
        err = np.abs(offset - np.median(offset)) / 1e6
        all_err.append(err)
        print(f'{topic:<12} {len(bag_ns):6d} {len(recv):9d} {np.median(err):18.3f} {np.percentile(err, 99):15.3f}')
    if all_err:
        # Both topics share the playback clock but not the latency origin, so
        # each is referenced to its own median before pooling.
        err = np.concatenate(all_err)
        print(f'{"all":<12} {err.size:6d} {"":>9} {np.median(err):18.3f} {np.percentile(err, 99):15.3f}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
