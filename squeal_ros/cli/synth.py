"""``squeal-synth``: write a deterministic synthetic recording as a rosbag2 bag.

Usage::

    squeal-synth SITE [-o BAG] [--storage mcap|sqlite3] [--start-time-ns NS]

SITE is a site file (``config/synth/*.yaml``) or its name (``wayside_curve``,
``onboard_run``). The bag holds the topics of the nodes' interface:

- ``/mic/audio`` std_msgs/Float32MultiArray: one block of ``block_s`` per message, Pa;
- ``/train/speed`` std_msgs/Float64, m/s;
- ``/track/curve_radius`` std_msgs/Float64, m (wayside: the site's curve radius);
- ``/imu`` sensor_msgs/Imu (onboard): angular_velocity.z = yaw rate, rad/s;
- ``/friction_modifier/state`` std_msgs/Bool (wayside): true while the modifier is on the rail.

The ground truth (event times, kinds, frequencies) is stored twice: as
``ground_truth.json`` inside the bag directory and in ``metadata.yaml``
``custom_data`` (key ``squeal_ros.ground_truth``, the same JSON). The audio
sample rate is in ``custom_data`` as ``squeal_ros.sample_rate_hz``.
"""
from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import yaml

from squeal_ros.bags import messages
from squeal_ros.bags.qos import make_qos
from squeal_ros.bags.writer import BagWriter
from squeal_ros.cli.errors import check_output_dir, check_text_file
from squeal_ros.cli.synthesis import Recording, synthesise
from squeal_ros.validation import ParameterError
from squeal_ros.wire import (
    AUDIO_TOPIC,
    DETECTIONS_TOPIC,
    FM_STATE_TOPIC,
    IMU_TOPIC,
    RADIUS_TOPIC,
    REQUEST_TOPIC,
    SPEED_TOPIC,
    TONES_TOPIC,
    absolute,
)

#: 2026-01-01T00:00:00Z, the default start time of synthetic bags (deterministic files).
DEFAULT_START_NS = 1_767_225_600_000_000_000
TRUTH_FILE = 'ground_truth.json'
TRUTH_KEY = 'squeal_ros.ground_truth'
RATE_KEY = 'squeal_ros.sample_rate_hz'

# The bag names of the nodes' topics (bags store absolute names; squeal_ros.wire holds the relative ones).
AUDIO, SPEED, RADIUS, FM_STATE, IMU, TONES, DETECTIONS, REQUEST = map(absolute, (
    AUDIO_TOPIC, SPEED_TOPIC, RADIUS_TOPIC, FM_STATE_TOPIC, IMU_TOPIC, TONES_TOPIC, DETECTIONS_TOPIC, REQUEST_TOPIC))



def write_recording(rec: Recording, path: Path, storage: str = 'mcap', start_ns: int = DEFAULT_START_NS,
                    overwrite: bool = False) -> Path:
    """Write ``rec`` as a bag at ``path``; returns the bag directory."""
    truth = json.dumps(rec.truth_json(), sort_keys=True)
    custom = {TRUTH_KEY: truth, RATE_KEY: f'{rec.sample_rate_hz:g}', 'squeal_ros.mounting': rec.mounting}
    block = int(round(rec.block_s * rec.sample_rate_hz))
    fm_on = _fm_state(rec)
    with BagWriter(path, storage=storage, custom_data=custom, overwrite=overwrite, meta_topic=True) as bag:
        bag.add_topic(AUDIO, 'std_msgs/msg/Float32MultiArray', qos=[make_qos(reliable=False)])
        bag.add_topic(SPEED, 'std_msgs/msg/Float64')
        if rec.mounting == 'wayside':
            bag.add_topic(RADIUS, 'std_msgs/msg/Float64')
            bag.add_topic(FM_STATE, 'std_msgs/msg/Bool',
                          qos=[make_qos(transient_local=True, depth=1)])
        else:
            bag.add_topic(IMU, 'sensor_msgs/msg/Imu')
        items: list[tuple[int, int, str, Any]] = []  # (time, order, topic, message) merged in time order
        for k in range(rec.audio_pa.size // block):
            # Stamp at the end of the block: a microphone driver publishes a block once it is complete.
            t_ns = start_ns + int(round((k + 1) * block / rec.sample_rate_hz * 1e9))
            items.append((t_ns, 0, AUDIO, rec.audio_pa[k * block:(k + 1) * block]))
        dt_ns = 1e9 / rec.signal_rate_hz
        for i in range(rec.speed_m_s.size):
            t_ns = start_ns + int(round(i * dt_ns))
            items.append((t_ns, 1, SPEED, float(rec.speed_m_s[i])))
            if rec.mounting == 'wayside':
                items.append((t_ns, 2, RADIUS, float(rec.radius_m[i])))
            else:
                items.append((t_ns, 2, IMU, float(rec.yaw_rate_rad_s[i])))
        for t_s, state in fm_on:
            items.append((start_ns + int(round(t_s * 1e9)), 3, FM_STATE, state))
        items.sort(key=lambda x: (x[0], x[1]))
        for t_ns, _, topic, value in items:
            if topic == AUDIO:
                msg = messages.float32_multi_array(value)
            elif topic == IMU:
                msg = messages.imu(t_ns, 'imu_link', (0.0, 0.0, value), (0.0, 0.0, 9.80665))
            elif topic == FM_STATE:
                msg = messages.boolean(value)
            else:
                msg = messages.float64(value)
            bag.write_message(topic, t_ns, msg)
    (Path(path) / TRUTH_FILE).write_text(json.dumps(rec.truth_json(), indent=2, sort_keys=True) + '\n')
    return Path(path)


def _fm_state(rec: Recording) -> list[tuple[float, bool]]:
    """Friction-modifier state changes of a wayside recording: on for the trains that had it."""
    if rec.mounting != 'wayside':
        return []
    out = [(0.0, False)]
    for e in rec.truth:
        if e.friction_modifier:
            out += [(max(e.start_s - 1.0, 0.0), True), (e.end_s + 1.0, False)]
    return out


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog='squeal-synth', description=__doc__.split('\n\n')[0])
    p.add_argument('site', help='site file (config/synth/*.yaml) or its name')
    p.add_argument('-o', '--output', type=Path, help='bag directory (default: bags/<site name>)')
    p.add_argument('--storage', choices=('mcap', 'sqlite3'), default='mcap')
    p.add_argument('--start-time-ns', type=int, default=DEFAULT_START_NS,
                   help='bag time of the first sample, ns since the epoch')
    p.add_argument('--overwrite', action='store_true', help='replace an existing bag')
    args = p.parse_args(argv)
    try:
        check_text_file('site', args.site)
        check_output_dir('-o/--output', args.output)   # before the synthesis is spent
        try:
            rec = synthesise(args.site)
        except yaml.YAMLError as exc:
            raise ParameterError('site', args.site, 'a valid YAML file', ' '.join(str(exc).split())) from None
        out = args.output or Path('bags') / rec.name
        write_recording(rec, out, args.storage, args.start_time_ns, args.overwrite)
    except (ParameterError, OSError) as exc:
        print(f'squeal-synth: error: {exc}', file=sys.stderr)
        return 2
    size = sum(f.stat().st_size for f in out.iterdir())
    squeal = sum(1 for e in rec.truth if e.kind == 'squeal_train')
    print(f'{out}: {rec.duration_s:.0f} s at {rec.sample_rate_hz:g} Hz, {len(rec.truth)} events '
          f'({squeal} squealing), {size / 1e6:.1f} MB')
    return 0


if __name__ == '__main__':
    sys.exit(main())
