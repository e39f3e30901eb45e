"""The wire formats of squeal_ros: topic names, table layouts and the event record.

One home for every name and column that crosses a process boundary (a topic,
a bag, a JSON or CSV file), so that the nodes, the offline analysis, the
result bag and the command-line tools cannot drift apart. Imports nothing
of the package: the model, the detection library, the runtime cores and the
nodes all read it.

Tables (``squeal/predicted_tones``, ``squeal/detections``) are
``std_msgs/Float64MultiArray`` with a 2-D row-major layout: ``dim[0]``
labelled :data:`ROW_LABEL` (size n rows), ``dim[1]`` labelled with the
comma-joined column names (size m), ``data_offset`` 0, NaN where a value
does not apply. Zero rows when nothing is predicted or detected.
"""
from __future__ import annotations

import math
import re

__all__ = [
    'AUDIO_TOPIC', 'DETECTIONS_TOPIC', 'DETECTION_COLUMNS', 'EVENT_KEYS', 'EVENT_LEVEL_KEYS', 'FM_APPLY_SERVICE',
    'FM_STATE_TOPIC',
    'IMU_TOPIC', 'PREDICTED_COLUMNS', 'RADIUS_TOPIC', 'REQUEST_TOPIC', 'ROW_LABEL', 'SPEED_TOPIC', 'TONES_TOPIC',
    'absolute', 'column_label', 'mode_id', 'mode_label',
]

# --- topics and services ---------------------------------------------------------------------
# Names are relative, so that a node started in a namespace (``-r __ns:=/site1``) keeps every topic in
# it (``/site1/mic/audio``); in the root namespace they resolve to ``/mic/audio`` and so on. Bags store
# resolved (absolute) names: compare a bag's names with :func:`absolute` of these.
#: Microphone audio, std_msgs/Float32MultiArray, one mono block per message.
AUDIO_TOPIC = 'mic/audio'
#: Train speed, std_msgs/Float64, m/s.
SPEED_TOPIC = 'train/speed'
#: Curve radius, std_msgs/Float64, m (+inf: tangent track).
RADIUS_TOPIC = 'track/curve_radius'
#: Onboard yaw rate for the curvature estimator, sensor_msgs/Imu.
IMU_TOPIC = 'imu'
#: Friction modifier on the rail, std_msgs/Bool.
FM_STATE_TOPIC = 'friction_modifier/state'
#: Predicted squeal tones, std_msgs/Float64MultiArray table (:data:`PREDICTED_COLUMNS`).
TONES_TOPIC = 'squeal/predicted_tones'
#: Detected tones, std_msgs/Float64MultiArray table (:data:`DETECTION_COLUMNS`).
DETECTIONS_TOPIC = 'squeal/detections'
#: Friction-modifier request, std_msgs/Bool: True while requested, False on release or withdrawal.
REQUEST_TOPIC = 'friction_modifier/request'
#: Service a lubrication controller offers, std_srvs/Trigger.
FM_APPLY_SERVICE = 'friction_modifier/apply'


def absolute(name: str) -> str:
    """``name`` resolved in the root namespace: ``'mic/audio'`` and ``'/mic/audio'`` both give ``'/mic/audio'``."""
    return '/' + name.lstrip('/')


# --- tables ------------------------------------------------------------------------------------
#: Label of the row dimension of the tables.
ROW_LABEL = 'tone'
#: Columns of /squeal/predicted_tones: Hz, dB re 20 uPa, dB(A) re 20 uPa, dB re 1 pW, m/s, -, Hz
#: (NaN for a fundamental), rank (1 = most likely heard; a harmonic carries its fundamental's),
#: likelihood [0, 1], dominant (1.0 or 0.0), relative frequency uncertainty (half-width, -), the
#: wheel mode of the tone (:func:`mode_id`, NaN for none; a harmonic carries its fundamental's) and the
#: factor a site calibration applied to that mode's frequency (1.0: uncalibrated; the detector's
#: calibration learner divides it out, so that it learns against the model and not against itself).
PREDICTED_COLUMNS = ('frequency_hz', 'spl_db', 'spl_dba', 'lw_db', 'slip_velocity_m_s', 'loop_gain',
                     'harmonic_of_hz', 'rank', 'likelihood', 'dominant', 'relative_uncertainty', 'mode_id',
                     'calibration_ratio')
#: Columns of /squeal/detections: Hz, dB re 20 uPa (dBFS uncalibrated), dB, Hz or NaN, s on the node clock.
DETECTION_COLUMNS = ('frequency_hz', 'level_db', 'prominence_db', 'matched_frequency_hz', 'start_time_s')


_FAMILY_CODES = {'': 1, 'R': 2, 'C': 3}
_LABEL = re.compile(r'^\((\d{1,2}),(\d{1,2}|R|C)\)$')
_RIGID = re.compile(r'^rigid@(\d{1,4})Hz$')


def mode_id(label: str) -> float:
    """The number that stands for a wheel mode label in a table, NaN for a label it cannot carry.

    ``10000 family + 100 n + m`` with family 1 for an axial mode (n, m), 2 for a radial (n,R) and
    3 for a circumferential (n,C) one (m = 0), n and m up to 99: (4,0) is 10400, (2,R) 20200;
    ``40000 + f`` for a rigid mode labelled ``rigid@<f>Hz`` (f < 10000 Hz). :func:`mode_label` inverts it.
    """
    m = _LABEL.match(label or '')
    if m is not None:
        kind = m.group(2)
        family = _FAMILY_CODES.get(kind if kind in ('R', 'C') else '', 1)
        return float(10000 * family + 100 * int(m.group(1)) + (int(kind) if family == 1 else 0))
    r = _RIGID.match(label or '')
    return float(40000 + int(r.group(1))) if r is not None else math.nan


def mode_label(value: float) -> str:
    """The wheel mode label a :func:`mode_id` stands for ('' for NaN or a number that is none)."""
    if not math.isfinite(value) or value != int(value) or not 10000 <= value < 50000:
        return ''
    v = int(value)
    family, rest = divmod(v, 10000)
    if family == 4:
        return f'rigid@{rest}Hz'
    n, m = divmod(rest, 100)
    if family == 1:
        return f'({n},{m})'
    return f'({n},{"R" if family == 2 else "C"})' if m == 0 else ''


def column_label(columns: tuple[str, ...]) -> str:
    """The ``dim[1]`` label of a table with these columns."""
    return ','.join(columns)


# --- events ------------------------------------------------------------------------------------
#: Keys of one event in the JSON of squeal-detect and squeal-analyze and in the CSV, in this order:
#: s, s, 'squeal', 'flanging' or 'struck', Hz, dB, dB, [Hz], [Hz], Hz or null, label or null, harmonic number or null,
#: Hz or null, dB or null, s, Hz, Hz, frames; the source frequency and the match: Hz or null,
#: 'glide' / 'onboard' / 'doppler_window' / 'stationary' or null, note or null, m/s or null, rank or null,
#: % or null, confidence [0, 1] or null; then :data:`EVENT_LEVEL_KEYS`.
EVENT_KEYS = ('start_s', 'end_s', 'kind', 'frequency_hz', 'level_db', 'prominence_db', 'harmonics_hz',
              'partner_tones_hz', 'matched_frequency_hz', 'matched_label', 'matched_harmonic', 'frequency_error_hz',
              'level_difference_db', 'duration_s', 'frequency_min_hz', 'frequency_max_hz', 'n_frames',
              'source_frequency_hz', 'source_method', 'source_note', 'implied_speed_m_s', 'matched_rank',
              'frequency_error_percent', 'match_confidence',
              'lafmax_db', 'band_hz', 'band_leq_db', 'level_reference')
#: The last keys of an event, from the pass-by meter rather than the detector's event: LAFmax over
#: the event (dB), the one-third-octave band holding its frequency (nominal Hz) and that band's Leq
#: over the event (dB), and the reference of every level of the record ('dB re 20 uPa' or 'dBFS').
EVENT_LEVEL_KEYS = EVENT_KEYS[-4:]
