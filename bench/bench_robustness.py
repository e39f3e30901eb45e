"""The detector on the real recordings under the changes another site, microphone or recorder brings.

Every case is a physically plausible transformation of the four labelled recordings in the
recordings folder (default ``../shared/recordings`` beside the repository), analysed as
``squeal-detect FILE`` does (uncalibrated, dBFS: the case is written as a 32-bit float WAV, so a
gain above full scale is not clipped) and scored as :mod:`bench_real_recordings` scores the
originals (:func:`squeal_ros.detection.scoring.score_events` against the labels, carried through
the transformation):

- ``gain``: overall gain -20 / +20 dB (uncalibrated input: nothing but the dBFS readings may
  change);
- ``hp200``, ``lp8k``: a first-order high-pass at 200 Hz, a first-order low-pass at 8 kHz
  (microphone and recorder responses); ``tilt+3``, ``tilt-3``: a +-3 dB per octave response tilt
  (about 1 kHz, over the whole band); ``air +25 m``, ``air +50 m``: the absorption of that much more
  air (ISO 9613-1, 20 degC, 70 % relative humidity: a microphone farther from the track);
- ``pink``, ``brown``: pink (f^-1) or brown (f^-2) Gaussian noise from 20 Hz up (rolling and wind
  noise), its RMS 20 or 10 dB below the recording's RMS over the whole file;
- ``+kreischen``: kreischen.wav (resampled to the host's rate) added into SR157 or zug, its RMS
  that of the host or 10 or 20 dB below it: squeal in a real pass-by. The host's own sounds (SR157's
  stationary 650 Hz tone, zug's bursts) must not become squeal: ``foreign s`` counts the time of
  squeal events whose dominant frequency is none of the added squeal's tones;
- ``1 s on 0.5 s off``, ``+kreischen 1/0.5 s``: kreischen.wav's squeal heard 1 s at a time with
  0.5 s of silence between (20 ms ramps), alone and mixed into each pass-by at its continuous mix's
  level at 0 dB: a squeal that comes and goes wheelset after wheelset; the gaps are scored as no
  squeal (the host's own label where it is unsure);
- ``+zischen``: zischen.wav added into SR157 at the same RMS and 10 dB below it: flanging in
  pass-by noise;
- ``@16k``, ``@44.1k``: the squeal mixes at -10 dB and the flanging mixes resampled (scipy
  ``resample_poly``);
- ``reversed``: zischen.wav played backwards (its noise statistics, the spectrum and its
  fluctuations, are unchanged: flanging must still be found);
- ``mp3``, ``ogg``: each recording through a lossy coder (libsndfile's MP3 and Vorbis encoders at
  their default quality, about 80 and 70 kbit/s; MP3 cannot hold zug's 32768 Hz), as phones and
  public sound archives keep recordings;
- ``clip +10 dB``, ``clip +20 dB``: recorder overload: the recording scaled until its peak stands
  that far over full scale, hard-clipped there and written as 16-bit PCM (as an overdriven recorder
  writes it; the detector's clipping flag then blocks requests but not detection);
- ``reflect 0.5 m``, ``reflect 2 m``: a reflecting surface beside the microphone: the sound again,
  delayed by that path difference (343 m/s) and scaled by 0.8 (hard ground) or 0.7 (a wall): a comb
  filter with peaks every 686 or 172 Hz;
- ``reverb 0.8 s``: a cutting or a station: the recording convolved with an exponentially decaying
  Gaussian response (reverberation time 0.8 s) at a direct-to-reverberant ratio of 0 dB, one fixed
  response (a stationary source's: its peaks colour broadband noise where they stand);
  ``reverb 0.8 s moving``: the same reverberation of a moving source, an independent response for
  every 0.1 s of the source (a passing train's room response changes within centimetres);
- ``@32.768k``: the 48 kHz recordings resampled to 32768 Hz, the rate of zug's recorder;
- ``cut at``: zischen.wav (also behind a -3 dB per octave tilt and 25 m more air) and
  kreischen.wav from the start of their labelled sound on, a recording without lead-in: the
  flanging rule's relative bounds then have no rolling noise to measure their baseline from
  (:mod:`squeal_ros.detection.flanging`), so only its absolute bounds judge the flanging, and a
  tilted or distant microphone's flanging is missed (known limit, shown here).

Columns as in bench_real_recordings, plus ``f ok``: the share of the squeal found whose event's
dominant frequency lies within 1 % of a tonal peak that the detector found, during the event, in the
frames of the unchanged squeal recording (its tones, with their glides), and ``foreign s``. A line
is marked ``MISS`` where a detection target fails (squeal found >= 90 %, f ok >= 90 %, false
squeal <= 2 %, flanging found >= 70 %, squeal->flanging <= 5 % (on kreischen.wav's own cases: a mix's
host may hold flanging-like noise during the squeal), flanging->squeal <= 2 %, median
squeal event >= 1 s where squeal is labelled (shorter labelled episodes: their median length less
0.3 s), foreign squeal 0 s). Figures only; nothing here
asserts.
Run: .venv/bin/python bench/bench_robustness.py [FOLDER] [--quick] [--only SUBSTRING]
"""
from __future__ import annotations

import argparse
import math
import sys as _sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path as _Path

_sys.path.insert(0, str(_Path(__file__).resolve().parent))
import common  # noqa: E402  (before numpy: one core, one BLAS thread)
import numpy as np  # noqa: E402
from bench_real_recordings import labels_of, pct  # noqa: E402

from squeal_ros.cli import detect as detect_cli  # noqa: E402
from squeal_ros.detection.scoring import score_events  # noqa: E402
from squeal_ros.detection.wavio import read_wav, write_wav  # noqa: E402

DEFAULT_FOLDER = _Path(__file__).resolve().parents[1].parent / 'shared' / 'recordings'
Labels = dict[str, tuple[tuple[float, float], ...]]
KINDS = ('squeal', 'flanging', 'not_squeal', 'unscored')
SQUEAL_FILE, FLANGING_FILE = 'kreischen.wav', 'zischen.wav'
HOSTS = ('SR157.wav', 'zug_m0104_mic6.wav')


@dataclass
class Clip:
    """Samples (full scale 1), their rate, Hz, their labels (s from the start) and the reference tones
    of the squeal in them: (times_s, frequencies_hz) of the tonal peaks the detector found in the
    frames of the unchanged squeal recording, or None (no squeal)."""

    x: np.ndarray
    fs: int
    labels: Labels
    tones: tuple[np.ndarray, np.ndarray] | None = None
    #: written as 16-bit PCM (full scale 1 = 32767) rather than 32-bit float
    pcm16: bool = False


# --- transformations ------------------------------------------------------------------------------
def rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(x * x)))


def spectral(x: np.ndarray, fs: int, gain: Callable[[np.ndarray], np.ndarray]) -> np.ndarray:
    """x filtered by the complex frequency response ``gain(f)`` (f in Hz), through one FFT of the whole
    signal (zero-padded to twice its length: the filter's circular wrap-around falls in the padding)."""
    n = x.size
    nfft = 1 << int(math.ceil(math.log2(2 * n)))
    f = np.fft.rfftfreq(nfft, 1.0 / fs)
    return np.fft.irfft(np.fft.rfft(x, nfft) * gain(f), nfft)[:n]


def highpass(fc: float) -> Callable[[np.ndarray], np.ndarray]:
    """First-order high-pass (-3 dB at fc, 6 dB per octave below)."""
    return lambda f: (1j * f / fc) / (1.0 + 1j * f / fc)


def lowpass(fc: float) -> Callable[[np.ndarray], np.ndarray]:
    """First-order low-pass (-3 dB at fc, 6 dB per octave above)."""
    return lambda f: 1.0 / (1.0 + 1j * f / fc)


def tilt(db_per_octave: float, f_ref: float = 1000.0, f_lo: float = 20.0) -> Callable[[np.ndarray], np.ndarray]:
    """Magnitude (f / f_ref)^(tilt / 6.02): db_per_octave dB per octave, 0 dB at f_ref, held below f_lo."""
    e = db_per_octave / (20.0 * math.log10(2.0))
    return lambda f: (np.maximum(f, f_lo) / f_ref) ** e


def air_absorption_db_per_m(f: np.ndarray, temperature_c: float = 20.0, humidity_pct: float = 70.0) -> np.ndarray:
    """Pure-tone atmospheric absorption, dB/m, at sea-level pressure (ISO 9613-1:1993, equations 3-5
    and Annex B for the molar concentration of water vapour): 0.023 dB/m at 4 kHz and 0.078 dB/m at
    8 kHz at 20 degC and 70 % relative humidity (ISO 9613-2 Table 2: 22.9 and 76.6 dB/km)."""
    t = temperature_c + 273.15
    t0, t01 = 293.15, 273.16
    h = humidity_pct * 10.0 ** (-6.8346 * (t01 / t) ** 1.261 + 4.6151)   # molar concentration, %
    fr_o = 24.0 + 4.04e4 * h * (0.02 + h) / (0.391 + h)
    fr_n = (t / t0) ** -0.5 * (9.0 + 280.0 * h * np.exp(-4.170 * ((t / t0) ** (-1.0 / 3.0) - 1.0)))
    return 8.686 * f**2 * (1.84e-11 * (t / t0) ** 0.5 + (t / t0) ** -2.5 * (
        0.01275 * np.exp(-2239.1 / t) / (fr_o + f**2 / fr_o) + 0.1068 * np.exp(-3352.0 / t) / (fr_n + f**2 / fr_n)))


def air(extra_m: float) -> Callable[[np.ndarray], np.ndarray]:
    """Magnitude of ``extra_m`` more metres of air between source and microphone (absorption only)."""
    return lambda f: 10.0 ** (-air_absorption_db_per_m(f) * extra_m / 20.0)


#: Speed of sound of the reflection cases, m/s (dry air at 20 degC).
SOUND_SPEED_M_S = 343.0


def overloaded(x: np.ndarray, over_db: float) -> np.ndarray:
    """x scaled so that its peak stands ``over_db`` over full scale (1), then hard-clipped at +-1."""
    return np.clip(x * (10.0 ** (over_db / 20.0) / float(np.max(np.abs(x)))), -1.0, 1.0)


def reflected(x: np.ndarray, fs: int, path_difference_m: float, reflection: float) -> np.ndarray:
    """x plus its copy delayed by ``path_difference_m`` / c and scaled by ``reflection`` (a surface
    beside the microphone; the delay rounded to whole samples)."""
    d = int(round(path_difference_m / SOUND_SPEED_M_S * fs))
    y = x.copy()
    y[d:] += reflection * x[:-d]
    return y


def reverberant(x: np.ndarray, fs: int, t60_s: float, drr_db: float, seed: int = 3) -> np.ndarray:
    """x convolved with the direct sound plus a reverberant tail: Gaussian noise decaying by 60 dB in
    ``t60_s``, its energy ``drr_db`` under that of the direct sound (the tail cut at t60_s)."""
    n = int(t60_s * fs)
    t = np.arange(n) / fs
    h = np.random.default_rng(seed).standard_normal(n) * np.exp(-3.0 * math.log(10.0) * t / t60_s)
    h *= 10.0 ** (-drr_db / 20.0) / math.sqrt(float(np.sum(h * h)))
    h[0] += 1.0
    m = x.size + n - 1
    nfft = 1 << int(math.ceil(math.log2(m)))
    return np.fft.irfft(np.fft.rfft(x, nfft) * np.fft.rfft(h, nfft), nfft)[:x.size]


def reverberant_moving(x: np.ndarray, fs: int, t60_s: float, drr_db: float, segment_s: float = 0.1,
                       seed: int = 3) -> np.ndarray:
    """x with a reverberant tail (as :func:`reverberant`) that changes as the source moves: each
    ``segment_s`` of the source (periodic Hann segments at half overlap, which sum to x) excites
    its own tail, an independent realisation.

    The fine structure of a room's transfer function (its peaks, about 2.2 / T60 wide: Schroeder)
    decorrelates when the source moves by about half a wavelength (17 cm at 1 kHz, 5 cm at
    3.4 kHz); a train at 10 m/s moves 1 m in 0.1 s. One fixed tail (:func:`reverberant`) is a
    stationary source's reverberation: its colouring of broadband noise stands still and can read
    as a weak steady tone.
    """
    n_tail = int(t60_s * fs)
    seg = max(2, 2 * int(segment_s * fs / 2))
    hop = seg // 2
    window = np.sin(np.pi * np.arange(seg) / seg) ** 2   # periodic Hann: the half-overlapped copies sum to 1
    t = np.arange(n_tail) / fs
    envelope = np.exp(-3.0 * math.log(10.0) * t / t60_s)
    rng = np.random.default_rng(seed)
    nfft = 1 << int(math.ceil(math.log2(seg + n_tail - 1)))
    y = x.copy()
    padded = np.concatenate((np.zeros(hop), x, np.zeros(seg)))   # the first hop gets its second copy too
    for start in range(0, x.size + hop, hop):
        part = padded[start:start + seg] * window
        if not part.any():
            continue
        h = rng.standard_normal(n_tail) * envelope
        # Independent tails add in power: the segments' energies sum to sum(w^2) = 3/4 of x's, so the
        # tails are 4/3 as strong for the direct-to-reverberant ratio of one fixed tail.
        h *= 10.0 ** (-drr_db / 20.0) / math.sqrt(0.75 * float(np.sum(h * h)))
        wet = np.fft.irfft(np.fft.rfft(part, nfft) * np.fft.rfft(h, nfft), nfft)[:seg + n_tail - 1]
        a = start - hop   # where the segment's first sample lies in x
        lo, hi = max(0, a), min(x.size, a + wet.size)
        if hi > lo:
            y[lo:hi] += wet[lo - a:hi - a]
    return y


def coloured_noise(n: int, fs: int, exponent: float, seed: int) -> np.ndarray:
    """Gaussian noise whose power density falls as f^-exponent from 20 Hz up (flat below), RMS 1."""
    w = np.random.default_rng(seed).standard_normal(n)
    y = spectral(w, fs, lambda f: (np.maximum(f, 20.0) / 1000.0) ** (-exponent / 2.0))
    return y / rms(y)


def resample(x: np.ndarray, fs: int, rate: int) -> np.ndarray:
    if rate == fs:
        return x
    from scipy.signal import resample_poly  # where used: scipy.signal costs about 1 s at import
    r = Fraction(rate, fs).limit_denominator(1000)
    return np.asarray(resample_poly(x, r.numerator, r.denominator))


#: Lossy coders of the ``mp3`` and ``ogg`` cases: libsndfile's encoders (through soundfile) at their
#: default quality (MP3 about 80 kbit/s VBR, Vorbis about 70 kbit/s here).
CODECS = {'mp3': ('MP3', 'MPEG_LAYER_III'), 'ogg': ('OGG', 'VORBIS')}
#: Sample rates an MPEG audio stream can carry (MP3 holds no 32768 Hz file: that case is left out).
MP3_RATES = (8000, 11025, 12000, 16000, 22050, 24000, 32000, 44100, 48000)


def coded(x: np.ndarray, fs: int, codec: str, tmp: _Path) -> np.ndarray:
    """x through a lossy coder and back, as squeal-detect reads the coded file (full scale 1)."""
    import soundfile
    fmt, subtype = CODECS[codec]
    path = tmp / f'coded.{codec}'
    peak = float(np.max(np.abs(x)))
    scale = 0.9 / peak if peak > 0.9 else 1.0   # a coded file is full scale 1: no clipping in the coder
    soundfile.write(path, x * scale, fs, format=fmt, subtype=subtype)
    try:
        return read_wav(path).samples[:x.size] / scale
    finally:
        path.unlink()


def cut(c: Clip, start_s: float) -> Clip:
    """The clip from ``start_s`` on (a recording that starts later: without its lead-in), labels and
    reference tones shifted."""
    i = int(round(start_s * c.fs))
    shift = lambda ivs: tuple((max(0.0, a - start_s), b - start_s) for a, b in ivs if b > start_s)  # noqa: E731
    tones = None if c.tones is None else (c.tones[0] - start_s, c.tones[1])
    return Clip(c.x[i:].copy(), c.fs, {k: shift(v) for k, v in c.labels.items()}, tones)


def _subtract(intervals: tuple[tuple[float, float], ...], a: float, b: float) -> tuple[tuple[float, float], ...]:
    out = []
    for lo, hi in intervals:
        if hi <= a or lo >= b:
            out.append((lo, hi))
            continue
        if lo < a:
            out.append((lo, a))
        if hi > b:
            out.append((b, hi))
    return tuple(out)


def mix(host: Clip, guest: Clip, offset_s: float, rel_db: float) -> Clip:
    """``guest`` (resampled to the host's rate) added into ``host`` from ``offset_s`` on, its RMS
    ``rel_db`` relative to the host's. Labels: the guest's squeal and flanging (shifted) are squeal
    and flanging, also where the host's labels were unsure; the host's not-squeal time keeps its label
    where the guest adds no squeal; unscored: the host's outside the guest's labelled squeal and
    flanging, and the guest's own (shifted)."""
    g = resample(guest.x, guest.fs, host.fs)
    i0 = int(round(offset_s * host.fs))
    g = g[:max(0, host.x.size - i0)]
    y = host.x.copy()
    y[i0:i0 + g.size] += g * (rms(host.x) / rms(g) * 10.0 ** (rel_db / 20.0))
    end = offset_s + g.size / host.fs
    shift = lambda ivs: tuple((a + offset_s, min(b + offset_s, end)) for a, b in ivs if a + offset_s < end)  # noqa: E731
    sq, fl = shift(guest.labels['squeal']), shift(guest.labels['flanging'])
    unscored = host.labels['unscored']
    for a, b in sq + fl:
        unscored = _subtract(unscored, a, b)
    not_squeal = host.labels['not_squeal']
    if sq:
        not_squeal = _subtract(not_squeal, offset_s, end)
    tones = None if guest.tones is None else (guest.tones[0] + offset_s, guest.tones[1])
    return Clip(y, host.fs, {'squeal': sq, 'flanging': fl, 'not_squeal': not_squeal,
                             'unscored': unscored + shift(guest.labels['unscored'])}, tones)


def _intersect(a: tuple[tuple[float, float], ...], b: tuple[tuple[float, float], ...]) -> tuple[tuple[float, float], ...]:
    return tuple((max(lo, c), min(hi, d)) for lo, hi in a for c, d in b if min(hi, d) > max(lo, c))


#: Ramp of the gated squeal's on and off switching, s (no click: a click would be broadband).
GATE_RAMP_S = 0.02


def intermittent(host: Clip | None, guest: Clip, offset_s: float, rel_db: float, on_s: float,
                 off_s: float) -> Clip:
    """``guest``'s labelled squeal heard ``on_s`` at a time with ``off_s`` of silence between (a squeal
    that comes and goes, wheelset after wheelset), alone (``host`` None) or mixed into ``host`` as
    :func:`mix` does, its sections at the level they have in the continuous mix at ``rel_db`` (the same
    squeal, intermittent). Labels: the sections are squeal; the gaps between them hold no squeal (the
    host's own label where it is unsure)."""
    a0, b0 = min(a for a, _ in guest.labels['squeal']), max(b for _, b in guest.labels['squeal'])
    on: list[tuple[float, float]] = []
    a = a0
    while a + on_s <= b0 + 1e-9:
        on.append((a, a + on_s))
        a += on_s + off_s
    t = np.arange(guest.x.size) / guest.fs
    gate = np.zeros(guest.x.size)
    for lo, hi in on:   # raised-cosine ramps inside each section
        inside = (t >= lo) & (t < hi)
        edge = np.minimum(t[inside] - lo, hi - t[inside]) / GATE_RAMP_S
        gate[inside] = 0.5 - 0.5 * np.cos(np.pi * np.clip(edge, 0.0, 1.0))
    gaps = tuple((hi, lo) for (_, hi), (lo, _) in zip(on[:-1], on[1:]))
    unscored = tuple(guest.labels['unscored'])
    if host is None:
        return Clip(guest.x * gate, guest.fs, {'squeal': tuple(on), 'flanging': (), 'not_squeal': gaps,
                                               'unscored': unscored}, guest.tones)
    x = guest.x * gate
    rel = rel_db + 20.0 * math.log10(rms(x) / rms(guest.x))   # the continuous mix's level while on
    c = mix(host, Clip(x, guest.fs, {**guest.labels, 'squeal': tuple(on)}, guest.tones), offset_s, rel)
    # mix took the guest's whole span from the host's not-squeal time: its gaps hold the host alone
    shifted = tuple((lo + offset_s, hi + offset_s) for lo, hi in gaps)
    return Clip(c.x, c.fs, {**c.labels, 'not_squeal': c.labels['not_squeal']
                            + _intersect(shifted, tuple(host.labels['not_squeal']))}, c.tones)


def reverse(c: Clip) -> Clip:
    d = c.x.size / c.fs
    flip = lambda ivs: tuple(sorted((d - b, d - a) for a, b in ivs))  # noqa: E731
    return Clip(c.x[::-1].copy(), c.fs, {k: flip(v) for k, v in c.labels.items()})


# --- running and scoring ------------------------------------------------------------------------
def analyse(c: Clip, tmp: _Path) -> dict:
    path = tmp / 'case.wav'
    if c.pcm16:
        write_wav(path, np.round(c.x * 32767.0), c.fs, bits=16, format='int')
    else:
        write_wav(path, c.x, c.fs, bits=32, format='float')
    try:
        return detect_cli.analyse(detect_cli.build_parser().parse_args([str(path)]))
    finally:
        path.unlink()


def frame_tones(result: dict) -> tuple[np.ndarray, np.ndarray]:
    """(times_s, frequencies_hz) of every tonal peak of the analysed frames."""
    t = [fr.time_s for fr in result['_frames'] for _ in fr.tone_frequencies_hz]
    f = [v for fr in result['_frames'] for v in fr.tone_frequencies_hz]
    return np.asarray(t, float), np.asarray(f, float)


def freq_ok(e: dict, tones: tuple[np.ndarray, np.ndarray], rel: float = 0.01) -> bool:
    """Whether the event's dominant frequency lies within ``rel`` of a reference tone of its time span."""
    t, f = tones
    sel = (t >= e['start_s']) & (t <= e['end_s'])
    return bool(np.any(np.abs(f[sel] - e['frequency_hz']) <= rel * f[sel]))


def covered(events: list[dict], intervals: tuple[tuple[float, float], ...], unscored) -> float:
    """Seconds of ``intervals`` (less ``unscored``) covered by ``events``, on a 1 ms grid."""
    if not events or not intervals:
        return 0.0
    n = int(math.ceil(max(b for _, b in list(intervals) + [(0, e['end_s']) for e in events]) * 1e3)) + 2

    def mask(ivs) -> np.ndarray:
        m = np.zeros(n, bool)
        for a, b in ivs:
            m[max(0, int(round(a * 1e3))):max(0, int(round(b * 1e3)))] = True
        return m
    return float((mask([(e['start_s'], e['end_s']) for e in events]) & mask(intervals) & ~mask(unscored)).sum()
                 * 1e-3)


#: The median squeal event's length that one event per episode gives kreischen.wav, s (the target).
MEDIAN_TARGET_S = 1.0
#: How well the labels' boundaries are set (recordings README), s.
LABEL_ACCURACY_S = 0.3


def score_line(name: str, c: Clip, result: dict, seconds: float, pure_squeal: bool) -> str:
    """One line of the table; ``pure_squeal``: the case is the squeal recording on its own (the squeal
    called flanging is a target there; a mix's host may hold broadband noise of its own)."""
    events = result['events']
    s = score_events(events, c.labels, result['duration_s'])
    squeal = [e for e in events if e['kind'] == 'squeal']
    f_ok, foreign = math.nan, 0.0
    if c.tones is not None:
        good = [e for e in squeal if freq_ok(e, c.tones)]
        bad = [e for e in squeal if not freq_ok(e, c.tones)]
        labelled = covered(squeal, c.labels['squeal'], c.labels['unscored'])
        if labelled > 0:
            f_ok = covered(good, c.labels['squeal'], c.labels['unscored']) / labelled
        foreign = sum(e['end_s'] - e['start_s'] for e in bad)
    med = '-' if math.isnan(s.median_squeal_s) else f'{s.median_squeal_s:.2f}'
    miss = []
    checks = (('sq', s.squeal_found, lambda v: v >= 0.9), ('f', f_ok, lambda v: v >= 0.9),
              ('false', s.false_squeal, lambda v: v <= 0.02), ('fl', s.flanging_found, lambda v: v >= 0.7),
              ('sq->fl', s.squeal_called_flanging if pure_squeal else math.nan, lambda v: v <= 0.05),
              ('fl->sq', s.flanging_called_squeal, lambda v: v <= 0.02))
    for tag, v, ok in checks:
        if not math.isnan(v) and not ok(v):
            miss.append(tag)
    # An event lasts its episode at most: where the labelled episodes are shorter than 1 s (a squeal
    # heard in sections), their median length less the labels' 0.3 s accuracy is the target.
    episodes = sorted(b - a for a, b in c.labels['squeal'])
    target = min(MEDIAN_TARGET_S, episodes[len(episodes) // 2] - LABEL_ACCURACY_S) if episodes else MEDIAN_TARGET_S
    if c.labels['squeal'] and (math.isnan(s.median_squeal_s) or s.median_squeal_s < target):
        miss.append('median')
    if foreign > 0.0:
        miss.append('foreign')
    return (f'{name:38s} {c.fs:6d} {pct(s.squeal_found):>6s} {pct(f_ok):>5s} {pct(s.false_squeal):>6s} '
            f'{pct(s.flanging_found):>6s} {pct(s.squeal_called_flanging):>6s} {pct(s.flanging_called_squeal):>6s} '
            f'{s.n_squeal_events:4d} {s.n_flanging_events:4d} {med:>6s} {foreign:8.2f} {seconds:5.1f}  '
            + ('MISS ' + ','.join(miss) if miss else 'ok'))


# --- the cases ------------------------------------------------------------------------------------
def cases(clips: dict[str, Clip], quick: bool, tmp: _Path) -> list[tuple[str, Callable[[], Clip]]]:
    """(name, builder) of every case; ``tmp``: a directory for the coded files."""
    out: list[tuple[str, Callable[[], Clip]]] = []

    def per_file(tag: str, fn: Callable[[Clip], np.ndarray]) -> None:
        for name, c in clips.items():
            out.append((f'{name[:14]} {tag}', lambda c=c, fn=fn: Clip(fn(c), c.fs, c.labels, c.tones)))

    per_file('original', lambda c: c.x)
    per_file('gain -20 dB', lambda c: c.x * 0.1)
    per_file('gain +20 dB', lambda c: c.x * 10.0)
    per_file('hp200', lambda c: spectral(c.x, c.fs, highpass(200.0)))
    if not quick:
        per_file('lp8k', lambda c: spectral(c.x, c.fs, lowpass(8000.0)))
    per_file('tilt+3', lambda c: spectral(c.x, c.fs, tilt(3.0)))
    per_file('tilt-3', lambda c: spectral(c.x, c.fs, tilt(-3.0)))
    if not quick:
        for metres in (25.0, 50.0):
            per_file(f'air +{metres:.0f} m', lambda c, m=metres: spectral(c.x, c.fs, air(m)))
    for colour, exponent in (('pink', 1.0), ('brown', 2.0)):
        for snr in ((10.0,) if quick else (20.0, 10.0)):
            per_file(f'{colour} SNR {snr:.0f} dB',
                     lambda c, e=exponent, s=snr: c.x + coloured_noise(c.x.size, c.fs, e, 7) * rms(c.x)
                     * 10.0 ** (-s / 20.0))
    for over in ((10.0,) if quick else (10.0, 20.0)):
        for name, c in clips.items():
            out.append((f'{name[:14]} clip +{over:.0f} dB',
                        lambda c=c, o=over: Clip(overloaded(c.x, o), c.fs, c.labels, c.tones, pcm16=True)))
    for tag, metres, r in (('0.5 m', 0.5, 0.8), ('2 m', 2.0, 0.7)):
        if quick and metres != 2.0:
            continue
        per_file(f'reflect {tag}', lambda c, m=metres, r=r: reflected(c.x, c.fs, m, r))
    if not quick:
        per_file('reverb 0.8 s', lambda c: reverberant(c.x, c.fs, 0.8, 0.0))
        per_file('reverb 0.8 s moving', lambda c: reverberant_moving(c.x, c.fs, 0.8, 0.0))
        for name, c in clips.items():
            if c.fs != 32768:
                out.append((f'{name[:14]} @32.768k', lambda c=c: resampled(c, 32768)))
    sq, fl = clips.get(SQUEAL_FILE), clips.get(FLANGING_FILE)
    # Where the guest goes: SR157's stationary tone (0-11 s) and bursts (8-13 s) under the squeal;
    # zug's bogie bursts (5.5-14.8 s) under it; the flanging in SR157's scored pass-by noise.
    offsets = {'SR157.wav': 2.0, 'zug_m0104_mic6.wav': 1.0}
    mixes: list[tuple[str, Callable[[], Clip]]] = []
    for host in HOSTS:
        if sq is None or host not in clips:
            continue
        for rel in ((-10.0,) if quick else (0.0, -10.0, -20.0)):
            mixes.append((f'{host[:14]} +kreischen {rel:.0f} dB',
                          lambda h=clips[host], r=rel, o=offsets[host]: mix(h, sq, o, r)))
    if sq is not None:
        # squeal that comes and goes: 1 s heard, 0.5 s not (alone, then in each pass-by at 0 dB)
        mixes.append((f'{SQUEAL_FILE[:14]} 1 s on 0.5 s off', lambda: intermittent(None, sq, 0.0, 0.0, 1.0, 0.5)))
        for host in HOSTS:
            if host in clips:
                mixes.append((f'{host[:14]} +kreischen 1/0.5 s 0 dB',
                              lambda h=clips[host], o=offsets[host]: intermittent(h, sq, o, 0.0, 1.0, 0.5)))
    if fl is not None and 'SR157.wav' in clips:
        for rel in ((-10.0,) if quick else (0.0, -10.0)):
            mixes.append((f'SR157.wav +zischen {rel:.0f} dB', lambda r=rel: mix(clips['SR157.wav'], fl, 14.0, r)))
    out += mixes
    for rate in ((16000,) if quick else (16000, 44100)):
        for name, build in mixes:
            if '-10 dB' not in name and '+zischen' not in name:
                continue   # the squeal mixes at -10 dB only: a few minutes in all
            out.append((f'{name} @{rate / 1000:g}k', lambda b=build, r=rate: resampled(b(), r)))
    if fl is not None:
        out.append((f'{FLANGING_FILE[:14]} reversed', lambda: reverse(fl)))
    # Recordings as phones and public archives hold them: through a lossy coder.
    for codec in CODECS:
        for name, c in clips.items():
            if codec == 'mp3' and c.fs not in MP3_RATES:
                continue
            out.append((f'{name[:14]} {codec}', lambda c=c, k=codec: Clip(coded(c.x, c.fs, k, tmp), c.fs, c.labels,
                                                                            c.tones)))
    # Recordings cut where the sound starts (no rolling noise before it: the flanging rule's relative
    # bounds have no baseline, its absolute bounds judge alone; see squeal_ros.detection.flanging).
    if fl is not None:
        start = min(a for a, _ in fl.labels['flanging'])
        out.append((f'{FLANGING_FILE[:14]} cut at {start:g} s', lambda: cut(fl, start)))
        if not quick:
            # the response applied to the whole recording, then cut (as the uncut tilt and air cases)
            for tag, gain in (('tilt-3', tilt(-3.0)), ('air +25 m', air(25.0))):
                out.append((f'{FLANGING_FILE[:14]} cut at {start:g} s {tag}',
                            lambda g=gain: cut(Clip(spectral(fl.x, fl.fs, g), fl.fs, fl.labels), start)))
    if sq is not None:
        start = min(a for a, _ in sq.labels['squeal'])
        out.append((f'{SQUEAL_FILE[:14]} cut at {start:g} s', lambda: cut(sq, start)))
    return out


def resampled(c: Clip, rate: int) -> Clip:
    return Clip(resample(c.x, c.fs, rate), rate, c.labels, c.tones)


def report(folder: _Path, quick: bool, only: str | None) -> None:
    labels = labels_of(folder)
    if labels is None:
        return
    clips = {}
    for name in sorted(labels):
        if (folder / name).is_file():
            w = read_wav(folder / name)
            clips[name] = Clip(w.samples.astype(float) / w.full_scale, int(w.sample_rate_hz), labels[name])
    print(f'recordings: {folder}; {common.speed_note()}')
    print(f'{"case":38s} {"fs Hz":>6s} {"sq fnd":>6s} {"f ok":>5s} {"false":>6s} {"fl fnd":>6s} {"sq->fl":>6s} '
          f'{"fl->sq":>6s} {"n sq":>4s} {"n fl":>4s} {"med s":>6s} {"foreign s":>8s} {"cpu s":>5s}')
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = _Path(tmp_name)
        if SQUEAL_FILE in clips:
            clips[SQUEAL_FILE].tones = frame_tones(analyse(clips[SQUEAL_FILE], tmp))
        for name, build in cases(clips, quick, tmp):
            if only is not None and only not in name:
                continue
            c = build()
            t0 = time.process_time()
            result = analyse(c, tmp)
            print(score_line(name, c, result, time.process_time() - t0, name.startswith(SQUEAL_FILE[:14])),
                  flush=True)
    print('shares in % of the labelled time (unscored excluded); f ok: share of the squeal found whose event\'s '
          'dominant frequency is within 1 % of a tonal peak the detector found in the unchanged '
          f'{SQUEAL_FILE} during the event; foreign s: duration of the squeal events at none of those '
          'frequencies, s; cpu s: process time of the analysis')


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('folder', nargs='?', type=_Path, default=DEFAULT_FOLDER)
    ap.add_argument('--quick', action='store_true', help='a subset: one noise SNR, one mix level, one rate')
    ap.add_argument('--only', metavar='SUBSTRING', help='only the cases whose name contains SUBSTRING')
    a = ap.parse_args()
    report(a.folder, a.quick, a.only)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
