"""Outputs of an offline analysis: result bag, events.csv/json, report picture, ground-truth table.

No ROS imports (bags are written with ``rosbags``); matplotlib with the Agg backend.
"""
from __future__ import annotations

import csv
import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from squeal_ros.runtime.analysis import AnalysisResult, event_json
from squeal_ros.wire import (
    DETECTION_COLUMNS,
    DETECTIONS_TOPIC,
    EVENT_KEYS,
    PREDICTED_COLUMNS,
    REQUEST_TOPIC,
    ROW_LABEL,
    TONES_TOPIC,
    column_label,
)


def write_events(result: AnalysisResult, outdir: Path) -> tuple[Path, Path]:
    """events.json (the squeal-detect JSON) and events.csv, one row per event."""
    outdir.mkdir(parents=True, exist_ok=True)
    js = outdir / 'events.json'
    data = result.events_json()
    if result.truth is not None:
        data['ground_truth_comparison'] = compare_with_truth(result)
    js.write_text(json.dumps(data, indent=2) + '\n')
    cs = outdir / 'events.csv'
    with open(cs, 'w', newline='', encoding='utf-8') as fh:
        w = csv.writer(fh)
        w.writerow(EVENT_KEYS)
        for e in result.events:
            d = event_json(e)
            w.writerow([' '.join(f'{h:.1f}' for h in d[c]) if isinstance(d[c], list) else _cell(d[c])
                        for c in EVENT_KEYS])
    return js, cs


def _cell(x: Any) -> str:
    if x is None:
        return ''
    if isinstance(x, float):
        return f'{x:.3f}'
    return str(x)


def write_result_bag(result: AnalysisResult, path: Path, storage: str = 'mcap') -> Path:
    """The analysis as a bag on the nodes' topics (opens in Foxglove or any rosbag2 tool)."""
    from squeal_ros.bags import messages
    from squeal_ros.bags.qos import make_qos
    from squeal_ros.bags.writer import BagWriter

    start = result.start_ns
    with BagWriter(path, storage=storage, overwrite=True,
                   custom_data={'squeal_ros.source': result.source, 'squeal_ros.analysis': 'squeal-analyze'}) as bag:
        bag.add_topic(TONES_TOPIC, 'std_msgs/msg/Float64MultiArray', qos=[make_qos(transient_local=True, depth=1)])
        bag.add_topic(DETECTIONS_TOPIC, 'std_msgs/msg/Float64MultiArray')
        bag.add_topic(REQUEST_TOPIC, 'std_msgs/msg/Bool', qos=[make_qos(transient_local=True, depth=1)])
        items = []
        for t, rows in result.predictions:
            items.append((t, 0, TONES_TOPIC, messages.float64_multi_array(
                np.asarray(rows).reshape(-1, len(PREDICTED_COLUMNS)), (ROW_LABEL, column_label(PREDICTED_COLUMNS)))))
        for t, rows in result.detections:
            items.append((t, 1, DETECTIONS_TOPIC, messages.float64_multi_array(
                np.asarray(rows).reshape(-1, len(DETECTION_COLUMNS)), (ROW_LABEL, column_label(DETECTION_COLUMNS)))))
        items.append((0.0, 2, REQUEST_TOPIC, messages.boolean(False)))
        for c in result.request_changes:   # the latch as the detector node publishes it: requests and releases
            items.append((c.time_s, 2, REQUEST_TOPIC, messages.boolean(c.requested)))
        items.sort(key=lambda x: (x[0], x[1]))
        for t, _, topic, msg in items:
            bag.write_message(topic, start + int(round(max(t, 0.0) * 1e9)), msg)
    return path


def compare_with_truth(result: AnalysisResult) -> list[dict[str, Any]]:
    """Per ground-truth event: what the analysis found in its time span.

    A squeal train counts as found when a squeal event overlaps its span and
    has a frequency within 5 % of an emitted tone (Doppler included), and as
    matched when that event also matched a predicted tone. A request counts
    for the train when it falls within its span (plus 5 s of decision delay).
    """
    out = []
    for t in (result.truth or {}).get('events', []):
        a, b = t['start_s'], t['end_s']
        overlapping = [e for e in result.events if e.end_s >= a and e.start_s <= b]
        squeal = [e for e in overlapping if e.kind == 'squeal']
        emitted = t.get('frequencies_hz', []) + t.get('harmonics_hz', [])
        near = [e for e in squeal if any(abs(e.frequency_hz - f) <= 0.05 * f for f in emitted)]
        requests = [r for r in result.requests if a <= r.time_s <= b + 5.0]
        preds = [rows for tt, rows in result.predictions if tt <= b]
        pred_rows = preds[-1] if preds else np.zeros((0, len(PREDICTED_COLUMNS)))
        fund = [float(r[0]) for r in np.asarray(pred_rows).reshape(-1, len(PREDICTED_COLUMNS))
                if math.isnan(r[PREDICTED_COLUMNS.index('harmonic_of_hz')])]
        out.append({
            'kind': t['kind'], 'start_s': a, 'end_s': b, 'speed_m_s': t.get('speed_m_s'),
            'friction_modifier': t.get('friction_modifier', False),
            'emitted_hz': t.get('frequencies_hz', []),
            'predicted_fundamentals': len(fund),
            'detected_hz': sorted({round(e.frequency_hz, 1) for e in near or squeal}),
            'found': bool(near) if t['kind'] == 'squeal_train' else None,
            'matched': any(e.matched_frequency_hz is not None for e in near) if t['kind'] == 'squeal_train'
            else any(e.matched_frequency_hz is not None for e in squeal),
            'flanging_detected': any(e.kind == 'flanging' for e in overlapping),
            'request': bool(requests),
        })
    return out


def verdict(row: dict[str, Any]) -> bool:
    """Whether one row of the comparison agrees with its ground-truth event.

    A squeal train must be found and matched; a quiet train (friction modifier on), the flanging
    and the bell must never give a matched squeal nor a request; flanging must also be detected
    where that was checked (``flanging_detected`` None: not checked, as for live detections).
    """
    kind = row['kind']
    if kind == 'squeal_train':
        return bool(row['found'] and row['matched'])
    quiet = not row['matched'] and not row['request']
    if kind == 'flanging':
        return quiet and row.get('flanging_detected') is not False
    return quiet


def truth_table(rows: Sequence[dict[str, Any]]) -> str:
    """The summary table of ``make demo`` and ``squeal-analyze``: truth next to what was found."""
    head = (f'{"#":>2} {"truth":>13} {"time [s]":>11} {"V [m/s]":>7} {"FM":>3} {"emitted [Hz]":>16} '
            f'{"pred.":>5} {"detected [Hz]":>22} {"matched":>7} {"request":>7} {"verdict":>8}')
    lines = [head, '-' * len(head)]
    for i, r in enumerate(rows):
        emitted = ' '.join(f'{f:.0f}' for f in r['emitted_hz'][:3]) or '-'
        detected = ' '.join(f'{f:.0f}' for f in r['detected_hz'][:4]) or '-'
        v = '-' if not r.get('speed_m_s') else f'{r["speed_m_s"]:.1f}'
        lines.append(f'{i + 1:>2} {r["kind"]:>13} {r["start_s"]:5.1f}-{r["end_s"]:5.1f} {v:>7} '
                     f'{"yes" if r["friction_modifier"] else "no":>3} {emitted:>16} {r["predicted_fundamentals"]:>5} '
                     f'{detected:>22} {"yes" if r["matched"] else "no":>7} {"yes" if r["request"] else "no":>7} '
                     f'{"ok" if verdict(r) else "MISS":>8}')
    return '\n'.join(lines)


def plot_report(result: AnalysisResult, path: Path, title: str = '') -> Path:
    """Spectrogram with predicted tone lines, detections and requests; speed and radius; event table."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(15, 10))
    gs = fig.add_gridspec(3, 1, height_ratios=[3.0, 1.0, 1.6], hspace=0.35)
    ax = fig.add_subplot(gs[0])
    dur = max(result.duration_s, 1e-3)
    if result.spectrogram_db is not None:
        db = result.spectrogram_db
        vmax = np.nanmax(db[np.isfinite(db)]) if np.isfinite(db).any() else 100.0
        ax.pcolormesh(result.spectrogram_times_s, result.spectrogram_freqs_hz, db.T, shading='auto',
                      cmap='Greys', vmin=vmax - 60.0, vmax=vmax)
    col = {c: i for i, c in enumerate(PREDICTED_COLUMNS)}
    for k, (t, rows) in enumerate(result.predictions):
        t_end = result.predictions[k + 1][0] if k + 1 < len(result.predictions) else dur
        for r in np.asarray(rows).reshape(-1, len(PREDICTED_COLUMNS)):
            harmonic = not math.isnan(r[col['harmonic_of_hz']])
            ax.plot([t, t_end], [r[0], r[0]], color='tab:blue', lw=0.6 if harmonic else 1.2,
                    ls=':' if harmonic else '--', alpha=0.8)
    for e in result.events:
        color = 'tab:orange' if e.kind == 'flanging' else ('tab:red' if e.matched_frequency_hz else 'tab:purple')
        ax.plot([e.start_s, e.end_s], [e.frequency_hz, e.frequency_hz], color=color, lw=3, alpha=0.8)
    for r in result.requests:
        ax.axvline(r.time_s, color='tab:green', lw=2)
        ax.annotate('FM request', (r.time_s, 9000), color='tab:green', fontsize=8, rotation=90, va='top')
    ax.set_yscale('log')
    ax.set_ylim(100, 10000)
    ax.set_xlim(0, dur)
    ax.set_ylabel('frequency [Hz]')
    ax.set_title((title or result.source) + ': spectrogram (dB re 20 uPa per bin); dashed blue: predicted '
                 'tones; red: matched squeal; purple: unmatched tone; orange: flanging; green: requests',
                 fontsize=9)
    ax2 = fig.add_subplot(gs[1], sharex=ax)
    if result.speed:
        t, v = zip(*result.speed)
        ax2.step(t, v, where='post', color='tab:blue', label='speed [m/s]')
    ax2.set_ylabel('speed [m/s]')
    ax3 = ax2.twinx()
    if result.radius:
        t, r = zip(*result.radius)
        rr = np.array(r, float)
        ax3.step(t, np.where(np.isfinite(rr), rr, np.nan), where='post', color='tab:brown', label='radius [m]')
    ax3.set_ylabel('curve radius [m]')
    if result.radius and np.isfinite(np.array([r for _, r in result.radius], float)).any():
        ax3.set_yscale('log')
    ax2.set_xlabel('time [s]')
    ax2.grid(True, alpha=0.3)
    ax4 = fig.add_subplot(gs[2])
    ax4.axis('off')
    rows = []
    for e in result.events:
        if e.end_s - e.start_s < 0.5 and e.matched_frequency_hz is None:
            continue  # fragments: in events.csv, not in the picture
        rows.append([f'{e.start_s:.1f}', f'{e.end_s:.1f}', e.kind, f'{e.frequency_hz:.0f}', f'{e.level_db:.1f}',
                     '' if e.matched_frequency_hz is None else f'{e.matched_frequency_hz:.0f}'])
    rows = rows[:18]
    if rows:
        table = ax4.table(cellText=rows, colLabels=['start [s]', 'end [s]', 'kind', 'f [Hz]',
                                                    f'level [{result.level_reference}]', 'matched [Hz]'],
                          loc='upper center', cellLoc='center')
        table.auto_set_font_size(False)
        table.set_fontsize(7)
        table.scale(1.0, 1.1)
    ax4.set_title(f'events ({len(result.events)} in events.csv; fragments under 0.5 s left out here)',
                  fontsize=9)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
