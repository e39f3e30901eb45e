"""``squeal-analyze``: predictor and detector over a bag or a WAV file, offline, as fast as the CPU allows.

Usage::

    squeal-analyze INPUT -o OUTDIR [--scenario FILE] [--speed M_PER_S --radius M] [--mounting wayside|onboard]
                   [--sample-rate HZ] [--sensitivity PA_PER_UNIT] [--full-scale UNITS] [--channel N]
                   [--csv FILE.csv] [--wav OUT.wav] [--calibration SITE.yaml]

INPUT is a rosbag2 bag directory (or its .mcap/.db3 file) or a WAV, RF64, FLAC, Ogg or MP3 file (read in
blocks). Levels: a bag's audio is Pa (dB re 20 uPa); a WAV file is dB re 20 uPa with
``--sensitivity`` and dBFS without, as in ``squeal-detect`` (the same file gives the same numbers in
both). OUTDIR receives:

- ``result_bag/``: the predicted tones, detections and requests on the nodes' topics;
- ``events.json`` (the ``squeal-detect`` JSON with the pass-by summary of the recording and of every
  train the bag's ground truth knows, plus the ground-truth comparison) and ``events.csv`` (events
  with their LAFmax and one-third-octave band);
- ``summary.csv`` (also to ``--csv FILE``): one row per recording and train: LAeq, LAFmax, LCpeak,
  squeal and flanging durations, dominant tones, one-third-octave Leq 100 Hz-10 kHz;
- ``report.png``: spectrogram with the predicted tone lines, detections and requests, speed and
  radius traces where the input has them, the band spectrum and a table of the top events.

``--wav OUT.wav`` writes a bag's audio to a 32-bit float WAV file (Pa) to listen to; without ``-o``
that is all it does.

``--calibration SITE.yaml`` adds the recording's squeal events to the site calibration in that
file (created if missing; :mod:`squeal_ros.runtime.calibration`): run over a set of bags, one
after the other, it learns the site's mode frequencies offline.

Exit codes: 0 success; 2 bad arguments or unreadable input (the message names the problem; what
could be read is still analysed and written when the input is only truncated).
"""
from __future__ import annotations

import argparse
import gc
import sys
from collections.abc import Sequence
from pathlib import Path

from squeal_ros.cli.report import (
    compare_with_truth,
    plot_report,
    truth_table,
    write_events,
    write_result_bag,
    write_summary_csv,
)
from squeal_ros.detection.passby import format_summary
from squeal_ros.runtime.analysis import AnalysisConfig, analyze_bag, analyze_wav, export_bag_wav
from squeal_ros.validation import ParameterError

#: Input file suffixes read as audio files (anything else is a bag).
AUDIO_SUFFIXES = ('.wav', '.wave', '.rf64', '.flac', '.ogg', '.oga', '.opus', '.mp3')


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog='squeal-analyze', description=__doc__.split('\n\n')[0])
    p.add_argument('input', type=Path, help='bag directory, .mcap/.db3 file, or audio file (WAV, RF64, FLAC, Ogg, MP3)')
    p.add_argument('-o', '--output', type=Path, help='output directory (required unless only --wav)')
    p.add_argument('--scenario', default='metro_wheel', help='scenario preset or YAML file')
    p.add_argument('--speed', type=float, metavar='M_PER_S', help='train speed (WAV input, or overrides the bag)')
    p.add_argument('--radius', type=float, metavar='M', help='curve radius (WAV input, or overrides the bag)')
    p.add_argument('--mounting', choices=('wayside', 'onboard'), default=None,
                   help='microphone mounting (default: from the bag, else wayside)')
    p.add_argument('--sample-rate', type=float, metavar='HZ', help='audio sample rate of a bag (default: from the bag)')
    p.add_argument('--sensitivity', type=float, metavar='PA_PER_UNIT',
                   help='Pa per sample unit (default: 1 for a bag; a WAV file without it is dBFS)')
    p.add_argument('--full-scale', type=float, metavar='UNITS',
                   help='clipping threshold and dBFS reference of a WAV file, file units '
                        '(default: the integer format\'s; float files: no clipping check)')
    p.add_argument('--channel', type=int, default=0, help='WAV channel')
    p.add_argument('--csv', type=Path, metavar='FILE.csv', help='also write the summary rows to FILE.csv')
    p.add_argument('--wav', type=Path, metavar='OUT.wav', help='write a bag\'s audio to a float WAV file (Pa)')
    p.add_argument('--calibration', type=Path, metavar='SITE.yaml',
                   help='add the squeal events to this site calibration (created if missing)')
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """The command; ``argv`` None reads sys.argv (the console script), a list is an in-process call.

    The objects alive at each stage (modules, the pipeline, the result) live to the end of the
    command: frozen (``gc.freeze``), the collector's full passes skip them. Three full passes over
    90,000 to 150,000 objects cost about 0.2 s of a 10-minute bag's analysis, the last one at
    interpreter exit. An in-process caller gets them back to the collector on return.
    """
    try:
        return _main(argv)
    finally:
        if argv is not None:
            gc.unfreeze()


def _main(argv: Sequence[str] | None) -> int:
    from squeal_ros.bags.reader import BagError
    from squeal_ros.cli.errors import check_output_dir, check_output_file, check_text_file

    args = build_parser().parse_args(argv)
    gc.freeze()
    try:
        check_text_file('--scenario', args.scenario)
        if (args.speed is None) != (args.radius is None):
            raise ParameterError('--speed/--radius', (args.speed, args.radius), 'both or neither')
        cfg = AnalysisConfig(scenario=args.scenario, mounting=args.mounting or 'wayside',
                             sample_rate_hz=args.sample_rate, speed_m_s=args.speed, radius_m=args.radius,
                             sensitivity_pa_per_unit=args.sensitivity, full_scale=args.full_scale)
        inp: Path = args.input
        if not inp.exists():
            raise ParameterError('input', str(inp), 'an existing bag directory, bag file or audio file')
        is_audio_file = inp.suffix.lower() in AUDIO_SUFFIXES
        if args.wav is not None and is_audio_file:
            raise ParameterError('--wav', str(args.wav), 'a bag as INPUT (the input is already an audio file)')
        if args.output is None and args.wav is None:
            raise ParameterError('-o/--output', None, 'an output directory (or --wav OUT.wav alone)')
        if is_audio_file and args.sample_rate is not None:
            raise ParameterError('--sample-rate', args.sample_rate, 'a bag as INPUT (an audio file gives its own rate)')
        # Where the outputs go, before the analysis is spent.
        check_output_dir('-o/--output', args.output)
        for option, path in (('--csv', args.csv), ('--wav', args.wav), ('--calibration', args.calibration)):
            check_output_file(option, path)
        if args.output is None:
            n, fs = export_bag_wav(inp, args.wav, cfg)
            print(f'written: {args.wav} ({n} samples, {n / fs:.1f} s at {fs:g} Hz, 32-bit float, Pa)')
            return 0
        if is_audio_file:
            result = analyze_wav(inp, cfg, channel=args.channel)
        else:
            result = analyze_bag(inp, cfg, wav_path=args.wav)
    except (ParameterError, BagError, OSError) as exc:
        print(f'squeal-analyze: error: {exc}', file=sys.stderr)
        return 2
    gc.freeze()
    out: Path = args.output
    try:
        out.mkdir(parents=True, exist_ok=True)
        write_events(result, out)
        write_summary_csv(result, out / 'summary.csv')
        if args.csv is not None:
            write_summary_csv(result, args.csv)
        write_result_bag(result, out / 'result_bag')
        plot_report(result, out / 'report.png', title=inp.name)
    except (OSError, ParameterError) as exc:   # a full disk, a folder without write permission
        print(f'squeal-analyze: error: writing the outputs: {exc}', file=sys.stderr)
        return 2
    gc.freeze()
    for problem in result.problems[:20]:
        print(f'squeal-analyze: warning: {problem}', file=sys.stderr)
    # The input's faults, one line per kind (all of them are in events.json's input_issues).
    kinds: dict[str, list[tuple[float, str]]] = {}
    for t_s, kind, message in result.block_issues:
        kinds.setdefault(kind, []).append((t_s, message))
    for kind, found in kinds.items():
        t0, first = found[0]
        blocks = f'{len(found)} block' + ('s' if len(found) != 1 else '')
        print(f'squeal-analyze: warning: input: {blocks} with {kind}, the first at {t0:.2f} s: {first}',
              file=sys.stderr)
    squeal = [e for e in result.events if e.kind == 'squeal']
    print(f'{inp}: {result.duration_s:.1f} s analysed, {len(squeal)} squeal events '
          f'({sum(1 for e in squeal if e.matched_frequency_hz is not None)} matched), '
          f'{sum(1 for e in result.events if e.kind == "struck")} struck tones, '
          + (f'{sum(1 for e in result.events if e.kind == "flanging")} flanging'
             if result.flanging_judged else 'flanging not judged')
          + f', {len(result.requests)} requests')
    for s in result.summaries:
        print(format_summary(s))
    if result.truth is not None:
        print(truth_table(compare_with_truth(result)))
    if args.calibration is not None:
        try:
            n, cal = _calibrate(args.calibration, result, cfg, inp.name)
        except (ParameterError, OSError) as exc:
            print(f'squeal-analyze: error: {exc}', file=sys.stderr)
            return 2
        applied = [m.mode for m in cal.modes if m.applied]
        print(f'calibration {args.calibration}: {n} events added; {cal.trains} trains, '
              f'{len(applied)} modes calibrated' + (f' ({", ".join(applied)})' if applied else ''))
    written = [out / 'events.json', out / 'events.csv', out / 'summary.csv', out / 'result_bag', out / 'report.png']
    written += [p for p in (args.csv, args.wav) if p is not None]
    print('written: ' + ', '.join(map(str, written)))
    return 0


def _calibrate(path: Path, result, cfg: AnalysisConfig, train: str):
    """Add the result's events to the calibration at ``path``; (events added, new calibration)."""
    from squeal_ros.model.prediction import SquealPredictor
    from squeal_ros.model.scenario import load_scenario
    from squeal_ros.runtime.calibration import CalibrationLearner, load_calibration, save_calibration
    scenario = load_scenario(cfg.scenario)
    learner = (CalibrationLearner.from_calibration(load_calibration(path)) if path.exists()
               else CalibrationLearner(scenario.name))
    predictor = SquealPredictor(scenario, receiver='wayside' if cfg.mounting == 'wayside' else 'onboard')
    n = learner.observe_analysis(result, predictor, train, cfg.speed_m_s, cfg.radius_m)
    cal = learner.calibration()
    save_calibration(cal, path)
    return n, cal


if __name__ == '__main__':
    sys.exit(main())
