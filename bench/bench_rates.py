"""Squeal found on the real recordings at other sample rates and frame-grid offsets.

For every recording with labelled squeal in the recordings folder (default ``../shared/recordings``
beside the repository), resamples it (scipy ``resample_poly``, as the real-recording tests do) to
each rate and runs ``squeal-detect`` on it with the first 0, h/n, 2 h/n, ... of one hop h left out
(the frame grid moved against the signal by less than a hop, as a recorder started a few ms
earlier or later would do), and prints squeal found at offset 0 and its range over the offsets.

Why: the frames are 0.171 s long at every rate, but their length is rounded to a fast FFT size
(0.1707 s at 48 and 96 kHz, 0.1709 s at 32768 Hz, 0.1714-0.1715 s at 8, 16, 22.05 and 44.1 kHz)
and they start at other instants; a figure at one rate and offset is one draw from this range.
The last columns give the same for the original file analysed at its own rate with the frame
length of the other rate (where a fast FFT length gives it to 0.1 %): the frame length without
the sample rate.
Figures only; nothing here asserts.
Run: .venv/bin/python bench/bench_rates.py [FOLDER] [--offsets N] [--rates 16000,32768,...]
"""
from __future__ import annotations

import argparse
import dataclasses
import sys as _sys
import tempfile
from fractions import Fraction
from pathlib import Path as _Path

_sys.path.insert(0, str(_Path(__file__).resolve().parent))
import common  # noqa: E402,F401  (before numpy: one core, one BLAS thread)
import numpy as np  # noqa: E402
from bench_real_recordings import labels_of  # noqa: E402

from squeal_ros.cli import detect as detect_cli  # noqa: E402
from squeal_ros.detection.scoring import score_events  # noqa: E402
from squeal_ros.detection.spectrum import SpectrumConfig  # noqa: E402
from squeal_ros.detection.wavio import read_wav, write_wav  # noqa: E402

DEFAULT_FOLDER = _Path(__file__).resolve().parents[1].parent / 'shared' / 'recordings'
RATES = (8000, 11025, 16000, 22050, 32768, 44100, 48000, 96000)


def _resample_poly(x: np.ndarray, up: int, down: int) -> np.ndarray:
    from scipy.signal import resample_poly  # where used: scipy.signal costs about 1 s at import
    return np.asarray(resample_poly(x, up, down))


def found_over_offsets(x: np.ndarray, rate: int, labels: dict, n_offsets: int, tmp: _Path,
                       resolution_hz: float | None = None) -> list[float]:
    """Squeal found (0-1) with the first k h / n_offsets of the signal left out, k = 0 .. n_offsets - 1.

    Args:
        x: samples, full scale 1.
        rate: their sample rate, Hz.
        resolution_hz: the detector's resolution bound (sets the FFT length), Hz; None: the default.
    """
    original = detect_cli._config

    def config(*args, **kwargs):
        cfg = original(*args, **kwargs)
        return cfg if resolution_hz is None else dataclasses.replace(cfg, resolution_hz=resolution_hz)

    hop = SpectrumConfig(float(rate)).hop_samples
    out = []
    detect_cli._config = config
    try:
        for k in range(n_offsets):
            skip = k * hop // n_offsets
            path = tmp / f'{rate}_{skip}.wav'
            write_wav(path, x[skip:] * (2 ** 23 - 1), rate, bits=24)
            r = detect_cli.analyse(detect_cli.build_parser().parse_args([str(path)]))
            path.unlink()
            # back on the file's clock: the labels are
            shift = skip / rate
            events = [dict(e, start_s=e['start_s'] + shift, end_s=e['end_s'] + shift) for e in r['events']]
            out.append(score_events(events, labels, r['duration_s'] + shift).squeal_found)
    finally:
        detect_cli._config = original
    return out


def report(folder: _Path, rates: tuple[int, ...], n_offsets: int) -> None:
    labels = labels_of(folder)
    if labels is None:
        return
    print(f'recordings: {folder}; {n_offsets} frame-grid offsets per rate, spread over one hop')
    print(f'{"file":16s} {"rate Hz":>7s} {"frame s":>8s} {"found@0":>7s} {"min":>5s} {"median":>6s} {"max":>5s} '
          f'{">=90":>5s} | {"orig. frame s":>13s} {"found@0":>7s} {"min":>5s} {"median":>6s} {"max":>5s}')
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = _Path(tmp_name)
        for name in sorted(labels):
            path = folder / name
            if not labels[name]['squeal'] or not path.is_file():
                continue
            wav = read_wav(path)
            fs0 = int(wav.sample_rate_hz)
            x0 = wav.samples.astype(float) / wav.full_scale
            for rate in rates:
                ratio = Fraction(rate, fs0).limit_denominator(1000)
                x = x0 if rate == fs0 else _resample_poly(x0, ratio.numerator, ratio.denominator)
                v = 100.0 * np.array(found_over_offsets(x, rate, labels[name], n_offsets, tmp))
                cfg = SpectrumConfig(float(rate))
                frame_s = cfg.nfft / rate
                line = (f'{name:16s} {rate:7d} {frame_s:8.5f} {v[0]:7.1f} {v.min():5.1f} {np.median(v):6.1f} '
                        f'{v.max():5.1f} {np.mean(v >= 90.0):5.0%} |')
                # The original file with the fast FFT length nearest above this rate's frame length,
                # where that is the same frame to 0.1 %: the frame length without the sample rate.
                n0 = SpectrumConfig(float(fs0), resolution_hz=rate / cfg.nfft * (1 + 1e-9)).nfft
                if rate != fs0 and abs(n0 / fs0 / frame_s - 1.0) <= 1e-3:
                    w = 100.0 * np.array(found_over_offsets(x0, fs0, labels[name], n_offsets, tmp,
                                                            resolution_hz=fs0 / n0 * (1 + 1e-9)))
                    line += (f' {n0 / fs0:13.5f} {w[0]:7.1f} {w.min():5.1f} {np.median(w):6.1f} {w.max():5.1f}')
                print(line, flush=True)
    print('found: squeal found, % of the labelled squeal time, at offset 0 and over the offsets; >=90: share '
          'of the offsets that reach the target; right of |: the original file analysed at its own rate with '
          'that frame length (where a fast FFT length gives it to 0.1 %)')


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('folder', nargs='?', type=_Path, default=DEFAULT_FOLDER)
    ap.add_argument('--offsets', type=int, default=10, help='frame-grid offsets per rate (default 10)')
    ap.add_argument('--rates', default=','.join(map(str, RATES)), help='comma-separated sample rates, Hz')
    a = ap.parse_args()
    report(a.folder, tuple(int(r) for r in a.rates.split(',')), max(1, a.offsets))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
