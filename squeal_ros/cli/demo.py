"""``squeal-demo``: the whole chain over DDS on the sample bag, next to its ground truth.

1. starts the nodes (``squeal-run --no-lubricator``, parameters ``config/nodes/demo_<mounting>.yaml``
   for the bag's mounting: ``demo_wayside.yaml``, the 24 kHz microphone at a wayside site with the
   curve radius from the bag, or ``demo_onboard.yaml``, the microphone at the wheel with the curve
   radius estimated from ``/imu`` by the curvature estimator, started with ``--with-curvature``);
2. starts ``squeal-record`` on the nodes' outputs;
3. replays the bag (default ``bags/wayside_curve``) through them with ``squeal-replay``: the node
   inputs the bag has (the friction-modifier state of a site comes from the recording, so the
   simulated lubricator is not started);
4. stops everything cleanly and prints, train by train, the ground truth next to what the nodes
   predicted, detected and requested;
5. runs the same bag offline (``squeal-analyze``) and writes the report picture.

Every process gets ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and the demo's own ``ROS_DOMAIN_ID``.
Exit codes: 0 every row agrees with the ground truth, 1 some do not (or a process failed), 2 the bag
is missing, unreadable or lacks the microphone and speed topics.
"""
from __future__ import annotations

import argparse
import math
import os
import signal
import subprocess
import sys
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from squeal_ros.cli.errors import check_output_dir
from squeal_ros.cli.report import (
    compare_with_truth,
    plot_report,
    tones_heard,
    truth_table,
    verdict,
    write_events,
    write_result_bag,
)
from squeal_ros.model import presets
from squeal_ros.nodes.messages import decode_table
from squeal_ros.runtime.analysis import AnalysisConfig, analyze_bag, checked_truth
from squeal_ros.validation import ParameterError, check_int, check_real
from squeal_ros.wire import (
    AUDIO_TOPIC,
    DETECTION_COLUMNS,
    DETECTIONS_TOPIC,
    FM_STATE_TOPIC,
    IMU_TOPIC,
    PREDICTED_COLUMNS,
    RADIUS_TOPIC,
    REQUEST_TOPIC,
    SPEED_TOPIC,
    TONES_TOPIC,
    absolute,
)

# The bag names of the nodes' topics (bags store absolute names; squeal_ros.wire holds the relative ones).
AUDIO, SPEED, RADIUS, FM_STATE, IMU, TONES, DETECTIONS, REQUEST = map(absolute, (
    AUDIO_TOPIC, SPEED_TOPIC, RADIUS_TOPIC, FM_STATE_TOPIC, IMU_TOPIC, TONES_TOPIC, DETECTIONS_TOPIC, REQUEST_TOPIC))


REPO = Path(__file__).resolve().parents[2]
LIVE_TOPICS = (TONES, DETECTIONS, REQUEST, SPEED,
               '/diagnostics')
#: Node inputs replayed when the bag has them; the first two are required.
PLAYED_TOPICS = (AUDIO, SPEED, RADIUS, FM_STATE, IMU)
REQUIRED_TOPICS = PLAYED_TOPICS[:2]


def inspect_bag(path: Path) -> tuple[list[str], dict, str]:
    """Played topics, ground truth and mounting of a demo bag.

    Raises:
        ParameterError: the bag is missing or unreadable, or lacks the microphone or speed topic.
    """
    import json

    from squeal_ros.bags.reader import BagError, BagReader

    try:
        with BagReader(path) as bag:
            topics = set(bag.topics)
            custom = bag.custom_data
    except BagError as err:
        raise ParameterError('--bag', str(path), 'a readable rosbag2 bag', err.problem) from None
    missing = [t for t in REQUIRED_TOPICS if t not in topics]
    if missing:
        raise ParameterError('--bag', str(path), 'a bag with the topics ' + ', '.join(REQUIRED_TOPICS),
                             'it has ' + ', '.join(sorted(topics)))
    problems: list[str] = []
    try:
        truth = checked_truth(json.loads(custom.get('squeal_ros.ground_truth', '{}')), problems) or {}
    except ValueError:
        truth, problems = {}, ['ground truth is not valid JSON']
    for problem in problems:
        print(f'squeal-demo: warning: {problem}', file=sys.stderr)
    mounting = custom.get('squeal_ros.mounting') or ('onboard' if IMU in topics else 'wayside')
    if mounting not in ('wayside', 'onboard'):
        mounting = 'wayside'
    return [t for t in PLAYED_TOPICS if t in topics], truth, mounting


def _start(args: list[str], env: dict, log: Path) -> subprocess.Popen:
    fh = open(log, 'w', encoding='utf-8')
    return subprocess.Popen([sys.executable, '-m', *args], env=env, stdout=fh, stderr=subprocess.STDOUT,
                            cwd=str(REPO), start_new_session=True)


def _stop(proc: subprocess.Popen, timeout: float = 10.0) -> int:
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(5)
    return proc.returncode


def live_summary(live_bag: Path, truth: dict, rate: float) -> tuple[list[dict], int]:
    """Per ground-truth event, what the live nodes published (bag time from the replayed speed)."""
    from squeal_ros.bags.reader import BagReader

    speed, tones, detections, requests = [], [], [], []
    with BagReader(live_bag) as r:
        for m in r.messages():
            t = m.timestamp_ns * 1e-9
            if m.topic == SPEED:
                speed.append((t, float(m.message.data)))
            elif m.topic == TONES:
                tones.append((t, decode_table(m.message)[1]))
            elif m.topic == DETECTIONS:
                detections.append((t, decode_table(m.message)[1]))
            elif m.topic == REQUEST:
                requests.append((t, bool(m.message.data)))
    if not speed:
        return [], 0
    # The first recorded speed sample is the bag's first: align wall time to bag time.
    t0 = speed[0][0]

    def bag_time(t: float) -> float:
        return (t - t0) * rate

    rising = [bag_time(t) for (t, v), prev in zip(requests, [(0, False)] + requests[:-1]) if v and not prev[1]]
    detected = [(bag_time(t), rows) for t, rows in detections]   # in bag time, once for every event
    out = []
    fcol = PREDICTED_COLUMNS.index('frequency_hz')
    hcol = PREDICTED_COLUMNS.index('harmonic_of_hz')
    mcol = DETECTION_COLUMNS.index('matched_frequency_hz')
    for ev in truth.get('events', []):
        a, b = ev['start_s'], ev['end_s']
        pred = [rows for t, rows in tones if bag_time(t) <= b]
        last = pred[-1] if pred else np.zeros((0, len(PREDICTED_COLUMNS)))
        fund = [row[fcol] for row in last if row.size and math.isnan(row[hcol])]
        det = [rows for t, rows in detected if a - 1.0 <= t <= b + 1.0]
        freqs = [float(row[0]) for rows in det for row in rows]
        matched = any(not math.isnan(row[mcol]) for rows in det for row in rows)
        emitted = ev.get('frequencies_hz', []) + ev.get('harmonics_hz', [])
        found = any(abs(f - e) <= 0.05 * e for f in freqs for e in emitted)
        out.append({'kind': ev['kind'], 'start_s': a, 'end_s': b, 'speed_m_s': ev.get('speed_m_s'),
                    'friction_modifier': ev.get('friction_modifier', False), 'emitted_hz': ev.get('frequencies_hz', []),
                    'predicted_fundamentals': len(fund),
                    # the offline table's rule on the same rows (compare_with_truth): the two compare
                    'detected_hz': tones_heard(detected, a, b),
                    'found': found if ev['kind'] == 'squeal_train' else None, 'matched': matched,
                    'flanging_detected': None, 'request': any(a <= t <= b + 5.0 for t in rising)})
    return out, len(rising)


def live_request_sequence(live_bag: Path, rate: float) -> list[tuple[float, bool]]:
    """The changes of the live request latch, (bag time s, requested), as the detector node published them.

    Bag time is aligned on the first replayed speed sample, as in :func:`live_summary`; the
    node's start-up False (no request yet) is not a change and is left out.
    """
    from squeal_ros.bags.reader import BagReader

    t0: float | None = None
    changes: list[tuple[float, bool]] = []
    state = False
    with BagReader(live_bag) as r:
        for m in r.messages():
            t = m.timestamp_ns * 1e-9
            if m.topic == SPEED and t0 is None:
                t0 = t
            elif m.topic == REQUEST and bool(m.message.data) != state:
                state = bool(m.message.data)
                changes.append((t, state))
    origin = t0 if t0 is not None else 0.0
    return [((t - origin) * rate, v) for t, v in changes]


def print_table(rows: list[dict], title: str) -> int:
    """Print the train-by-train table; return the number of rows that disagree with the truth."""
    print(title)
    print(truth_table(rows))
    return sum(not verdict(r) for r in rows)


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog='squeal-demo', description=__doc__.split('\n\n')[0])
    p.add_argument('--bag', type=Path, default=REPO / 'bags' / 'wayside_curve')
    p.add_argument('-o', '--output', type=Path, default=REPO / 'out' / 'demo')
    p.add_argument('--rate', type=float, default=2.0, help='replay speed factor (default 2)')
    p.add_argument('--domain-id', type=int, default=int(os.environ.get('SQUEAL_DEMO_DOMAIN_ID', '77')))
    args = p.parse_args(argv)
    try:
        check_real('--rate', args.rate, 0.0, 100.0, lo_open=True)
        # ROS 2 maps the domain ID onto UDP ports: 0-232 is the range that exists on Linux (0-101
        # the range that is safe everywhere; ROS 2 "The ROS_DOMAIN_ID" concept page).
        check_int('--domain-id', args.domain_id, 0, 232)
        check_output_dir('-o/--output', args.output)
        played, truth, mounting = inspect_bag(args.bag)
        out: Path = args.output
        out.mkdir(parents=True, exist_ok=True)
    except (ParameterError, OSError) as err:
        print(f'squeal-demo: error: {err}', file=sys.stderr)
        return 2
    env = dict(os.environ, ROS_DOMAIN_ID=str(args.domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               PYTHONUNBUFFERED='1')
    live = out / 'live_bag'
    if live.exists():
        import shutil
        shutil.rmtree(live)
    t_start = time.monotonic()
    print(f'squeal-demo: nodes on ROS_DOMAIN_ID={args.domain_id} (DDS on this machine only)')
    # Onboard: the curve radius is estimated from the yaw rate unless the bag also has it.
    curvature = ['--with-curvature'] if IMU in played and RADIUS not in played else []
    nodes = _start(['squeal_ros.nodes.run_all', '--no-lubricator', *curvature, '--ros-args', '--params-file',
                    str(presets.config_dir() / 'nodes' / f'demo_{mounting}.yaml')], env, out / 'nodes.log')
    recorder = _start(['squeal_ros.cli.record', '-o', str(live), *LIVE_TOPICS], env, out / 'record.log')
    code = 0
    try:
        time.sleep(3.0)  # imports and DDS discovery of the nodes and the recorder
        if nodes.poll() is not None:
            print(f'squeal-demo: the nodes did not start; see {out / "nodes.log"}', file=sys.stderr)
            return 1
        print(f'squeal-demo: replaying {args.bag.name} at {args.rate:g}x ...')
        replay = subprocess.run([sys.executable, '-m', 'squeal_ros.cli.replay', str(args.bag), '--rate',
                                 str(args.rate), '--topics', *played, '--delay', '2',
                                 '--wait-for-subscribers'], env=env, cwd=str(REPO), capture_output=True,
                                text=True, timeout=600)
        if replay.returncode != 0:
            print(replay.stdout + replay.stderr, file=sys.stderr)
            code = 1
        time.sleep(2.0)  # the last blocks through the detector and the recorder
    finally:
        _stop(recorder)
        _stop(nodes)
    rows, n_req = live_summary(live, truth, args.rate)
    print()
    bad = print_table(rows, f'live over DDS ({args.rate:g}x replay): ground truth next to the nodes\' outputs; '
                            f'{n_req} friction-modifier request(s)')
    # Offline: the same bag through the same libraries, and the report picture.
    result = analyze_bag(args.bag, AnalysisConfig())
    write_events(result, out)
    write_result_bag(result, out / 'result_bag')
    plot_report(result, out / 'report.png', title=f'{args.bag.name} (offline analysis)')
    offline = compare_with_truth(result)
    print()
    bad_offline = print_table(offline, 'offline (squeal-analyze) on the same bag')
    print()
    print(f'squeal-demo: done in {time.monotonic() - t_start:.0f} s; report: {out / "report.png"}; '
          f'events: {out / "events.csv"}; live outputs: {live}')
    if bad or bad_offline:
        print(f'squeal-demo: {bad} live and {bad_offline} offline rows disagree with the ground truth',
              file=sys.stderr)
        code = code or 1
    return code


if __name__ == '__main__':
    sys.exit(main())
