"""``squeal-detect``: tonal squeal, flanging and friction-modifier requests in a WAV recording.

Usage::

    squeal-detect AUDIO.wav [AUDIO.wav ...] [--sensitivity PA_PER_UNIT] [--full-scale UNITS]
                  [--channel N] [--predicted TONES.json] [--speed M_PER_S] [--mounting wayside|onboard]
                  [--json] [--csv FILE.csv] [--plot FILE.png]

AUDIO is a WAV (integer or float), RF64, FLAC, Ogg (Vorbis, Opus) or MP3
file, read in blocks (memory does not grow with its length); a lossy file is
decoded to float, full scale 1. Without ``--sensitivity`` levels are in dBFS
(0 dBFS: a full-scale sine, AES17); with it the samples are converted to Pa
and levels are in dB re 20 uPa. Full scale (the clipping threshold) is the
format's for integer files; a float file is read as it is (values beyond 1,
e.g. pressure in Pa, are not clipped) unless ``--full-scale`` is given.

Besides the events, the output holds the pass-by summary
(:mod:`squeal_ros.detection.passby`): LAeq, LAFmax, LCpeak, the
one-third-octave Leq spectrum, squeal and flanging durations, dominant tones
and per event its LAFmax and band. ``--csv FILE`` writes the summary row to
FILE and the events with their levels to FILE's stem + ``_events.csv``.
``--predicted`` takes the JSON written by ``squeal-predict --json``;
its ``operating_point.speed_m_s`` is the speed when ``--speed`` is not given.
Several files (a measurement campaign) are analysed one after the other, each as
alone: the tables follow one another, ``--json`` prints the list of the results,
``--csv`` holds one summary row per file and the events with their file in a first
column, and ``--plot`` needs ``{stem}`` in its name (a picture per file; ``{stem}`` stands for the
file name without its suffix with one file too). A file
that cannot be read is named and the others are analysed.
Exit codes: 0 success, 2 bad arguments or an unreadable file (the message
names the problem).
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from squeal_ros.detection.decision import DecisionConfig
from squeal_ros.detection.detector import Detector, DetectorConfig, FrameResult
from squeal_ros.detection.matching import MOUNTINGS, MatchingConfig, PredictedTone, load_predicted_tones
from squeal_ros.detection.passby import PassByMeter, PassBySummary, event_levels, flanging_text, format_summary, summarise
from squeal_ros.detection.tracking import Event
from squeal_ros.detection.wavio import (
    CALIBRATED,
    DEFAULT_MIN_LEVEL,
    UNCALIBRATED,
    AudioStream,
    LevelCalibration,
    level_calibration,
)
from squeal_ros.runtime.recording import detector_config, event_json
from squeal_ros.validation import ParameterError, check_real

__all__ = ['CALIBRATED', 'UNCALIBRATED', 'DEFAULT_MIN_LEVEL', 'analyse', 'build_parser', 'format_table', 'main',
           'plot', 'write_csv']
#: Block length fed to the detector, s (the results do not depend on it).
BLOCK_S = 1.0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog='squeal-detect', description=__doc__.split('\n\n')[0])
    p.add_argument('audio', type=Path, nargs='+',
                   help='audio file(s): WAV (16/24/32-bit integer or 32/64-bit float, any channels), '
                   'RF64, FLAC, Ogg (Vorbis, Opus) or MP3; several are analysed one after the other (a '
                   'measurement campaign: one summary row per file in --csv)')
    p.add_argument('--sensitivity', type=float, metavar='PA_PER_UNIT',
                   help='Pa per sample unit (file units: integers for PCM, floats for float WAV); '
                        'without it levels are dBFS')
    p.add_argument('--full-scale', type=float, metavar='UNITS',
                   help='clipping threshold and dBFS reference in file units (default: the integer format\'s; '
                        'float files: no clipping check, dBFS re 1.0)')
    p.add_argument('--channel', type=int, default=0, metavar='N', help='channel to analyse, 0-based (default 0)')
    p.add_argument('--predicted', type=Path, metavar='TONES.json', help='tones predicted by squeal-predict --json')
    p.add_argument('--speed', type=float, metavar='M_PER_S', help='train speed for the Doppler tolerance, m/s')
    p.add_argument('--mounting', choices=MOUNTINGS, default='wayside', help='microphone mounting (default wayside)')
    p.add_argument('--uncertainty', type=float, default=0.02, metavar='REL',
                   help='relative frequency uncertainty of predicted tones that carry none of their own (default 0.02)')
    p.add_argument('--policy', choices=('matched', 'any_tonal'), default='matched',
                   help='squeal that counts for friction-modifier requests (default matched)')
    p.add_argument('--min-duration', type=float, default=2.0, metavar='S',
                   help='squeal duration that requests friction modifier, s (default 2)')
    p.add_argument('--min-level', type=float, metavar='DB',
                   help='minimum tone level (default 30 dB re 20 uPa, or -100 dBFS without --sensitivity)')
    p.add_argument('--json', action='store_true', help='print the result as JSON')
    p.add_argument('--csv', type=Path, metavar='FILE.csv',
                   help='write the pass-by summary to FILE.csv and the events to FILE_events.csv')
    p.add_argument('--plot', type=Path, metavar='FILE.png',
                   help='spectrogram with detected tones, predicted tones and request times; {stem} in the '
                        'name stands for the file name without its suffix, and with several files the name '
                        'must hold it (out/{stem}.png)')
    return p


def _config(args: argparse.Namespace, sample_rate_hz: float, cal: LevelCalibration) -> DetectorConfig:
    base = DetectorConfig(
        matching=MatchingConfig(relative_uncertainty=check_real('--uncertainty', args.uncertainty, 0.0, 0.5,
                                                                hi_open=True),
                                mounting=args.mounting),
        decision=DecisionConfig(policy=args.policy,
                                min_duration_s=check_real('--min-duration', args.min_duration, 0.0, 3600.0)),
    )
    return detector_config(sample_rate_hz, cal, args.min_level, base)


def _growth_rates(data: Any) -> dict[float, float]:
    """frequency -> growth rate, 1/s, of the predicted tones that give one (squeal-predict --json)."""
    rows = data.get('tones', []) if isinstance(data, dict) else data
    out = {}
    for t in rows if isinstance(rows, list) else []:
        g = t.get('growth_rate_per_s') if isinstance(t, dict) else None
        if isinstance(g, (int, float)) and not isinstance(g, bool) and math.isfinite(g):
            out[float(t['frequency_hz'])] = float(g)
    return out


def _predicted(path: Path | None) -> tuple[tuple[PredictedTone, ...], float | None, dict[float, float]]:
    if path is None:
        return (), None, {}
    tones = load_predicted_tones(path)
    data = json.loads(path.read_text())  # readable and valid: load_predicted_tones checked
    speed = None
    if isinstance(data, dict) and isinstance(data.get('operating_point'), dict):
        v = data['operating_point'].get('speed_m_s')
        if isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v >= 0:
            speed = float(v)
    return tones, speed, _growth_rates(data)


def analyse(args: argparse.Namespace) -> dict[str, Any]:
    """Run the detector and the pass-by meter over the file, block by block; return the JSON result.

    Keys starting with ``_`` are for the plot and the CSV (not printed).
    """
    # The parser gives a list (several files may be named); one file is analysed here.
    audio = args.audio
    if isinstance(audio, (list, tuple)):
        if len(audio) != 1:
            raise ParameterError('audio', [str(a) for a in audio], 'one file (main() takes them one by one)')
        audio = audio[0]
    stream = AudioStream(audio, channel=args.channel)
    with stream:
        info = stream.info
        cal = level_calibration(info.format, info.bits, args.sensitivity, args.full_scale)
        cfg = _config(args, info.sample_rate_hz, cal)
        # main() reads the predicted tones once for a whole campaign of files
        loaded = getattr(args, 'predicted_loaded', None)
        tones, op_speed, growth = loaded if loaded is not None else _predicted(args.predicted)
        speed = args.speed if args.speed is not None else (op_speed or 0.0)
        det = Detector(cfg)
        det.set_predicted(tones)
        det.set_speed(speed)
        meter = PassByMeter(info.sample_rate_hz)
        picture = None
        if getattr(args, 'plot', None) is not None:
            from squeal_ros.runtime.analysis import ReportSpectrogram
            picture = ReportSpectrogram(info.sample_rate_hz, pool_s=max(0.02, info.duration_s / 1500.0))
        block = max(256, int(BLOCK_S * info.sample_rate_hz))
        events: list[Event] = []
        frames: list[FrameResult] = []
        suppressed: list[Any] = []
        issues = []
        for x in stream.blocks(block):
            u = det.push(x)
            events += u.events
            frames += u.frames
            suppressed += u.suppressed
            if u.report is not None:
                issues += [{'start_s': round(u.report.start_sample / info.sample_rate_hz, 4),
                            'kind': iss.kind.value, 'message': iss.message} for iss in u.report.issues]
            # A refused block (no pressure) is reported by the detector; the levels skip its time.
            p = meter.push_or_skip(x, cal.sensitivity_pa_per_unit, u.report is None or u.report.refused)
            if picture is not None and p is not None:
                picture.push(p)
    meter.finish()
    u = det.finish()
    events += u.events
    suppressed += u.suppressed
    events.sort(key=lambda e: (e.start_s, e.frequency_hz))
    summary = summarise(meter, events, cal.level_reference, label=Path(audio).name,
                        flanging_judged=det.flanging_judged)
    event_dicts = [event_json(e, event_levels(meter, e), cal.level_reference) for e in events]
    info = stream.info   # a FLAC file cut off holds fewer frames than its header said
    return {
        'file': str(audio), 'channel': args.channel, 'sample_rate_hz': info.sample_rate_hz,
        'duration_s': round(info.duration_s, 4), 'level_reference': cal.level_reference,
        # What was wrong with a file read all the same (cut off: its whole frames present), or None.
        'file_damage': info.damage,
        'full_scale': cal.clip_full_scale,
        'speed_m_s': speed, 'mounting': args.mounting,
        'summary': summary.to_dict(),
        # False where the sample rate leaves flanging too little band (8 kHz): its 0 s means nothing.
        'flanging_judged': det.flanging_judged,
        'flanging_note': det.flanging_analyzer.not_judged_reason,
        'events': event_dicts,
        'requests': [r.to_dict() for r in det.requests],
        'suppressed': [s.to_dict() for s in suppressed],
        'input_issues': issues,
        'predicted': [{'frequency_hz': t.frequency_hz, 'spl_db': t.spl_db, 'label': t.label,
                       'harmonic_of_hz': t.harmonic_of_hz, 'growth_rate_per_s': growth.get(t.frequency_hz)}
                      for t in tones],
        '_frames': frames, '_summary': summary, '_config': cfg, '_events': events,
        '_picture': None if picture is None else picture.result(),
    }


def write_csv(path: Path, summaries: Sequence[PassBySummary], events: Sequence[dict[str, Any]],
              files: Sequence[str] | None = None) -> tuple[Path, Path]:
    """The summary rows to ``path`` and the events (with LAFmax and band) to ``<stem>_events.csv``.

    ``files``: per event, the file it came from, written as a first column ``file`` (several files;
    None: one file, no such column).
    """
    import csv

    from squeal_ros.detection.passby import summary_csv_rows
    from squeal_ros.wire import EVENT_KEYS

    with open(path, 'w', newline='', encoding='utf-8') as fh:
        csv.writer(fh).writerows(summary_csv_rows(summaries))
    ev_path = path.with_name(path.stem + '_events.csv')
    with open(ev_path, 'w', newline='', encoding='utf-8') as fh:
        w = csv.writer(fh)
        w.writerow((['file'] if files is not None else []) + list(EVENT_KEYS))
        for i, e in enumerate(events):
            w.writerow(([files[i]] if files is not None else [])
                       + [' '.join(f'{h:.1f}' for h in e[k]) if isinstance(e.get(k), list) else ('' if e.get(k) is None
                          else e[k]) for k in EVENT_KEYS])
    return path, ev_path


def plot_path(pattern: Path | None, audio: Path, several: bool) -> Path | None:
    """The picture's path for ``audio``: ``pattern`` with ``{stem}`` replaced by the file's name without
    its suffix (for one file too: a script that runs one file per call uses the same pattern); with
    several files the pattern must hold ``{stem}`` (ParameterError: every file would overwrite the
    one picture)."""
    if pattern is None:
        return None
    if several and '{stem}' not in str(pattern):
        raise ParameterError('--plot', str(pattern), 'a name holding {stem} with several files (out/{stem}.png)')
    return Path(str(pattern).replace('{stem}', audio.stem))


def format_table(result: dict[str, Any]) -> str:
    ref = result['level_reference']
    lines = [f'{result["file"]}: {result["duration_s"]:.2f} s at {result["sample_rate_hz"]:g} Hz, '
             f'channel {result["channel"]}, levels in {ref}, speed {result["speed_m_s"]:g} m/s ({result["mounting"]})']
    if result.get('flanging_note'):
        lines.append(result['flanging_note'])
    if not result['events']:
        lines.append('no squeal detected' if result.get('flanging_judged') is False else 'no squeal or flanging detected')
    else:
        lines.append(f'{"start [s]":>9} {"end [s]":>8} {"kind":>8} {"freq [Hz]":>10} {"level":>7} '
                     f'{"prom [dB]":>9} {"LAFmax":>7} {"band [Hz]":>9} {"band Leq":>8} {"matched [Hz]":>12}  '
                     f'harmonics; partner tones [Hz]')
        for e in result['events']:
            matched = '-' if e['matched_frequency_hz'] is None else f'{e["matched_frequency_hz"]:.1f}'
            harm = ', '.join(f'{h:.1f}' for h in e['harmonics_hz']) or '-'
            partners = ', '.join(f'{h:.1f}' for h in e.get('partner_tones_hz') or ())
            if partners:
                harm += f'; {partners}'

            def opt(v: float | None, fmt: str = '.1f') -> str:
                return '-' if v is None else format(v, fmt)
            lines.append(f'{e["start_s"]:9.2f} {e["end_s"]:8.2f} {e["kind"]:>8} {e["frequency_hz"]:10.1f} '
                         f'{e["level_db"]:7.1f} {e["prominence_db"]:9.1f} {opt(e.get("lafmax_db")):>7} '
                         f'{opt(e.get("band_hz"), "g"):>9} {opt(e.get("band_leq_db")):>8} {matched:>12}  {harm}')
    if result['requests']:
        lines.append('friction-modifier requests:')
        lines += [f'  {r["time_s"]:8.2f} s  {r["rule"]}: {r["reason"]}' for r in result['requests']]
    else:
        lines.append('no friction-modifier request')
    for s in result['suppressed']:
        lines.append(f'  suppressed at {s["time_s"]:.2f} s ({s["cause"]}): {s["reason"]}')
    for iss in result['input_issues']:
        lines.append(f'  input at {iss["start_s"]:.2f} s: {iss["kind"]}: {iss["message"]}')
    if '_summary' in result:
        lines.append(format_summary(result['_summary']))
    return '\n'.join(lines)


#: Predicted tones labelled in the picture (the loudest fundamentals); the others are drawn unlabelled.
PLOT_LABELLED_TONES = 3


def plot(result: dict[str, Any], path: Path) -> None:
    """Spectrogram to 10 kHz with detected and predicted tones, squeal and flanging spans, requests."""
    from squeal_ros.cli.report import COLOURS, event_colour, new_figure
    fig = new_figure((12, 6.5))
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    ref = result['level_reference']
    dur = max(result['duration_s'], 1e-3)
    f_top = min(10000.0, result['sample_rate_hz'] / 2.0)
    ax = fig.subplots()
    times, freqs, db = result['_picture'] if result.get('_picture') else (None, None, None)
    if db is not None and times is not None and freqs is not None:
        finite = np.isfinite(db)
        top = float(np.max(db[finite])) if finite.any() else 0.0
        mesh = ax.pcolormesh(times, freqs, db.T, shading='nearest', cmap='Greys', vmin=top - 60.0, vmax=top)
        fig.colorbar(mesh, ax=ax, pad=0.01, label=f'narrowband level (4096-point FFT bin) [{ref}]')
    # Spans as shaded strips along the bottom (squeal) and top (flanging) edges: full-height shading
    # would hide the spectrogram where they overlap. A struck tone has its line only (no squeal time).
    # The colours of report.png (squeal-analyze), report.COLOURS.
    strips = {'squeal': (0.0, 0.045, COLOURS['matched']), 'flanging': (0.955, 1.0, COLOURS['flanging'])}
    for e in result['events']:
        if e['kind'] in strips:
            lo, hi, color = strips[e['kind']]
            ax.axvspan(e['start_s'], e['end_s'], ymin=lo, ymax=hi, color=color, alpha=0.75, lw=0)
    tf = [(fr.time_s, f) for fr in result['_frames'] for f in fr.tone_frequencies_hz]
    if tf:
        t_, f_ = zip(*tf)
        ax.plot(t_, f_, '.', color=COLOURS['peaks'], ms=2.5, alpha=0.7)
    # A squeal event's dominant tone and its harmonics along the tone's detections: the event spans
    # its whole episode (partner tones included), the tone may sound in part of it only.
    cfg = result['_config']
    gap = cfg.tracking.episode_gap_s + cfg.hop_s
    for e in result['_events']:
        if e.kind in ('squeal', 'struck'):
            color = event_colour(e.kind, e.matched_frequency_hz is not None)
            for ratio, lw, ls in ((1.0, 2.2, '-'), *((h / e.frequency_hz, 1.0, ':') for h in e.harmonics_hz)):
                for t, f in e.tone_path(gap, 0.5 * cfg.hop_s, ratio):
                    ax.plot(t, f, color=color, lw=lw, ls=ls)
    predicted = [t for t in result['predicted'] if t['frequency_hz'] <= f_top]
    # The tones that matter: fundamentals with the largest growth rate (the instabilities that win the
    # limit cycle), then the loudest where no growth rate is given.
    loudest = sorted((t for t in predicted if t['harmonic_of_hz'] is None),
                     key=lambda t: (-(t.get('growth_rate_per_s') or -math.inf),
                                    -(t['spl_db'] if t['spl_db'] is not None else -math.inf)))[:PLOT_LABELLED_TONES]
    for t in predicted:
        labelled = t in loudest
        ax.axhline(t['frequency_hz'], color=COLOURS['predicted'], ls='--', lw=1.1 if labelled else 0.5,
                   alpha=0.9 if labelled else 0.45)
        if labelled:
            level = '' if t['spl_db'] is None else f', {t["spl_db"]:.0f} dB'
            ax.text(dur * 0.995, t['frequency_hz'], f'{t["label"] or "predicted"} {t["frequency_hz"]:.0f} Hz{level}',
                    color=COLOURS['predicted'], fontsize=7, va='bottom', ha='right',
                    bbox={'facecolor': 'white', 'alpha': 0.6, 'lw': 0, 'pad': 1})
    for r in result['requests']:
        ax.axvline(r['time_s'], color=COLOURS['request'], lw=1.5)
    ax.set_yscale('log')
    ax.set_ylim(100.0, f_top)
    ax.set_xlim(0.0, dur)
    ax.set_xlabel('time [s]')
    ax.set_ylabel('frequency [Hz]')
    # The key to what this picture shows, nothing else (an entry without its mark reads as a mark missed).
    kinds = {e['kind'] for e in result['events']}
    squeal = [e for e in result['_events'] if e.kind == 'squeal']
    handles = [h for shown, h in (
        (bool(tf), Line2D([], [], color=COLOURS['peaks'], marker='.', ls='', label='detected tone peaks')),
        (any(e.matched_frequency_hz is not None for e in squeal),
         Line2D([], [], color=COLOURS['matched'], lw=2.2, label='matched squeal (dotted: harmonics)')),
        (any(e.matched_frequency_hz is None for e in squeal),
         Line2D([], [], color=COLOURS['unmatched'], lw=2.2, label='unmatched squeal (dotted: harmonics)')),
        ('struck' in kinds, Line2D([], [], color=COLOURS['struck'], lw=2.2, label='struck tone (bell)')),
        (bool(predicted), Line2D([], [], color=COLOURS['predicted'], ls='--', label='predicted tone')),
        ('squeal' in kinds, Patch(color=COLOURS['matched'], alpha=0.75, label='squeal span (bottom strip)')),
        ('flanging' in kinds, Patch(color=COLOURS['flanging'], alpha=0.75, label='flanging span (top strip)')),
        (bool(result['requests']), Line2D([], [], color=COLOURS['request'], label='friction-modifier request'))) if shown]
    if handles:
        ax.legend(handles=handles, loc='upper center', bbox_to_anchor=(0.5, -0.09), fontsize=8, ncol=4,
                  frameon=False)
    sm = result.get('_summary')
    if sm is not None:
        lv = ', '.join(f'{k} {v:.1f}' for k, v in (('LAeq', sm.laeq_db), ('LAFmax', sm.lafmax_db),
                                                   ('LCpeak', sm.lcpeak_db)) if v is not None)
        ax.set_title(f'{Path(result["file"]).name}: {lv} {ref}; squeal {sm.squeal_duration_s:.1f} s, '
                     f'{flanging_text(sm, share=False)}', fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse has printed the usage error (code 2) or the help (0)
        return int(exc.code or 0)
    from squeal_ros.cli.errors import check_output_file, check_plot_path

    files: list[Path] = list(args.audio)
    several = len(files) > 1
    try:
        check_plot_path('--plot', args.plot)
        # Where the outputs go, before the analysis is spent.
        for audio in files:
            check_output_file('--plot', plot_path(args.plot, audio, several))
        check_output_file('--csv', args.csv)
        # The options' own ranges once, not once per file (a file's format and rate are checked with it).
        _config(args, 48000.0, level_calibration('float', 32, args.sensitivity, args.full_scale))
        predicted = _predicted(args.predicted)
    except ParameterError as exc:
        print(f'squeal-detect: error: {exc}', file=sys.stderr)
        return 2
    results = []
    failed = 0
    for audio in files:
        try:
            result = analyse(argparse.Namespace(**{**vars(args), 'audio': audio, 'predicted_loaded': predicted}))
            picture = plot_path(args.plot, audio, several)
            if picture is not None:
                plot(result, picture)
        except (ParameterError, OSError) as exc:
            # One bad file of a campaign is reported, the others are analysed all the same.
            print(f'squeal-detect: error: {exc}', file=sys.stderr)
            failed += 1
            continue
        if result.get('file_damage'):
            print(f'squeal-detect: warning: {audio}: {result["file_damage"]}', file=sys.stderr)
        if several:
            # What the outputs still read: a campaign of hundreds of files keeps no frames or pictures.
            for key in ('_frames', '_picture', '_events', '_config'):
                result.pop(key, None)
        results.append(result)
    if args.csv is not None and results:
        try:
            write_csv(args.csv, [r['_summary'] for r in results], [e for r in results for e in r['events']],
                      [Path(r['file']).name for r in results for _ in r['events']] if several else None)
        except OSError as exc:
            print(f'squeal-detect: error: {exc}', file=sys.stderr)
            return 2
    public = [{k: v for k, v in r.items() if not k.startswith('_')} for r in results]
    if args.json and results:
        # One file: its object, as always; several: a list of them, in the order given.
        print(json.dumps(public if several else public[0], indent=2))
    elif results:
        print('\n\n'.join(format_table(r) for r in results))
    if several and failed:
        print(f'squeal-detect: {failed} of {len(files)} files could not be analysed (above)', file=sys.stderr)
    return 2 if failed else 0


if __name__ == '__main__':
    sys.exit(main())
