"""Fixtures for the node tests: a DDS domain per test, node processes, a test-process node.

Every test that starts DDS gets its own ROS_DOMAIN_ID (200 + a per-run
offset + a per-test counter, all below Fast DDS's limit of 232), set in
os.environ for the node processes and passed to rclpy through an explicit
Context in the test process. Discovery stays on this machine
(ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST).
"""
from __future__ import annotations

import itertools
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'

REPO = Path(__file__).resolve().parents[2]
_COUNTER = itertools.count()
# 200-229: clear of the 150+ of the bag tests; Fast DDS allows domain ids up to 232.
# SQUEAL_TEST_DOMAIN_BASE lets two suites run side by side on one machine without sharing a domain.
_BASE = int(os.environ.get('SQUEAL_TEST_DOMAIN_BASE', 200 + (os.getpid() % 3) * 10))


def _next_domain() -> int:
    return _BASE + next(_COUNTER) % 10


class NodeProcesses:
    """Starts node modules as processes in one domain and stops them (SIGINT, then kill)."""

    def __init__(self, domain_id: int, tmp: Path) -> None:
        self.domain_id = domain_id
        self.tmp = tmp
        self.procs: list[tuple[subprocess.Popen, Path]] = []

    def start(self, module: str, *ros_args: str, args: tuple[str, ...] = ()) -> subprocess.Popen:
        """Start ``squeal_ros.nodes.<module> [args] [--ros-args ros_args]``."""
        env = dict(os.environ, ROS_DOMAIN_ID=str(self.domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
                   PYTHONUNBUFFERED='1')
        cmd = [sys.executable, '-m', f'squeal_ros.nodes.{module}', *args]
        if ros_args:
            cmd += ['--ros-args', *ros_args]
        log = self.tmp / f'{module}-{len(self.procs)}.log'
        proc = subprocess.Popen(cmd, cwd=REPO, env=env, stdout=log.open('w'), stderr=subprocess.STDOUT)
        self.procs.append((proc, log))
        return proc

    def stop(self, proc: subprocess.Popen, timeout_s: float = 10.0) -> int:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            try:
                proc.wait(timeout_s)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(5.0)
        return proc.returncode

    def log(self, proc: subprocess.Popen) -> str:
        for p, path in self.procs:
            if p is proc:
                return path.read_text()
        return ''

    def stop_all(self) -> None:
        for proc, _ in self.procs:
            self.stop(proc)


@pytest.fixture
def domain_id(monkeypatch) -> int:
    d = _next_domain()
    monkeypatch.setenv('ROS_DOMAIN_ID', str(d))
    return d


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    """Keep each phase's report on the test item (the ``nodes`` fixture reads whether the test failed)."""
    outcome = yield
    report = outcome.get_result()
    setattr(item, f'rep_{report.when}', report)


@pytest.fixture
def nodes(domain_id, tmp_path, request):
    procs = NodeProcesses(domain_id, tmp_path)
    yield procs
    procs.stop_all()
    # A failed test shows what its nodes wrote (the logs live in tmp_path, gone after the run): a
    # restart that never came back, under a loaded CI host, is told from the logs alone.
    call = getattr(request.node, 'rep_call', None)
    if call is not None and call.failed:
        for proc, path in procs.procs:
            lines = path.read_text(errors='replace').splitlines() if path.is_file() else []
            print(f'--- {path.name} (exit code {proc.returncode}), last {min(len(lines), 200)} of {len(lines)} lines:',
                  *lines[-200:], sep='\n', file=sys.stderr)


@pytest.fixture
def ros(domain_id):
    """(context, node) of the test process in the test's domain."""
    import rclpy
    from rclpy.context import Context
    from rclpy.signals import SignalHandlerOptions
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain_id, signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node('squeal_test', context=ctx)
    yield ctx, node
    node.destroy_node()
    rclpy.try_shutdown(context=ctx)


def spin_until(node, predicate, timeout_s: float = 20.0, step_s: float = 0.05) -> bool:
    """Spin ``node`` until ``predicate()`` is true or the deadline passes; return the predicate."""
    from rclpy.executors import SingleThreadedExecutor
    ex = getattr(node, '_test_executor', None)
    if ex is None:
        ex = SingleThreadedExecutor(context=node.context)
        ex.add_node(node)
        node._test_executor = ex
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return True
        ex.spin_once(timeout_sec=step_s)
    return bool(predicate())


@pytest.fixture
def spin():
    """The :func:`spin_until` helper."""
    return spin_until


class Probe:
    """Subscriptions and publishers of the test process, with recorded messages."""

    def __init__(self, node) -> None:
        self.node = node
        self.got: dict[str, list] = {}
        self.status: dict[str, object] = {}
        self._pubs: dict[str, object] = {}

    def record(self, msg_type, topic: str, qos):
        """Record (monotonic time, message) of ``topic``; returns the list."""
        out = self.got.setdefault(topic, [])
        self.node.create_subscription(msg_type, topic, lambda m: out.append((time.monotonic(), m)), qos)
        return out

    def diagnostics(self):
        """Keep the latest DiagnosticStatus per node name."""
        from diagnostic_msgs.msg import DiagnosticArray

        from squeal_ros.nodes.qos import EVENTS

        def keep(msg):
            for s in msg.status:
                self.status[s.name] = s
        self.node.create_subscription(DiagnosticArray, '/diagnostics', keep, EVENTS)

    def values(self, name: str) -> dict[str, str]:
        s = self.status.get(name)
        return {} if s is None else {kv.key: kv.value for kv in s.values}

    def level(self, name: str) -> int | None:
        s = self.status.get(name)
        return None if s is None else s.level[0]

    def publisher(self, msg_type, topic: str, qos=10):
        key = topic
        if key not in self._pubs:
            self._pubs[key] = self.node.create_publisher(msg_type, topic, qos)
        return self._pubs[key]


@pytest.fixture
def probe(ros):
    p = Probe(ros[1])
    p.diagnostics()
    return p


def audio_msg(samples):
    import array

    import numpy as np
    from std_msgs.msg import Float32MultiArray
    m = Float32MultiArray()
    m.data = array.array('f', np.asarray(samples, dtype=np.float32).tobytes())
    return m


def stream_audio(node, pub, x, block: int, fs: float, spin_step: float = 0.005, until=None, on_block=None):
    """Publish ``x`` in blocks of ``block`` samples at real-time pace, spinning in between.

    Stops early when ``until()`` becomes true; returns the index of the last block sent.
    """
    ex = getattr(node, '_test_executor', None)
    if ex is None:
        spin_until(node, lambda: True, 0.0)
        ex = node._test_executor
    t0 = time.monotonic()
    k = 0
    for k, i in enumerate(range(0, len(x), block)):
        pub.publish(audio_msg(x[i:i + block]))
        if on_block is not None:
            on_block(k, time.monotonic())
        deadline = t0 + (k + 1) * block / fs
        while time.monotonic() < deadline:
            ex.spin_once(timeout_sec=spin_step)
        if until is not None and until():
            break
    return k


@pytest.fixture
def streamer():
    return stream_audio
