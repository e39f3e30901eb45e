"""``squeal-detect``: tonal squeal, flanging and friction-modifier requests in a WAV recording.

Usage::

    squeal-detect AUDIO.wav [--sensitivity PA_PER_UNIT] [--channel N] [--predicted TONES.json]
                  [--speed M_PER_S] [--mounting wayside|onboard] [--json] [--plot FILE.png]

Without ``--sensitivity`` levels are in dBFS (0 dBFS: a full-scale sine,
AES17); with it the samples are converted to Pa and levels are in dB re
20 uPa. ``--predicted`` takes the JSON written by ``squeal-predict --json``;
its ``operating_point.speed_m_s`` is the speed when ``--speed`` is not given.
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

from squeal_ros.acoustics import P_REF_PA
from squeal_ros.detection.decision import DecisionConfig
from squeal_ros.detection.detector import Detector, DetectorConfig, FrameResult
from squeal_ros.detection.flanging import FlangingConfig
from squeal_ros.detection.matching import MOUNTINGS, MatchingConfig, PredictedTone, load_predicted_tones
from squeal_ros.detection.tonal import TonalConfig
from squeal_ros.detection.tracking import Event
from squeal_ros.detection.wavio import read_wav
from squeal_ros.validation import ParameterError, check_real

#: Level references written to the JSON.
CALIBRATED = 'dB re 20 uPa'
UNCALIBRATED = 'dBFS'
#: Default minimum tone level: calibrated, dB re 20 uPa; uncalibrated, dBFS.
DEFAULT_MIN_LEVEL = {CALIBRATED: 30.0, UNCALIBRATED: -100.0}
#: Block length fed to the detector, s (the results do not depend on it).
BLOCK_S = 1.0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog='squeal-detect', description=__doc__.split('\n\n')[0])
    p.add_argument('audio', type=Path, help='WAV file (16/24/32-bit integer or 32/64-bit float, any channels)')
    p.add_argument('--sensitivity', type=float, metavar='PA_PER_UNIT',
                   help='Pa per sample unit (file units: integers for PCM, floats for float WAV); '
                        'without it levels are dBFS')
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
    p.add_argument('--plot', type=Path, metavar='FILE.png',
                   help='spectrogram with detected tones, predicted tones and request times')
    return p


def _config(args: argparse.Namespace, sample_rate_hz: float, full_scale: float) -> tuple[DetectorConfig, str]:
    if args.sensitivity is not None:
        sens = check_real('--sensitivity', args.sensitivity, 0.0, lo_open=True, unit='Pa per unit')
        reference = CALIBRATED
    else:
        # dB re 20 uPa of samples scaled by sqrt(2) P_REF / FS equal dBFS: a full-scale sine reads 0.
        sens = math.sqrt(2.0) * P_REF_PA / full_scale
        reference = UNCALIBRATED
    min_level = DEFAULT_MIN_LEVEL[reference] if args.min_level is None else check_real('--min-level', args.min_level)
    cfg = DetectorConfig(
        sample_rate_hz=sample_rate_hz, sensitivity_pa_per_unit=sens, full_scale=full_scale,
        tonal=TonalConfig(min_level_db=min_level),
        flanging=FlangingConfig(min_level_db=min_level),
        matching=MatchingConfig(relative_uncertainty=check_real('--uncertainty', args.uncertainty, 0.0, 0.5,
                                                                hi_open=True),
                                mounting=args.mounting),
        decision=DecisionConfig(policy=args.policy,
                                min_duration_s=check_real('--min-duration', args.min_duration, 0.0, 3600.0)),
    )
    return cfg, reference


def _predicted(path: Path | None) -> tuple[tuple[PredictedTone, ...], float | None]:
    if path is None:
        return (), None
    tones = load_predicted_tones(path)
    data = json.loads(path.read_text())  # readable and valid: load_predicted_tones checked
    speed = None
    if isinstance(data, dict) and isinstance(data.get('operating_point'), dict):
        v = data['operating_point'].get('speed_m_s')
        if isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v >= 0:
            speed = float(v)
    return tones, speed


def analyse(args: argparse.Namespace) -> dict[str, Any]:
    """Run the detector over the file; return the JSON result (and the frames for the plot)."""
    wav = read_wav(args.audio, channel=args.channel)
    cfg, reference = _config(args, wav.sample_rate_hz, wav.full_scale)
    tones, op_speed = _predicted(args.predicted)
    speed = args.speed if args.speed is not None else (op_speed or 0.0)
    det = Detector(cfg)
    det.set_predicted(tones)
    det.set_speed(speed)
    block = max(256, int(BLOCK_S * wav.sample_rate_hz))
    events: list[Event] = []
    frames: list[FrameResult] = []
    suppressed = []
    issues = []
    x = wav.samples
    for i in range(0, x.size, block):
        u = det.push(x[i:i + block])
        events += u.events
        frames += u.frames
        suppressed += u.suppressed
        issues += [{'start_s': round(u.report.start_sample / wav.sample_rate_hz, 4), 'kind': iss.kind.value,
                    'message': iss.message} for iss in u.report.issues]
    u = det.finish()
    events += u.events
    suppressed += u.suppressed
    events.sort(key=lambda e: (e.start_s, e.frequency_hz))
    return {
        'file': str(args.audio), 'channel': args.channel, 'sample_rate_hz': wav.sample_rate_hz,
        'duration_s': round(wav.duration_s, 4), 'level_reference': reference,
        'speed_m_s': speed, 'mounting': args.mounting,
        'events': [e.to_dict() for e in events],
        'requests': [r.to_dict() for r in det.requests],
        'suppressed': [s.to_dict() for s in suppressed],
        'input_issues': issues,
        'predicted': [{'frequency_hz': t.frequency_hz, 'spl_db': t.spl_db, 'label': t.label,
                       'harmonic_of_hz': t.harmonic_of_hz} for t in tones],
        '_frames': frames, '_samples': x, '_config': cfg,
    }


def format_table(result: dict[str, Any]) -> str:
    ref = result['level_reference']
    lines = [f'{result["file"]}: {result["duration_s"]:.2f} s at {result["sample_rate_hz"]:g} Hz, '
             f'channel {result["channel"]}, levels in {ref}, speed {result["speed_m_s"]:g} m/s ({result["mounting"]})']
    if not result['events']:
        lines.append('no squeal or flanging detected')
    else:
        lines.append(f'{"start [s]":>9} {"end [s]":>8} {"kind":>8} {"freq [Hz]":>10} {"level":>7} '
                     f'{"prom [dB]":>9} {"matched [Hz]":>12}  harmonics [Hz]')
        for e in result['events']:
            matched = '-' if e['matched_frequency_hz'] is None else f'{e["matched_frequency_hz"]:.1f}'
            harm = ', '.join(f'{h:.1f}' for h in e['harmonics_hz']) or '-'
            lines.append(f'{e["start_s"]:9.2f} {e["end_s"]:8.2f} {e["kind"]:>8} {e["frequency_hz"]:10.1f} '
                         f'{e["level_db"]:7.1f} {e["prominence_db"]:9.1f} {matched:>12}  {harm}')
    if result['requests']:
        lines.append('friction-modifier requests:')
        lines += [f'  {r["time_s"]:8.2f} s  {r["rule"]}: {r["reason"]}' for r in result['requests']]
    else:
        lines.append('no friction-modifier request')
    for s in result['suppressed']:
        lines.append(f'  suppressed at {s["time_s"]:.2f} s ({s["cause"]}): {s["reason"]}')
    for iss in result['input_issues']:
        lines.append(f'  input at {iss["start_s"]:.2f} s: {iss["kind"]}: {iss["message"]}')
    return '\n'.join(lines)


def plot(result: dict[str, Any], path: Path) -> None:
    """Spectrogram (the detector's own spectra) with tones, predicted tones and requests."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    from squeal_ros.detection.spectrum import StreamingSpectrum

    cfg: DetectorConfig = result['_config']
    sp = StreamingSpectrum(cfg.spectrum_config(result['sample_rate_hz']))
    frames = sp.push(np.asarray(result['_samples']) * cfg.sensitivity_pa_per_unit)
    ref = result['level_reference']
    fig, ax = plt.subplots(figsize=(11, 6))
    if frames:
        times = np.array([f.time_s for f in frames])
        with np.errstate(divide='ignore'):
            level = 10.0 * np.log10(np.vstack([f.power_pa2 for f in frames]) / P_REF_PA**2)
        top = np.nanmax(level[np.isfinite(level)]) if np.isfinite(level).any() else 0.0
        mesh = ax.pcolormesh(times, sp.frequencies_hz, level.T, shading='nearest', cmap='magma',
                             vmin=top - 70.0, vmax=top)
        fig.colorbar(mesh, ax=ax, label=f'bin level [{ref}]')
    for fr in result['_frames']:
        if fr.tone_frequencies_hz:
            ax.plot([fr.time_s] * len(fr.tone_frequencies_hz), fr.tone_frequencies_hz, '.', color='cyan', ms=2)
    for e in result['events']:
        if e['kind'] == 'squeal':
            ax.plot([e['start_s'], e['end_s']], [e['frequency_hz']] * 2, color='lime', lw=1.5)
            for h in e['harmonics_hz']:
                ax.plot([e['start_s'], e['end_s']], [h] * 2, color='lime', lw=0.8, ls=':')
        else:
            ax.axvspan(e['start_s'], e['end_s'], color='white', alpha=0.15)
    for t in result['predicted']:
        ax.axhline(t['frequency_hz'], color='deepskyblue', ls='--', lw=0.8)
        ax.text(0.0, t['frequency_hz'], f' {t["label"] or "predicted"}', color='deepskyblue', fontsize=7,
                va='bottom')
    for r in result['requests']:
        ax.axvline(r['time_s'], color='red', lw=1.5)
        ax.text(r['time_s'], ax.get_ylim()[1] * 0.97, ' FM request', color='red', fontsize=8, va='top')
    ax.set_xlabel('time [s]')
    ax.set_ylabel('frequency [Hz]')
    ax.set_title(f'{Path(result["file"]).name}: squeal (green), tone peaks (cyan), flanging (light), '
                 f'predicted (blue), requests (red)', fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse has printed the usage error (code 2) or the help (0)
        return int(exc.code or 0)
    from squeal_ros.cli.errors import check_plot_path

    try:
        check_plot_path('--plot', args.plot)
        result = analyse(args)
        if args.plot is not None:
            plot(result, args.plot)
    except ParameterError as exc:
        print(f'squeal-detect: error: {exc}', file=sys.stderr)
        return 2
    except OSError as exc:
        print(f'squeal-detect: error: {exc}', file=sys.stderr)
        return 2
    public = {k: v for k, v in result.items() if not k.startswith('_')}
    if args.json:
        print(json.dumps(public, indent=2))
    else:
        print(format_table(public))
    return 0


if __name__ == '__main__':
    sys.exit(main())
