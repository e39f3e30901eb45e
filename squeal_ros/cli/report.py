"""Outputs of an offline analysis: result bag, events.csv/json, report picture, ground-truth table.

No ROS imports (bags are written with ``rosbags``); matplotlib with the Agg backend.
"""
from __future__ import annotations

import csv
import json
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from squeal_ros.detection.passby import TONE_GROUP_FRACTION, flanging_text, summary_csv_rows
from squeal_ros.runtime.analysis import AnalysisResult
from squeal_ros.runtime.recording import event_json
from squeal_ros.wire import (
    DETECTION_COLUMNS,
    DETECTIONS_TOPIC,
    EVENT_KEYS,
    PREDICTED_COLUMNS,
    REQUEST_TOPIC,
    ROW_LABEL,
    TONES_TOPIC,
    absolute,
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
    levels = result.event_levels or [None] * len(result.events)
    with open(cs, 'w', newline='', encoding='utf-8') as fh:
        w = csv.writer(fh)
        w.writerow(EVENT_KEYS)
        for e, lv in zip(result.events, levels):
            d = event_json(e, lv, result.level_reference)
            w.writerow([' '.join(f'{h:.1f}' for h in d[c]) if isinstance(d[c], list) else _cell(d[c])
                        for c in EVENT_KEYS])
    return js, cs


def write_summary_csv(result: AnalysisResult, path: Path) -> Path:
    """One row per pass-by summary (the recording, then each train): the squeal-detect --csv columns."""
    with open(path, 'w', newline='', encoding='utf-8') as fh:
        csv.writer(fh).writerows(summary_csv_rows(result.summaries))
    return path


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
    from squeal_ros.bags.types import squeal_typestore
    from squeal_ros.bags.writer import BagWriter

    ts = squeal_typestore()   # the types of these topics only, not rosbags' whole Jazzy store

    # bags store resolved names, as ros2 bag record does
    tones_topic, detections_topic, request_topic = map(absolute, (TONES_TOPIC, DETECTIONS_TOPIC, REQUEST_TOPIC))
    start = result.start_ns
    with BagWriter(path, storage=storage, overwrite=True, typestore=ts,
                   custom_data={'squeal_ros.source': result.source, 'squeal_ros.analysis': 'squeal-analyze'}) as bag:
        bag.add_topic(tones_topic, 'std_msgs/msg/Float64MultiArray', qos=[make_qos(transient_local=True, depth=1)])
        bag.add_topic(detections_topic, 'std_msgs/msg/Float64MultiArray')
        bag.add_topic(request_topic, 'std_msgs/msg/Bool', qos=[make_qos(transient_local=True, depth=1)])
        items = []
        for t, rows in result.predictions:
            items.append((t, 0, tones_topic, messages.float64_multi_array(
                np.asarray(rows).reshape(-1, len(PREDICTED_COLUMNS)), (ROW_LABEL, column_label(PREDICTED_COLUMNS)), ts)))
        for t, rows in result.detections:
            items.append((t, 1, detections_topic, messages.float64_multi_array(
                np.asarray(rows).reshape(-1, len(DETECTION_COLUMNS)), (ROW_LABEL, column_label(DETECTION_COLUMNS)), ts)))
        items.append((0.0, 2, request_topic, messages.boolean(False, ts)))
        for c in result.request_changes:   # the latch as the detector node publishes it: requests and releases
            items.append((c.time_s, 2, request_topic, messages.boolean(c.requested, ts)))
        items.sort(key=lambda x: (x[0], x[1]))
        for t, _, topic, msg in items:
            bag.write_message(topic, start + int(round(max(t, 0.0) * 1e9)), msg)
    return path


def tones_heard(detections: Sequence[tuple[float, NDArray]], start_s: float, end_s: float,
                rel: float = TONE_GROUP_FRACTION) -> list[float]:
    """The tones of the detection rows (``/squeal/detections``, :data:`DETECTION_COLUMNS`) stamped in
    [start_s - 1 s, end_s + 1 s], loudest first: the rows' frequencies chained within ``rel`` (the
    pass-by summary's grouping of tones, :data:`~squeal_ros.detection.passby.TONE_GROUP_FRACTION`) are
    one tone, given as their median frequency, Hz, and ranked by their summed power (a tone heard
    long and loud first). Live (the recorded topic) and offline (the same rows from the same
    DetectorCore) go through this one rule, so their tables compare row for row."""
    f_col, l_col = DETECTION_COLUMNS.index('frequency_hz'), DETECTION_COLUMNS.index('level_db')
    rows = [r for t, r in detections if start_s - 1.0 <= t <= end_s + 1.0 and r.size]
    if not rows:
        return []
    table = np.vstack([np.asarray(r, dtype=np.float64).reshape(-1, len(DETECTION_COLUMNS)) for r in rows])
    table = table[np.isfinite(table[:, f_col])]
    order = np.argsort(table[:, f_col], kind='stable')
    f, level = table[order, f_col], table[order, l_col]
    cuts = np.flatnonzero(f[1:] > f[:-1] * (1.0 + rel)) + 1
    power = np.where(np.isfinite(level), 10.0 ** (level / 10.0), 0.0)
    tones = [(float(np.sum(p)), float(np.median(g))) for g, p in zip(np.split(f, cuts), np.split(power, cuts))]
    return [freq for _, freq in sorted(tones, key=lambda x: -x[0])]


def compare_with_truth(result: AnalysisResult) -> list[dict[str, Any]]:
    """Per ground-truth event: what the analysis found in its time span.

    A squeal train counts as found when a squeal event overlaps its span and
    has a frequency within 5 % of an emitted tone (Doppler included), and as
    matched when that event also matched a predicted tone. A request counts
    for the train when it falls within its span (plus 5 s of decision delay).
    The detected tones are :func:`tones_heard` of the detection rows, as the
    live table of ``make demo`` takes them from the recorded topic.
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
            'detected_hz': tones_heard(result.detections, a, b),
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


#: Events listed in the report picture (the longest; the rest are in events.csv).
REPORT_TABLE_ROWS = 12
#: Spectrogram columns drawn in the report picture at most.
REPORT_COLUMNS = 1200


def _held(series: Sequence[tuple[float, float]], end_s: float) -> tuple[list[float], list[float]]:
    """Times, s, and values of a step trace, its last value held to ``end_s``: a value the input
    gives once (a curve radius set at the start) is the value until the next one, and a trace of
    one sample draws as a line, not as an invisible point."""
    t = [float(a) for a, _ in series]
    v = [float(b) for _, b in series]
    if t and end_s > t[-1]:
        t.append(end_s)
        v.append(v[-1])
    return t, v


def _no_properties(_artist: Any) -> str:
    return ''


#: The colours of both pictures (``report.png`` and ``squeal-detect --plot``): one meaning each.
COLOURS = {'matched': 'tab:red', 'unmatched': 'tab:purple', 'struck': 'tab:brown', 'flanging': 'tab:orange',
           'predicted': 'tab:blue', 'request': 'tab:green', 'peaks': 'tab:cyan'}


def event_colour(kind: str, matched: bool) -> str:
    """The colour of an event of ``kind`` ('squeal', 'struck', 'flanging'), matched or not."""
    if kind in ('struck', 'flanging'):
        return COLOURS[kind]
    return COLOURS['matched' if matched else 'unmatched']


def import_matplotlib() -> None:
    """Import the matplotlib modules the report draws with (the figure and the Agg canvas; no pyplot),
    without the property lists matplotlib writes into the docstrings of its artists while it loads.

    For every Artist class it defines, matplotlib lists all settable properties into the docstring
    of the class's ``set()`` and of the plotting methods (:func:`matplotlib.artist.kwdoc`): 0.1 s of
    the 0.3 s import, for help texts a picture written to a file never shows. While the modules load,
    ``kwdoc`` gives an empty list; it is restored after (later calls give the full list). Nothing
    changes when matplotlib is already loaded or has no ``kwdoc``.
    """
    if 'matplotlib.figure' in sys.modules:
        return
    import matplotlib.artist as artist
    kwdoc = getattr(artist, 'kwdoc', None)
    if kwdoc is not None:
        setattr(artist, 'kwdoc', _no_properties)   # noqa: B010 - a module attribute matplotlib calls by name
    try:
        import matplotlib.backends.backend_agg  # noqa: F401 - the canvas savefig uses
        import matplotlib.figure  # noqa: F401
    finally:
        if kwdoc is not None:
            setattr(artist, 'kwdoc', kwdoc)   # noqa: B010


def new_figure(size_in: tuple[float, float]) -> Any:
    """A matplotlib Figure of ``size_in`` inches, without pyplot: no global figure manager and no
    backend switched for a program that imports this module (savefig writes through Agg)."""
    import_matplotlib()
    from matplotlib.figure import Figure
    return Figure(figsize=size_in)


def plot_report(result: AnalysisResult, path: Path, title: str = '') -> Path:
    """Report picture: spectrogram with predicted and detected tones and requests (colour bar in the
    level reference); speed and radius where the input has them; one-third-octave Leq spectrum of the
    recording and its trains; the longest events ("and N more" in events.csv)."""
    import_matplotlib()
    from matplotlib import rc_context

    # Unhinted glyphs: the text (some 300 labels and cells) draws in 10 % less time of the whole
    # picture, as legible at these sizes.
    with rc_context({'text.hinting': 'no_hinting'}):
        return _plot_report(result, path, title)


def _plot_report(result: AnalysisResult, path: Path, title: str) -> Path:
    from matplotlib.lines import Line2D
    from matplotlib.ticker import FuncFormatter

    # Log axes labelled 100, 1000, 10000 (plain numbers: no mathtext layout of 10^n per label).
    plain = FuncFormatter(lambda v, _pos: f'{v:g}')

    ref = result.level_reference
    has_traces = bool(result.speed) or bool(result.radius)
    fig = new_figure((15, 11 if has_traces else 9.5))
    ratios = [3.0, 1.0, 1.9] if has_traces else [3.0, 1.9]
    gs = fig.add_gridspec(len(ratios), 2, height_ratios=ratios, width_ratios=[1.0, 1.25],
                          hspace=0.42 if has_traces else 0.3,
                          wspace=0.12, left=0.06, right=0.93, top=0.95, bottom=0.05)
    ax = fig.add_subplot(gs[0, :])
    dur = max(result.duration_s, 1e-3)
    f_top = min(10000.0, result.sample_rate_hz / 2.0)
    # Limits first: with autoscaling off, adding a line does not recompute the data limits of all
    # the others (axvline reads the limits: 20 ms a call with a hundred lines drawn before it).
    ax.set_yscale('log')
    ax.yaxis.set_major_formatter(plain)
    ax.set_ylim(100, f_top)
    ax.set_xlim(0, dur)
    spectrogram = None
    if (result.spectrogram_db is not None and result.spectrogram_times_s is not None
            and result.spectrogram_freqs_hz is not None):
        db, times = result.spectrogram_db, result.spectrogram_times_s
        # At most REPORT_COLUMNS columns (max over neighbours): a picture 1500 pixels wide shows no more,
        # and matplotlib's memory grows with the quads drawn.
        step = max(1, math.ceil(db.shape[0] / REPORT_COLUMNS))
        if step > 1:
            n = db.shape[0] // step * step
            db, times = db[:n].reshape(-1, step, db.shape[1]).max(axis=1), times[:n:step]
        # Without a finite level (digital silence) the scale still reads in its reference: full
        # scale at the top for dBFS, 100 dB re 20 uPa otherwise.
        vmax = (float(np.max(db[np.isfinite(db)])) if np.isfinite(db).any()
                else 0.0 if 'FS' in ref else 100.0)
        from matplotlib import colormaps
        from matplotlib.cm import ScalarMappable
        from matplotlib.colors import Normalize
        shade = ScalarMappable(Normalize(vmax - 60.0, vmax), colormaps['Greys'])
        fig.colorbar(shade, ax=ax, pad=0.01, fraction=0.03, label=f'narrowband level (FFT bin) [{ref}]')
        spectrogram = (times, result.spectrogram_freqs_hz, db, shade)
    _draw_tone_lines(ax, result.predictions, result.events, dur, result.episode_gap_s + result.hop_s,
                     0.5 * result.hop_s)
    for r in result.requests:
        ax.axvline(r.time_s, color=COLOURS['request'], lw=2)
    if spectrogram is not None:
        _draw_spectrogram(ax, *spectrogram)
    ax.set_ylabel('frequency [Hz]')
    ax.set_xlabel('time [s]')
    # The key to what the picture shows, nothing else (an entry without its mark reads as a mark missed).
    squeal = [e for e in result.events if e.kind == 'squeal']
    kinds = {e.kind for e in result.events}
    shown = [h for drawn, h in (
        (any(np.asarray(rows).size for _, rows in result.predictions),
         Line2D([], [], color=COLOURS['predicted'], ls='--', label='predicted tone (dotted: harmonic)')),
        (any(e.matched_frequency_hz for e in squeal),
         Line2D([], [], color=COLOURS['matched'], lw=3, label='matched squeal')),
        (any(not e.matched_frequency_hz for e in squeal),
         Line2D([], [], color=COLOURS['unmatched'], lw=3, label='unmatched squeal')),
        ('struck' in kinds, Line2D([], [], color=COLOURS['struck'], lw=3, label='struck tone (bell)')),
        ('flanging' in kinds, Line2D([], [], color=COLOURS['flanging'], lw=3, label='flanging')),
        (bool(result.requests),
         Line2D([], [], color=COLOURS['request'], lw=2, label='friction-modifier request'))) if drawn]
    if shown:
        ax.legend(handles=shown, loc='upper center', bbox_to_anchor=(0.5, 1.075), ncol=6, fontsize=8, frameon=False)
    ax.set_title(title or result.source, fontsize=10, loc='left', pad=22, y=1.0)
    row = 1
    if has_traces:
        ax2 = fig.add_subplot(gs[1, :], sharex=ax)
        if result.speed:
            t, v = _held(result.speed, dur)
            ax2.step(t, v, where='post', color='tab:blue')
            ax2.set_ylabel('speed [m/s]', color='tab:blue')
        else:
            ax2.set_yticks([])
        if result.radius:
            ax3 = ax2.twinx()
            tr, radii = _held(result.radius, dur)
            rr = np.array(radii, float)
            ax3.step(tr, np.where(np.isfinite(rr), rr, np.nan), where='post', color='tab:brown')
            ax3.set_ylabel('curve radius [m]', color='tab:brown')
            if np.isfinite(rr).any():
                from matplotlib.ticker import NullFormatter
                ax3.set_yscale('log')
                ax3.yaxis.set_major_formatter(plain)
                ax3.yaxis.set_minor_formatter(NullFormatter())   # minor labels of a log axis pile up
        ax2.set_xlabel('time [s]')
        ax2.grid(True, alpha=0.3)
        row = 2
    _plot_bands(fig.add_subplot(gs[row, 0]), result)
    _plot_event_table(fig.add_subplot(gs[row, 1]), result)
    # zlib level 3: written in half the time of the default level 6, within 1 % of its size.
    png: dict[str, Any] = {'pil_kwargs': {'compress_level': 3}} if Path(path).suffix.lower() == '.png' else {}
    fig.savefig(path, dpi=100, **png)
    return path


def _draw_tone_lines(ax: Any, predictions: Sequence[tuple[float, NDArray]], events: Sequence[Any],
                     end_s: float, gap_s: float, half_frame_s: float) -> None:
    """Predicted tones (dashed; harmonics dotted) from each prediction to the next (the last to
    ``end_s``), then the events: a squeal event along its dominant tone's detections
    (:meth:`~squeal_ros.detection.tracking.Event.tone_path` with ``gap_s`` and ``half_frame_s``, s;
    red matched, purple unmatched; a struck tone likewise, brown), a flanging event over its span at
    its centroid (orange).

    Drawn as line collections: a Line2D costs 0.3 ms to make, thousands of them for an onboard run
    whose predictions change with the speed; the collections draw the same pixels (the caps and
    dashes of the lines' styles, in the same order).
    """
    from matplotlib.collections import LineCollection

    col = PREDICTED_COLUMNS.index('harmonic_of_hz')
    fundamentals: list[list[tuple[float, float]]] = []
    harmonics: list[list[tuple[float, float]]] = []
    for k, (t, rows) in enumerate(predictions):
        t_end = predictions[k + 1][0] if k + 1 < len(predictions) else end_s
        for r in np.asarray(rows).reshape(-1, len(PREDICTED_COLUMNS)):
            (fundamentals if math.isnan(r[col]) else harmonics).append([(t, r[0]), (t_end, r[0])])
    for segments, lw, ls in ((fundamentals, 1.2, '--'), (harmonics, 0.6, ':')):
        if segments:   # one colour and alpha: the order of overlapping lines does not show
            ax.add_collection(LineCollection(segments, colors=COLOURS['predicted'], linewidths=lw, linestyles=ls, alpha=0.8,
                                             capstyle='butt', zorder=2), autolim=False)
    if events:
        paths, colors = [], []
        for e in events:
            color = event_colour(e.kind, bool(e.matched_frequency_hz))
            runs = (e.tone_path(gap_s, half_frame_s) if e.kind in ('squeal', 'struck')
                    else [((e.start_s, e.end_s), (e.frequency_hz, e.frequency_hz))])
            for run_t, run_f in runs:
                paths.append(list(zip(run_t, run_f)))
                colors.append(color)
        ax.add_collection(LineCollection(paths, colors=colors, linewidths=3, alpha=0.8, capstyle='projecting',
                                         zorder=2), autolim=False)


def _draw_spectrogram(ax: Any, times: NDArray, freqs: NDArray, db: NDArray, shade: Any) -> None:
    """The spectrogram's cells (edges half-way between the centres, as pcolormesh draws them) sampled
    at the centre of every pixel of the axes and drawn as one image: the quad mesh's picture at a
    tenth of its drawing time. The axes' limits and size must be final."""
    if times.size < 2 or freqs.size < 2:
        ax.pcolormesh(times, freqs, db.T, shading='auto', cmap=shade.get_cmap(), norm=shade.norm)
        return
    from matplotlib.image import AxesImage

    def edges(c: NDArray) -> NDArray:
        d = np.diff(c) / 2.0
        return np.concatenate(([c[0] - d[0]], c[:-1] + d, [c[-1] + d[-1]]))
    fig = ax.get_figure()
    box = ax.get_position()
    width = max(1, round(box.width * fig.get_figwidth() * fig.dpi))
    height = max(1, round(box.height * fig.get_figheight() * fig.dpi))
    (t0, t1), (f0, f1) = ax.get_xlim(), ax.get_ylim()
    t = t0 + (np.arange(width) + 0.5) / width * (t1 - t0)
    f = f0 * (f1 / f0) ** ((np.arange(height)[::-1] + 0.5) / height)   # log axis, top row first
    col = np.searchsorted(edges(times), t) - 1
    row = np.searchsorted(edges(freqs), f) - 1
    # Colours of the cells (at most REPORT_COLUMNS x SPECTROGRAM_BINS), then picked for the pixels:
    # fewer colour-map look-ups than pixels.
    cells = shade.to_rgba(db, bytes=True)
    rgba = cells[np.clip(col, 0, times.size - 1)][:, np.clip(row, 0, freqs.size - 1)].transpose(1, 0, 2)
    rgba[..., 3] *= ((row >= 0) & (row < freqs.size))[:, None] & ((col >= 0) & (col < times.size))[None, :]
    image = AxesImage(ax, interpolation='nearest', extent=(0.0, 1.0, 0.0, 1.0), transform=ax.transAxes)
    image.set_data(rgba)
    ax.add_image(image)


def _plot_bands(ax: Any, result: AnalysisResult) -> None:
    """One-third-octave Leq (Z) of the recording (bars) and of up to four trains (steps)."""
    ref = result.level_reference
    if not result.summaries:
        ax.axis('off')
        return
    s0 = result.summaries[0]
    x = np.arange(len(s0.band_nominal_hz))
    v = np.array([np.nan if b is None else b for b in s0.bands_leq_db], float)
    ax.set_xticks(x[::2], [f'{f:g}' for f in s0.band_nominal_hz[::2]], fontsize=7)
    ax.set_xlabel('one-third-octave band [Hz]', fontsize=8)
    ax.set_ylabel(f'Leq (Z) [{ref}]', fontsize=8)
    ax.tick_params(axis='y', labelsize=7)
    if not np.isfinite(v).any():
        # Digital silence, or every block refused: no level to draw (and no axis range from it).
        ax.set_yticks([])
        ax.text(0.5, 0.5, 'no band levels: the recording holds no sound\n(digital silence, or every block refused)',
                transform=ax.transAxes, ha='center', va='center', fontsize=8, color='0.3')
    else:
        ax.bar(x, v - np.nanmin(v) + 5.0, bottom=np.nanmin(v) - 5.0, color='0.65', label=s0.label)
        tops = [float(np.nanmax(v))]
        for s in result.summaries[1:5]:
            vt = np.array([np.nan if b is None else b for b in s.bands_leq_db], float)
            ax.step(x, vt, where='mid', lw=1.2, label=s.label)
            if np.isfinite(vt).any():
                tops.append(float(np.nanmax(vt)))
        ax.grid(True, axis='y', alpha=0.3)
        ax.set_ylim(np.nanmin(v) - 5.0, max(tops) + 14.0)   # headroom for the legend above the spectrum
        ax.legend(fontsize=7, loc='upper left', ncol=3, framealpha=0.8)

    def f(v: float | None) -> str:
        return '-' if v is None else f'{v:.1f}'
    ax.set_title(f'{s0.label}: LAeq {f(s0.laeq_db)}, LAFmax {f(s0.lafmax_db)}, LCpeak {f(s0.lcpeak_db)} '
                 f'[{ref}]; squeal {s0.squeal_duration_s:.1f} s ({100 * s0.squeal_share:.0f} %), '
                 + flanging_text(s0, share=False), fontsize=8, y=1.0)


def _plot_event_table(ax: Any, result: AnalysisResult) -> None:
    """The longest events, in time order, with "and N more"; the table is fitted to its axes."""
    ax.axis('off')
    levels = result.event_levels or [None] * len(result.events)
    ranked = sorted(range(len(result.events)), key=lambda i: -(result.events[i].end_s - result.events[i].start_s))
    shown = sorted(ranked[:REPORT_TABLE_ROWS])
    rows = []
    for i in shown:
        e, lv = result.events[i], levels[i] or {}

        def f(v: Any, fmt: str = '.1f') -> str:
            return '' if v is None else format(v, fmt)
        rows.append([f'{e.start_s:.1f}', f'{e.end_s:.1f}', e.kind, f'{e.frequency_hz:.0f}', f'{e.level_db:.1f}',
                     f(lv.get('lafmax_db')), f(lv.get('band_hz'), 'g'),
                     '' if e.matched_frequency_hz is None else f'{e.matched_frequency_hz:.0f}'])
    more = len(result.events) - len(shown)
    head = (f'{len(result.events)} events: the {len(shown)} longest, and {more} more in events.csv' if more
            else f'{len(result.events)} event' + ('s' if len(result.events) != 1 else ''))
    ax.set_title(f'{head}; levels in {result.level_reference}', fontsize=9, y=1.0)
    if not rows:
        text = ('no squeal or flanging detected' if result.flanging_judged
                else 'no squeal detected\n(flanging not judged at this sample rate)')
        ax.text(0.5, 0.5, text, ha='center', va='center', fontsize=10)
        return
    from matplotlib.collections import LineCollection

    # The grid as one line collection and a text per cell: a matplotlib table costs about 2 ms per
    # cell to draw (each a patch and a text laid out on its own), 0.2 s for this one.
    cells = [['start [s]', 'end [s]', 'kind', 'f [Hz]', 'tone level', 'LAFmax', 'band [Hz]', 'matched [Hz]']] + rows
    n_rows, n_cols = len(cells), len(cells[0])
    h = min(1.0, n_rows / (REPORT_TABLE_ROWS + 1))   # rows of one height, from the top
    dy = h / n_rows
    grid = ([[(j / n_cols, 1.0 - h), (j / n_cols, 1.0)] for j in range(n_cols + 1)]
            + [[(0.0, 1.0 - i * dy), (1.0, 1.0 - i * dy)] for i in range(n_rows + 1)])
    ax.add_collection(LineCollection(grid, colors='k', linewidths=1.0, transform=ax.transAxes, clip_on=False))
    for i, cells_row in enumerate(cells):
        for j, text in enumerate(cells_row):
            ax.text((j + 0.5) / n_cols, 1.0 - (i + 0.5) * dy, text, ha='center', va='center', fontsize=7.5,
                    transform=ax.transAxes)
