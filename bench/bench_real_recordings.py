"""The detector on real pass-by recordings, scored against their labels.

For every WAV in the recordings folder (default ``../shared/recordings`` beside the repository,
or the folder given as the argument) that ``labels.json`` there labels, runs the detector as
``squeal-detect FILE`` does (uncalibrated: levels in dBFS) and prints, as shares of the labelled
time with the ``unscored`` intervals taken out (see :mod:`squeal_ros.detection.scoring`):
squeal found, false squeal (not-squeal time called squeal), flanging found, squeal called
flanging, flanging called squeal, the event counts and the median squeal-event length.

Targets (issue: detection on real recordings): squeal found >= 90 %, false squeal <= 2 %,
flanging found >= 70 %, squeal called flanging <= 5 %, flanging called squeal <= 2 %, median
squeal event on kreischen.wav >= 1 s. Figures only; nothing here asserts.
Run: .venv/bin/python bench/bench_real_recordings.py [FOLDER]
"""
from __future__ import annotations

import argparse
import math
import sys as _sys
import time
from pathlib import Path as _Path

_sys.path.insert(0, str(_Path(__file__).resolve().parent))
import common  # noqa: E402,F401  (before numpy: one core, one BLAS thread)

from squeal_ros.cli import detect as detect_cli  # noqa: E402
from squeal_ros.detection.scoring import load_labels, score_events  # noqa: E402

DEFAULT_FOLDER = _Path(__file__).resolve().parents[1].parent / 'shared' / 'recordings'


def pct(v: float) -> str:
    return '   -' if math.isnan(v) else f'{100.0 * v:5.1f}'


def run_file(path: _Path) -> tuple[dict, float]:
    """squeal-detect's result for one file and its real-time factor."""
    args = detect_cli.build_parser().parse_args([str(path)])
    t0 = time.perf_counter()
    result = detect_cli.analyse(args)
    return result, result['duration_s'] / (time.perf_counter() - t0)


def labels_of(folder: _Path) -> dict | None:
    """The labels of the recordings in ``folder``, or None (said in a line) when it holds none."""
    labels_path = folder / 'labels.json'
    if not labels_path.is_file():
        print(f'no labelled recordings: {labels_path} is absent; nothing to measure')
        return None
    return load_labels(labels_path)


def report(folder: _Path) -> None:
    """Print the table for the recordings in ``folder`` (a message when it holds no labels)."""
    labels = labels_of(folder)
    if labels is None:
        return
    print(f'recordings: {folder}')
    print(f'{"file":22s} {"fs Hz":>6s} {"sq found":>8s} {"false sq":>8s} {"fl found":>8s} {"sq->fl":>6s} '
          f'{"fl->sq":>6s} {"n sq":>5s} {"n fl":>5s} {"median sq s":>11s} {"x RT":>5s}')
    for name in sorted(labels):
        path = folder / name
        if not path.is_file():
            print(f'{name:22s} missing')
            continue
        result, rtf = run_file(path)
        s = score_events(result['events'], labels[name], result['duration_s'])
        med = '-' if math.isnan(s.median_squeal_s) else f'{s.median_squeal_s:.2f}'
        print(f'{name:22s} {result["sample_rate_hz"]:6.0f} {pct(s.squeal_found):>8s} {pct(s.false_squeal):>8s} '
              f'{pct(s.flanging_found):>8s} {pct(s.squeal_called_flanging):>6s} {pct(s.flanging_called_squeal):>6s} '
              f'{s.n_squeal_events:5d} {s.n_flanging_events:5d} {med:>11s} {rtf:5.0f}')
    print('shares in % of the labelled time (unscored time excluded); targets: squeal found >= 90, false squeal'
          ' <= 2, flanging found >= 70, squeal->flanging <= 5, flanging->squeal <= 2; x RT: real-time factor of'
          ' squeal-detect (reading included)')


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('folder', nargs='?', type=_Path, default=DEFAULT_FOLDER)
    report(ap.parse_args().folder)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
