"""Predictor, detector and lubricator on three hosts: Linux network namespaces on one bridge.

Hosts (``ip netns``): A runs the predictor, B the detector and ``squeal-replay`` of a synthetic
wayside recording (microphone, speed, curve radius), C the lubricator simulator and a recorder.
The squeal heard on B must become a request applied on C (``/friction_modifier/state`` True),
with the speed and radius crossing B -> A, the predicted tones A -> B and the request B -> C.

Network: one bridge inside a fourth namespace (the "switch"), one veth pair per host, the
addresses 10.231.7.1-3/24 used only here; no default route and nothing attached to the
machine's own interfaces, so no packet leaves the namespaces. Fast DDS runs with UDPv4 only
(``FASTDDS_BUILTIN_TRANSPORTS``): its shared-memory transport would otherwise carry the data
between processes of one machine whatever the namespaces.

1. ``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET`` (multicast discovery, what a deployment on several
   computers uses);
2. multicast switched off on every interface and without a multicast route, discovery through
   ``ROS_STATIC_PEERS`` (Jazzy) listing the other two hosts, with
   ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``.

Needs root (CAP_NET_ADMIN) and ``ip netns``; skipped, with the reason, where they are refused.
"""
from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any, cast

import pytest

from squeal_ros.bags import BagReader

ROOT = Path(__file__).resolve().parents[1]
DOMAIN = int(os.environ.get('SQUEAL_TEST_DOMAIN_BASE', 170)) + 9
SUBNET = '10.231.7'
HOSTS = {'a': 1, 'b': 2, 'c': 3}
TAG = f'sq{os.getpid() % 100000}'
SITE = {
    'name': 'multi_host', 'mounting': 'wayside', 'scenario': 'metro_wheel', 'sample_rate_hz': 24000.0,
    'block_s': 0.1, 'signal_rate_hz': 10.0, 'seed': 5, 'radius_m': 150.0, 'background_level_db': 45.0,
    'squeal_tones': 1, 'duration_s': 11.0,
    'events': [{'kind': 'train', 'time_s': 5.5, 'speed_m_s': 9.0}],
}
PARAMS = """predictor:
  ros__parameters:
    mounting: wayside
    radius_source: topic
    input_timeout_s: 5.0
detector:
  ros__parameters:
    mounting: wayside
    sample_rate_hz: 24000.0
"""


def ns(host: str) -> str:
    return f'{TAG}{host}'


def sh(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(list(args), capture_output=True, text=True, timeout=20)


def _netns_refused() -> str | None:
    if shutil.which('ip') is None:
        return 'no ip command (iproute2)'
    probe = f'{TAG}probe'
    res = sh('ip', 'netns', 'add', probe)
    if res.returncode != 0:
        return f'ip netns not permitted here: {res.stderr.strip()}'
    sh('ip', 'netns', 'del', probe)
    return None


def _check(res: subprocess.CompletedProcess) -> None:
    assert res.returncode == 0, (res.args, res.stderr)


def make_hosts() -> None:
    """Namespaces a, b, c on a bridge in namespace 'sw'; loopback up everywhere."""
    sw = ns('sw')
    _check(sh('ip', 'netns', 'add', sw))
    _check(sh('ip', '-n', sw, 'link', 'add', 'br0', 'type', 'bridge'))
    _check(sh('ip', '-n', sw, 'link', 'set', 'br0', 'up'))
    for host, n in HOSTS.items():
        name = ns(host)
        _check(sh('ip', 'netns', 'add', name))
        # Both ends created inside namespaces: the pair never exists in the machine's own.
        _check(sh('ip', '-n', sw, 'link', 'add', f'p{host}', 'type', 'veth', 'peer', 'name', 'eth0',
                  'netns', name))
        _check(sh('ip', '-n', sw, 'link', 'set', f'p{host}', 'master', 'br0', 'up'))
        _check(sh('ip', '-n', name, 'link', 'set', 'lo', 'up'))
        _check(sh('ip', '-n', name, 'addr', 'add', f'{SUBNET}.{n}/24', 'dev', 'eth0'))
        _check(sh('ip', '-n', name, 'link', 'set', 'eth0', 'up'))


def set_multicast(on: bool) -> None:
    for host in HOSTS:
        name = ns(host)
        _check(sh('ip', '-n', name, 'link', 'set', 'eth0', 'multicast', 'on' if on else 'off'))
        sh('ip', '-n', name, 'route', 'del', '224.0.0.0/4')
        if on:
            # DDS discovery multicast (239.255.0.1) goes out of eth0; without it there is no route.
            _check(sh('ip', '-n', name, 'route', 'add', '224.0.0.0/4', 'dev', 'eth0'))


def remove_hosts() -> None:
    for host in [*HOSTS, 'sw']:
        sh('ip', 'netns', 'del', ns(host))


def routes_stay_inside() -> None:
    for host in HOSTS:
        routes = sh('ip', '-n', ns(host), 'route', 'show').stdout
        assert 'default' not in routes, routes
        links = sh('ip', '-n', ns(host), '-o', 'link', 'show').stdout
        assert {line.split(':')[1].strip().split('@')[0] for line in links.splitlines()} == {'lo', 'eth0'}


@pytest.fixture(scope='module')
def hosts(tmp_path_factory):
    why = _netns_refused()
    if why:
        pytest.skip(why)
    from squeal_ros.cli.synth import write_recording
    from squeal_ros.cli.synthesis import synthesise

    d = tmp_path_factory.mktemp('hosts')
    write_recording(synthesise(SITE), d / 'site_bag')
    (d / 'params.yaml').write_text(PARAMS)
    try:
        make_hosts()
        routes_stay_inside()
        yield d
    finally:
        remove_hosts()


class Host:
    """Processes started in one namespace, with their logs."""

    def __init__(self, name: str, env: dict, logdir: Path) -> None:
        self.name, self.env, self.logdir = name, env, logdir
        self.procs: list[tuple[subprocess.Popen, Path]] = []

    def start(self, module: str, *args: str) -> subprocess.Popen:
        log = self.logdir / f'{self.name}_{module.rsplit(".", 1)[-1]}.log'
        fh = open(log, 'w', encoding='utf-8')
        proc = subprocess.Popen(['ip', 'netns', 'exec', ns(self.name), sys.executable, '-m', module, *args],
                                env=self.env, cwd=str(ROOT), stdout=fh, stderr=subprocess.STDOUT)
        fh.close()
        self.procs.append((proc, log))
        return proc

    def stop(self) -> None:
        for proc, _ in self.procs:
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
        for proc, _ in self.procs:
            try:
                proc.wait(10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(5)

    def logs(self) -> str:
        return '\n'.join(f'--- {log.name}\n' + log.read_text()[-1500:] for _, log in self.procs)


def _env(mode: str, host: str) -> dict:
    env = dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN), PYTHONUNBUFFERED='1', FASTDDS_BUILTIN_TRANSPORTS='UDPv4',
               PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get('PYTHONPATH', ''))
    env.pop('ROS_STATIC_PEERS', None)
    if mode == 'subnet':
        env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'SUBNET'
    else:
        env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
        env['ROS_STATIC_PEERS'] = ';'.join(f'{SUBNET}.{n}' for h, n in HOSTS.items() if h != host)
    return env


@pytest.mark.parametrize('mode', ['subnet', 'static_peers'])
def test_squeal_on_b_applied_on_c(hosts, mode, tmp_path):
    set_multicast(mode == 'subnet')
    params = str(hosts / 'params.yaml')
    a, b, c = (Host(h, _env(mode, h), tmp_path) for h in HOSTS)
    t0 = time.monotonic()
    try:
        c.start('squeal_ros.nodes.lubricator_sim_node')
        c.start('squeal_ros.cli.record', '-o', str(tmp_path / 'on_c'), '--checkpoint', '0.5',
                '/friction_modifier/request', '/friction_modifier/state')
        a.start('squeal_ros.nodes.predictor_node', '--ros-args', '--params-file', params)
        b.start('squeal_ros.nodes.detector_node', '--ros-args', '--params-file', params)
        # Waits until the predictor on A and the detector on B are matched: discovery across hosts.
        replay = b.start('squeal_ros.cli.replay', str(hosts / 'site_bag'), '--topics', '/mic/audio',
                         '/train/speed', '/track/curve_radius', '--delay', '1', '--wait-for-subscribers')
        assert replay.wait(60) == 0, b.logs()
        time.sleep(2.0)  # the last blocks through the detector, the request to C
    finally:
        for host in (a, b, c):
            host.stop()
    elapsed = time.monotonic() - t0
    logs = a.logs() + b.logs() + c.logs()
    assert 'no subscriber for' not in logs, logs
    with BagReader(tmp_path / 'on_c') as bag:
        got = [(m.topic, bool(cast(Any, m.message).data), m.timestamp_ns) for m in bag.messages()]
    requests = [t for topic, v, t in got if topic == '/friction_modifier/request' and v]
    applied = [t for topic, v, t in got if topic == '/friction_modifier/state' and v]
    assert requests, (got, logs)
    assert applied and applied[0] >= requests[0], (got, logs)
    assert elapsed < 55.0, elapsed
