"""Benchmarks of the ROS 2 nodes over real DDS between processes .

1. End-to-end latency from the publication of an audio block to the
   friction-modifier request it causes, 100 ms blocks at 48 kHz: a tone
   switched on and off repeatedly, each burst causing one request. Which
   block causes each request is found offline by running the same blocks
   through the detection library (its results do not depend on the block
   cutting, and the node numbers the samples contiguously), so the latency
   is request arrival minus that block's publication time. Target <= 200 ms
   (median and 99th percentile).
2. Predictor CPU at 100 Hz speed and radius input: process CPU time (from
   /proc) over wall time, for constant input and for a speed ramp that
   needs a new model run every 0.5 s.
3. Detector CPU share at 48 kHz: process CPU time over wall time while
   real-time audio streams in 100 ms blocks.

Run: ``.venv/bin/python bench/bench_nodes.py [--quick]``. Uses its own
ROS_DOMAIN_ID (default 231) and keeps DDS on this machine.
"""
from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('ROS_DOMAIN_ID', '231')

import numpy as np  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
FS = 48000.0
BLOCK = 4800
_TICK = os.sysconf('SC_CLK_TCK')


def cpu_s(pid: int) -> float:
    """User + system CPU time of a process, s (/proc/PID/stat fields 14 and 15)."""
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / _TICK


def start(module: str, *ros_args: str) -> subprocess.Popen:
    cmd = [sys.executable, '-m', f'squeal_ros.nodes.{module}', '--ros-args', *ros_args]
    return subprocess.Popen(cmd, cwd=REPO, env=dict(os.environ), stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)


def stop(proc: subprocess.Popen) -> None:
    proc.send_signal(signal.SIGINT)
    try:
        proc.wait(10)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()


class Session:
    """A test-process node with a spin helper."""

    def __init__(self) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        rclpy.init()
        self.node = rclpy.create_node('squeal_bench')
        self.ex = SingleThreadedExecutor()
        self.ex.add_node(self.node)
        self.status: dict = {}
        from diagnostic_msgs.msg import DiagnosticArray

        from squeal_ros.nodes.qos import EVENTS
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self._diag, EVENTS)

    def _diag(self, msg) -> None:
        for s in msg.status:
            self.status[s.name] = {kv.key: kv.value for kv in s.values}

    def spin_until(self, pred, timeout_s: float) -> bool:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if pred():
                return True
            self.ex.spin_once(timeout_sec=0.002)
        return bool(pred())

    def close(self) -> None:
        import rclpy
        self.node.destroy_node()
        rclpy.try_shutdown()


# ---------------------------------------------------------------------------------------------
def burst_signal(n_bursts: int, on_s: float, off_s: float, seed: int = 1) -> np.ndarray:
    from squeal_ros.detection import synthetic as sy
    period = on_s + off_s
    dur = n_bursts * period + off_s
    x = sy.rolling_noise(dur, FS, 65.0, seed)
    for k in range(n_bursts):
        start_s = off_s + k * period
        x += sy.tone(dur, FS, 1170.0, 85.0, start_s=start_s, end_s=start_s + on_s)
    return x.astype(np.float32)


DETECTOR_ARGS = ('-p', 'policy:=any_tonal', '-p', 'min_duration_s:=0.2', '-p', 'release_s:=0.3',
                 '-p', 'min_interval_s:=0.0', '-p', 'max_per_hour:=3600', '-p', 'use_recurrence:=false',
                 '-p', 'use_apply_service:=false')


def trigger_blocks(x: np.ndarray) -> list[int]:
    """Indices of the blocks whose processing makes each request (offline, same library and config)."""
    from squeal_ros.detection.decision import DecisionConfig
    from squeal_ros.detection.detector import Detector, DetectorConfig
    cfg = DetectorConfig(decision=DecisionConfig(policy='any_tonal', min_duration_s=0.2, release_s=0.3,
                                                 min_interval_s=0.0, max_per_hour=3600, use_recurrence=False))
    det = Detector(cfg)
    out = []
    for k in range(len(x) // BLOCK):
        if det.push(x[k * BLOCK:(k + 1) * BLOCK], first_sample=k * BLOCK).requests:
            out.append(k)
    return out


def bench_latency(s: Session, n_bursts: int) -> dict:
    from std_msgs.msg import Bool, Float32MultiArray

    from squeal_ros.nodes.qos import LATCHED
    x = burst_signal(n_bursts, 0.6, 0.8)
    triggers = trigger_blocks(x)
    proc = start('detector_node', *DETECTOR_ARGS)
    try:
        rises: list[float] = []
        last = [False]

        def on_req(m: Bool) -> None:
            if m.data and not last[0]:
                rises.append(time.monotonic())
            last[0] = m.data
        s.node.create_subscription(Bool, '/friction_modifier/request', on_req, LATCHED)
        pub = s.node.create_publisher(Float32MultiArray, '/mic/audio', 10)
        if not s.spin_until(lambda: '/detector' in s.status and pub.get_subscription_count() > 0, 120.0):
            raise RuntimeError('detector did not come up')
        sent = []
        t0 = time.monotonic()
        cpu0 = cpu_s(proc.pid)
        n_blocks = len(x) // BLOCK
        for k in range(n_blocks):
            m = Float32MultiArray()
            m.data = x[k * BLOCK:(k + 1) * BLOCK].tolist()
            sent.append(time.monotonic())
            pub.publish(m)
            s.spin_until(lambda: time.monotonic() >= t0 + (k + 1) * BLOCK / FS, 1.0)
        wall = time.monotonic() - t0
        cpu = cpu_s(proc.pid) - cpu0
        s.spin_until(lambda: len(rises) >= len(triggers), 3.0)
        diag = dict(s.status.get('/detector', {}))
    finally:
        stop(proc)
    lat = []
    for k, t in zip(triggers, rises):
        lat.append(t - sent[k])
    lat_ms = np.array(lat) * 1e3
    return {'requests_expected': len(triggers), 'requests_received': len(rises),
            'median_ms': float(np.median(lat_ms)) if lat else float('nan'),
            'p99_ms': float(np.percentile(lat_ms, 99)) if lat else float('nan'),
            'max_ms': float(lat_ms.max()) if lat else float('nan'),
            'detector_cpu_share': cpu / wall, 'wall_s': wall,
            'processing_mean_ms': diag.get('processing per block mean [ms]'),
            'processing_max_ms': diag.get('processing per block max [ms]')}


def bench_predictor(s: Session, duration_s: float) -> dict:
    from std_msgs.msg import Float64
    proc = start('predictor_node')
    out = {}
    try:
        speed = s.node.create_publisher(Float64, '/train/speed', 10)
        radius = s.node.create_publisher(Float64, '/track/curve_radius', 10)
        if not s.spin_until(lambda: '/predictor' in s.status, 120.0):
            raise RuntimeError('predictor did not come up')
        for case, ramp in (('constant', 0.0), ('ramp 0.5 m/s per s', 0.5)):
            runs0 = int(s.status['/predictor']['model runs'])
            t0 = time.monotonic()
            cpu0 = cpu_s(proc.pid)
            n = 0
            while time.monotonic() - t0 < duration_s:
                v = 6.0 + ramp * (time.monotonic() - t0)
                speed.publish(Float64(data=v))
                radius.publish(Float64(data=150.0))
                n += 1
                s.spin_until(lambda: time.monotonic() >= t0 + n * 0.01, 0.05)
            wall = time.monotonic() - t0
            cpu = cpu_s(proc.pid) - cpu0
            s.spin_until(lambda: False, 1.2)
            d = s.status['/predictor']
            out[case] = {'input_rate_hz': n / wall, 'cpu_share': cpu / wall,
                         'model_runs': int(d['model runs']) - runs0, 'model_cpu_mean_ms': d['model CPU mean [ms]']}
    finally:
        stop(proc)
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--quick', action='store_true', help='shorter runs')
    opts = ap.parse_args()
    s = Session()
    try:
        lat = bench_latency(s, 12 if opts.quick else 30)
        pred = bench_predictor(s, 5.0 if opts.quick else 15.0)
    finally:
        s.close()
    print(f'cores: {os.cpu_count()}, load average: {os.getloadavg()[0]:.2f}')
    print('end-to-end latency, audio block publication -> /friction_modifier/request (100 ms blocks, 48 kHz):')
    print(f'  requests {lat["requests_received"]}/{lat["requests_expected"]}, median {lat["median_ms"]:.1f} ms, '
          f'p99 {lat["p99_ms"]:.1f} ms, max {lat["max_ms"]:.1f} ms (target <= 200 ms)')
    print(f'detector CPU share at 48 kHz: {100 * lat["detector_cpu_share"]:.1f} % of one core over '
          f'{lat["wall_s"]:.0f} s (library per 100 ms block: mean {lat["processing_mean_ms"]} ms, '
          f'max {lat["processing_max_ms"]} ms)')
    for case, r in pred.items():
        print(f'predictor at {r["input_rate_hz"]:.0f} Hz input, {case}: CPU {100 * r["cpu_share"]:.1f} % of one '
              f'core, {r["model_runs"]} model runs (model CPU mean {r["model_cpu_mean_ms"]} ms per run)')
    ok = lat['requests_received'] == lat['requests_expected'] and lat['p99_ms'] <= 200.0
    print('latency target met' if ok else 'latency target NOT met')
    return 0 if ok else 1


if __name__ == '__main__':
    raise SystemExit(main())
