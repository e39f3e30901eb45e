"""Tonal decision rules of the standards, applied frame by frame to narrowband spectra.

A candidate is a local maximum of the narrowband power (Pa^2 per bin, as in
:class:`squeal_ros.detection.spectrum.Frame`) between 400 Hz and 10 kHz that
stands out of the noise of its critical band. Each candidate is then judged
by switchable rules:

- Tone-to-noise ratio (ECMA-418-1 section 11 / ECMA-74 Annex D.9): the tone
  power W_t (the bins of the window's main lobe and first side lobes around
  the peak, less the noise that falls in them) against the noise power W_n of the critical band
  centred on the tone (the remaining bins of the band, scaled to the full
  critical bandwidth): ``TNR = 10 lg(W_t / W_n)``. The tone is prominent when
  TNR >= 8 dB for f >= 1 kHz and ``8 + 8.33 lg(1000 / f)`` dB below
  (ECMA-418-1, criterion of the TNR method).
- One-third-octave rule (ISO 1996-2:2007 Annex K, simplified method): the
  band containing the tone exceeds both adjacent bands by 15 dB (25-125 Hz),
  8 dB (160-400 Hz) or 5 dB (500 Hz-10 kHz), nominal mid-band frequencies;
  the peak must hold at least half of its band's power (the rule judges a
  band, and a noise peak next to a tone in the same band is no tone).
- A minimum tone level, dB re 20 uPa (or dBFS when the input is uncalibrated).

The rules are combined by ``any`` or ``all`` of the enabled rules; the level
and the peak-excess gate always apply. The minimum duration of a continuous
tone is judged by :mod:`squeal_ros.detection.tracking`.

A tone already found is followed with a lower bar (:meth:`TonalAnalyzer.continuations`):
through frames where it fails the rules above it continues as long as it stays
audible, by the audibility of ISO/PAS 20065:2016 (DIN 45681:2005, ISO 1996-2:2017
Annex J): ``dL = L_T - L_G - a_v > 0`` with the masking index
``a_v = -2 - lg(1 + (f / 502 Hz)^2.5)`` dB (:func:`masking_index_db`) and the
critical-band noise L_G from the band's lines without those more than 6 dB above
their mean, iterated (the standard's mean narrow-band level, robust to the skirt
of a tone that wanders within the frame).
"""
from __future__ import annotations

import math
from bisect import bisect_right
from collections.abc import Sequence
from dataclasses import dataclass
from itertools import accumulate

import numpy as np
from numpy.typing import ArrayLike, NDArray

from squeal_ros.acoustics import P_REF_PA, nominal_third_octave_hz, third_octave_edges_hz
from squeal_ros.detection.spectrum import interpolate_peak
from squeal_ros.validation import ParameterError, check_choice, check_int, check_real

__all__ = [
    'COMBINE', 'TonalAnalyzer', 'TonalConfig', 'ToneCandidates', 'critical_band_edges_hz',
    'critical_bandwidth_hz', 'harmonic_comb', 'masking_index_db', 'masked_noise_per_bin', 'third_octave_criterion_db',
    'third_octave_excess_db', 'tnr_criterion_db', 'tone_to_noise_ratio',
]

#: Ways of combining the enabled rules.
COMBINE = ('any', 'all')


def critical_bandwidth_hz(frequency_hz: ArrayLike) -> NDArray[np.float64]:
    """Critical bandwidth, Hz: ``25 + 75 (1 + 1.4 (f/1000)^2)^0.69``.

    Zwicker and Terhardt (1980), the formula of ECMA-74 Annex D.8 and
    ECMA-418-1 (about 100 Hz below 500 Hz, 162 Hz at 1 kHz, 914 Hz at 5 kHz).
    """
    f = np.asarray(frequency_hz, dtype=float)
    return 25.0 + 75.0 * (1.0 + 1.4 * (f / 1000.0) ** 2) ** 0.69


def critical_band_edges_hz(frequency_hz: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Lower and upper edges, Hz, of the critical band centred on a tone (ECMA-74 D.8).

    ``f1 = -df_c/2 + sqrt(df_c^2 + 4 f^2)/2``, ``f2 = f1 + df_c``: the band
    has the critical bandwidth and the tone at its geometric centre
    (f1 f2 = f^2).
    """
    f = np.asarray(frequency_hz, dtype=float)
    dfc = critical_bandwidth_hz(f)
    f1 = -0.5 * dfc + 0.5 * np.sqrt(dfc * dfc + 4.0 * f * f)
    return f1, f1 + dfc


def tnr_criterion_db(frequency_hz: ArrayLike) -> NDArray[np.float64]:
    """Prominence criterion of the tone-to-noise ratio, dB (ECMA-418-1).

    8 dB at and above 1 kHz, ``8 + 8.33 lg(1000 / f)`` below.
    """
    f = np.asarray(frequency_hz, dtype=float)
    return np.where(f >= 1000.0, 8.0, 8.0 + 8.33 * np.log10(1000.0 / np.maximum(f, 1e-9)))


def masking_index_db(frequency_hz: ArrayLike) -> NDArray[np.float64]:
    """Masking index a_v, dB: ``-2 - lg(1 + (f / 502 Hz)^2.5)`` (ISO/PAS 20065:2016, DIN 45681:2005).

    The level of a just audible tone over that of the masking noise in its critical band:
    about -2 dB at low frequencies, -2.8 dB at 1 kHz, -4.1 dB at 3.3 kHz, -6 dB at 20 kHz.
    """
    f = np.asarray(frequency_hz, dtype=float)
    return -2.0 - np.log10(1.0 + (f / 502.0) ** 2.5)


#: The masking noise of ISO/PAS 20065: lines more than 6 dB over the running mean are left out,
#: until the mean changes by at most 0.005 dB or fewer than 5 lines remain on a side of the tone.
_MASKING_EXCLUDE = 10.0 ** 0.6
_MASKING_TOLERANCE = 10.0 ** (0.005 / 10.0)
_MASKING_MIN_SIDE = 5
_MASKING_MAX_ITERATIONS = 50


def masked_noise_per_bin(lines: ArrayLike, n_below: int) -> float:
    """Mean noise power per line of a critical band, Pa^2, as ISO/PAS 20065:2016 takes it.

    The energy mean of the band's lines; then again without the lines more than 6 dB over the
    last mean, until it changes by at most 0.005 dB, or until fewer than 5 lines would remain on
    one side of the tone (the last mean is kept); NaN without lines.

    Args:
        lines: the band's line powers without the tone's own lines, Pa^2 (1-D).
        n_below: how many of them lie below the tone (the rest lie above).
    """
    x = np.asarray(lines, dtype=np.float64).tolist()
    return _masked_noise(x[:n_below], x[n_below:])


def _masked_noise(below: list[float], above: list[float]) -> float:
    """:func:`masked_noise_per_bin` of the lines below and above the tone (Python floats)."""
    n = len(below) + len(above)
    if n == 0:
        return math.nan
    # Each side sorted, with its running sums: the mean of the lines under a threshold is then two
    # bisections per iteration.
    values, sums, need = [], [], []
    for side in (below, above):
        v = sorted(side)
        values.append(v)
        sums.append([0.0, *accumulate(v)])
        need.append(min(_MASKING_MIN_SIDE, len(v)))
    m = (sums[0][-1] + sums[1][-1]) / n
    for _ in range(_MASKING_MAX_ITERATIONS):
        thr = _MASKING_EXCLUDE * m
        n_lo, n_hi = bisect_right(values[0], thr), bisect_right(values[1], thr)
        if n_lo < need[0] or n_hi < need[1]:
            break
        new = (sums[0][n_lo] + sums[1][n_hi]) / (n_lo + n_hi)
        if not new > 0.0:
            break
        done = m / _MASKING_TOLERANCE <= new <= m * _MASKING_TOLERANCE
        m = new
        if done:
            break
    return m


def third_octave_criterion_db(centres_hz: ArrayLike,
                              thresholds_db: tuple[float, float, float] = (15.0, 8.0, 5.0)) -> NDArray[np.float64]:
    """Required excess of a band over both neighbours, dB (ISO 1996-2:2007 Annex K).

    ``thresholds_db`` apply to nominal mid-band frequencies 25-125 Hz,
    160-400 Hz and 500 Hz-10 kHz; NaN outside 25 Hz-10 kHz (rule not defined).
    """
    nominal = nominal_third_octave_hz(centres_hz)
    low, mid, high = thresholds_db
    out = np.full(nominal.shape, np.nan)
    out[(nominal >= 25.0) & (nominal <= 125.0)] = low
    out[(nominal >= 160.0) & (nominal <= 400.0)] = mid
    out[(nominal >= 500.0) & (nominal <= 10000.0)] = high
    return out


def third_octave_excess_db(band_levels_db: ArrayLike) -> NDArray[np.float64]:
    """Excess of each band over the louder of its two neighbours, dB, along the last axis.

    ``min(L_i - L_{i-1}, L_i - L_{i+1})``; NaN for the first and last band
    (one neighbour missing).
    """
    lv = np.asarray(band_levels_db, dtype=float)
    out = np.full(lv.shape, np.nan)
    if lv.shape[-1] >= 3:
        mid = lv[..., 1:-1]
        out[..., 1:-1] = np.minimum(mid - lv[..., :-2], mid - lv[..., 2:])
    return out


def _sum_offsets(cb_lo: NDArray[np.intp], cb_hi: NDArray[np.intp], bins: NDArray[np.intp], half_width: int
                 ) -> NDArray[np.intp]:
    """The four bin offsets of :func:`_tnr_core`'s sums per peak, (n, 4): [cb_lo, cb_hi), then [k - h, k + h + 1)."""
    return np.stack((cb_lo, cb_hi, bins - half_width, bins + half_width + 1), axis=1).astype(np.intp)


def _tnr_core(power: NDArray[np.floating], row_starts: NDArray[np.intp], offsets: NDArray[np.intp], n_tone: int,
              n_rest: NDArray[np.intp], cb_width_bins: NDArray[np.float64], tail: bool = True
              ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Tone power, noise power per bin and critical-band noise of peaks of a batch of spectra.

    ``power`` is (n_frames, n_bins), C-contiguous; peak i lies in the row that starts at
    ``row_starts[i]`` of the flattened batch (its row times n_bins), its critical
    band the bins [offsets[i, 0], offsets[i, 1]) and its tone bins [offsets[i, 2], offsets[i, 3])
    (``n_tone`` of them; see :func:`_sum_offsets`); ``n_rest`` is the number of the band's other
    bins (at least 1). Returns (W_t, noise per bin, W_n) in Pa^2; W_t has the noise of its own bins
    removed. ``tail`` False: no band ends on the last bin of a row (the check is skipped).

    The band and tone sums are one ``add.reduceat`` in float64 over the
    flattened batch, four indices per peak; the segments between them are one element each or the
    bins between two peaks' bands, never more than the rows hold. Each sum
    depends only on its own bins, not on the batch the frame came in.
    """
    flat = power.reshape(-1)
    if row_starts.size == 0:
        e = np.zeros(0)
        return e, e, e
    idx = offsets + row_starts[:, None]
    if tail and idx.max() >= flat.size:
        flat = np.append(flat, 0.0)      # a band ending on the last bin of the last row
    sums = np.add.reduceat(flat, idx.reshape(-1), dtype=np.float64).reshape(-1, 4)
    w_cb, w_t = sums[:, 0], sums[:, 2]
    per_bin = np.maximum(w_cb - w_t, 0.0) / n_rest
    tone = w_t - n_tone * per_bin
    return tone, per_bin, per_bin * cb_width_bins


def _band_bins(frequencies_hz: NDArray[np.float64], f_lo: NDArray[np.float64], f_hi: NDArray[np.float64]
               ) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """Index range [lo, hi) of the bins whose centres lie in [f_lo, f_hi]."""
    lo = np.searchsorted(frequencies_hz, f_lo, side='left')
    hi = np.searchsorted(frequencies_hz, f_hi, side='right')
    return lo.astype(np.intp), hi.astype(np.intp)


def tone_to_noise_ratio(
    power_pa2: ArrayLike, frequencies_hz: ArrayLike, peak_bins: ArrayLike, half_width_bins: int = 4,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Tone-to-noise ratio of peaks of one narrowband spectrum (ECMA-74 Annex D.9).

    Args:
        power_pa2: 1-D bin powers, Pa^2 (PSD times bin width for noise).
        frequencies_hz: bin frequencies, Hz, uniformly spaced.
        peak_bins: indices of the tone peaks.
        half_width_bins: the tone occupies the peak bin +- this many bins
            (as :attr:`TonalConfig.tone_half_width_bins`: 4 = Hann main lobe and first side lobes).

    Returns:
        (TNR in dB, tone power W_t in Pa^2, critical-band noise W_n in Pa^2).
        W_n is the mean power of the band's other bins times the critical
        bandwidth in bins; W_t is the power of the tone bins less the noise in them.
    """
    p = np.asarray(power_pa2, dtype=float)
    f = np.asarray(frequencies_hz, dtype=float)
    k = np.atleast_1d(np.asarray(peak_bins, dtype=np.intp))
    h = check_int('half_width_bins', half_width_bins, 0, 16)
    if p.ndim != 1 or f.shape != p.shape:
        raise ParameterError('power_pa2', p.shape, 'a 1-D array shaped like frequencies_hz')
    if np.any((k - h < 0) | (k + h >= p.size)):
        raise ParameterError('peak_bins', k.tolist(), f'indices in [{h}, {p.size - 1 - h}]')
    df = f[1] - f[0]
    fk = f[k]
    lo_f, hi_f = critical_band_edges_hz(fk)
    lo, hi = _band_bins(f, lo_f, hi_f)
    tone, _, noise = _tnr_core(p[None, :], np.zeros_like(k), _sum_offsets(lo, hi, k, h), 2 * h + 1,
                               np.maximum(hi - lo - (2 * h + 1), 1), critical_bandwidth_hz(fk) / df)
    with np.errstate(divide='ignore', invalid='ignore'):
        tnr = 10.0 * np.log10(np.maximum(tone, 0.0) / noise)
    return tnr, tone, noise


@dataclass(frozen=True)
class TonalConfig:
    """Tonal detection rules (all levels dB re 20 uPa, or dBFS for uncalibrated input).

    Attributes:
        f_min_hz, f_max_hz: search band of tone peaks, Hz (the squeal band, 400 Hz-10 kHz).
        use_tnr: apply the ECMA-418-1 tone-to-noise-ratio rule.
        tnr_margin_db: added to the ECMA-418-1 criterion (positive: stricter).
        use_third_octave: apply the ISO 1996-2 Annex K one-third-octave rule.
        third_octave_thresholds_db: Annex K excesses for 25-125, 160-400,
            500-10k Hz, dB.
        combine: ``'any'`` (one enabled rule suffices) or ``'all'``.
        min_level_db: minimum tone level, dB.
        min_peak_excess_db: a candidate's peak bin must exceed the mean noise
            bin of its critical band by this much, dB (keeps noise maxima out).
        tone_half_width_bins: bins each side of the peak counted as tone
            (the Hann main lobe is +-2 bins; 4 also takes the first side
            lobes, 31-39 dB down, which would otherwise count as noise and
            cap the measured TNR near 30 dB).
        max_tones_per_frame: keep at most this many tonal peaks per frame
            (the loudest).
        continue_audibility_db: an open tone that passed the rules for
            ``tracking.min_strong_s`` continues through frames where its peak fails
            them while its audibility (ISO/PAS 20065 dL, see
            :meth:`TonalAnalyzer.continuations`) is at least this, dB; None: a tone
            continues only on peaks that pass the rules. 0 is the standard's just
            audible tone: a tone the ear still follows, masked by a louder pass-by or
            wandering in frequency within the frame, is one squeal, not several.
        comb_min_members, comb_tolerance: tones on a harmonic comb, at least this many
            consecutive multiples of a fundamental below ``f_min_hz`` (from its first
            harmonics in the band on) within this fraction of it, are the harmonics of a
            low-pitched source (a voice, a horn, an engine), not squeal: they are no
            candidates (:func:`harmonic_comb`); None: no such rule.
    """

    f_min_hz: float = 400.0
    f_max_hz: float = 10000.0
    use_tnr: bool = True
    tnr_margin_db: float = 0.0
    use_third_octave: bool = True
    third_octave_thresholds_db: tuple[float, float, float] = (15.0, 8.0, 5.0)
    combine: str = 'any'
    min_level_db: float = 30.0
    min_peak_excess_db: float = 10.0
    tone_half_width_bins: int = 4
    max_tones_per_frame: int = 12
    continue_audibility_db: float | None = 0.0
    comb_min_members: int | None = 3
    comb_tolerance: float = 0.03

    def __post_init__(self) -> None:
        lo = check_real('tonal.f_min_hz', self.f_min_hz, 20.0, 20000.0, unit='Hz')
        check_real('tonal.f_max_hz', self.f_max_hz, lo, 20000.0, lo_open=True, unit='Hz')
        for name in ('use_tnr', 'use_third_octave'):
            if not isinstance(getattr(self, name), bool):
                raise ParameterError(f'tonal.{name}', getattr(self, name), 'true or false')
        if not (self.use_tnr or self.use_third_octave):
            raise ParameterError('tonal.use_tnr', self.use_tnr, 'true when use_third_octave is false (no rule left)')
        check_real('tonal.tnr_margin_db', self.tnr_margin_db, -20.0, 40.0, unit='dB')
        if len(self.third_octave_thresholds_db) != 3:
            raise ParameterError('tonal.third_octave_thresholds_db', self.third_octave_thresholds_db,
                                 'three values (25-125, 160-400, 500-10k Hz)')
        for i, v in enumerate(self.third_octave_thresholds_db):
            check_real(f'tonal.third_octave_thresholds_db[{i}]', v, 0.0, 60.0, unit='dB')
        check_choice('tonal.combine', self.combine, COMBINE)
        check_real('tonal.min_level_db', self.min_level_db, -300.0, 200.0, unit='dB')
        check_real('tonal.min_peak_excess_db', self.min_peak_excess_db, 0.0, 60.0, unit='dB')
        check_int('tonal.tone_half_width_bins', self.tone_half_width_bins, 1, 8)
        check_int('tonal.max_tones_per_frame', self.max_tones_per_frame, 1, 200)
        if self.continue_audibility_db is not None:
            check_real('tonal.continue_audibility_db', self.continue_audibility_db, -10.0, 40.0, unit='dB')
        if self.comb_min_members is not None:
            check_int('tonal.comb_min_members', self.comb_min_members, 2, 50)
        check_real('tonal.comb_tolerance', self.comb_tolerance, 0.0, 0.25)


@dataclass(frozen=True)
class ToneCandidates:
    """Tonal peaks of a batch of frames, one entry per peak (structure of arrays).

    Attributes:
        row: index of the frame within the analysed batch.
        frequency_hz: interpolated peak frequency, Hz.
        level_db: tone level (W_t), dB re 20 uPa.
        power_pa2: tone power W_t, Pa^2.
        tnr_db: tone-to-noise ratio, dB.
        tnr_criterion_db: ECMA-418-1 criterion at the tone's bin (plus margin), dB.
        band_excess_db: Annex K excess of the tone's one-third-octave band, dB
            (NaN: undefined, or the peak holds less than half the band power).
        band_criterion_db: Annex K required excess, dB.
        prominence_db: the TNR when that rule is on, else the band excess, dB.
    """

    row: NDArray[np.intp]
    frequency_hz: NDArray[np.float64]
    level_db: NDArray[np.float64]
    power_pa2: NDArray[np.float64]
    tnr_db: NDArray[np.float64]
    tnr_criterion_db: NDArray[np.float64]
    band_excess_db: NDArray[np.float64]
    band_criterion_db: NDArray[np.float64]
    prominence_db: NDArray[np.float64]

    def __len__(self) -> int:
        return int(self.row.size)

    def select(self, mask: NDArray[np.bool_]) -> ToneCandidates:
        """The candidates where ``mask`` is true."""
        return ToneCandidates(*(getattr(self, name)[mask] for name in self.__dataclass_fields__))


class TonalAnalyzer:
    """Tonal peaks of batches of narrowband spectra on one frequency grid.

    Args:
        config: the :class:`TonalConfig`.
        frequencies_hz: bin frequencies of the spectra, Hz (uniform).
        band_centres_hz: one-third-octave centres of the band levels, Hz.
        window: the spectrum window (for the peak interpolation).
    """

    def __init__(self, config: TonalConfig, frequencies_hz: ArrayLike, band_centres_hz: ArrayLike,
                 window: str = 'hann') -> None:
        self.config = config
        f = np.asarray(frequencies_hz, dtype=float)
        self.frequencies_hz = f
        self.df = float(f[1] - f[0])
        self.window = window
        h = config.tone_half_width_bins
        lo_f, hi_f = critical_band_edges_hz(f)
        self._cb_lo, self._cb_hi = _band_bins(f, lo_f, hi_f)
        self._cb_width = critical_bandwidth_hz(f) / self.df
        # Search only where the whole critical band and the tone bins lie in the grid.
        ok = (f >= config.f_min_hz) & (f <= config.f_max_hz) & (lo_f >= f[0]) & (hi_f <= f[-1])
        idx = np.flatnonzero(ok)
        self._guard = h + 3
        self._b0 = max(int(idx[0]) if idx.size else f.size, self._guard + 3)
        self._b1 = min(int(idx[-1]) + 1 if idx.size else 0, f.size - self._guard - 3)
        centres = np.asarray(band_centres_hz, dtype=float)
        self.band_centres_hz = centres
        lo_b, hi_b = third_octave_edges_hz(centres)
        self._band_hi = hi_b
        self._band_of_bin = np.clip(np.searchsorted(hi_b, f), 0, max(centres.size - 1, 0))
        self._band_inside = (f >= lo_b[0]) & (f <= hi_b[-1]) if centres.size else np.zeros(f.size, bool)
        # Per bin: its band where that has both neighbours (else the nearest such band: any, its
        # excess is not used), and whether it has them and lies inside the bands (the band rule
        # can name the bin's peak).
        self._band_mid = np.clip(self._band_of_bin, 1, max(centres.size - 2, 1))
        self._band_excess_ok = self._band_inside & (self._band_of_bin >= 1) & (self._band_of_bin <= centres.size - 2)
        self._band_crit = third_octave_criterion_db(centres, config.third_octave_thresholds_db)
        self._excess_gate = 10.0 ** (config.min_peak_excess_db / 10.0)
        # The TNR criterion at each bin frequency (see analyse), dB.
        self._tnr_crit = tnr_criterion_db(f) + config.tnr_margin_db
        self._masking = masking_index_db(f)
        # For continuations(): per line, its critical band [lo, hi), width in lines and masking index
        # as Python numbers (it judges a handful of lines at a time, in scalar arithmetic).
        self._cb_rows = list(zip(self._cb_lo.tolist(), self._cb_hi.tolist(), self._cb_width.tolist(),
                                 self._masking.tolist()))
        # For _band_rule_maxima: per searched bin, the column of its band among the bands with both
        # neighbours (band j is column j - 1), where it has one (not outside the bands, not the
        # first or last band). Those bins are one run of searched bins [c0, c1) (the bands are
        # contiguous, a bin's band rises with its frequency), the bins of columns j0, j0 + 1, ...
        # in turn: _rule_bins = (c0, c1, j0, j1, bins per column j0..j1-1), None without such bins.
        # And the Annex K excess as a power ratio, a hair low so that rounding cannot drop a band
        # that the rule in dB passes (NaN: no rule).
        column = np.where(self._band_inside, self._band_of_bin, -1)[self._b0:max(self._b0, self._b1)] - 1
        runs = np.flatnonzero((column >= 0) & (column < centres.size - 2))
        self._rule_bins: tuple[int, int, int, int, NDArray[np.intp]] | None = None
        if runs.size:
            c0, c1 = int(runs[0]), int(runs[-1]) + 1
            j0, j1 = int(column[c0]), int(column[c1 - 1]) + 1
            self._rule_bins = (c0, c1, j0, j1, np.bincount(column[c0:c1] - j0, minlength=j1 - j0).astype(np.intp))
        self._lobe_offsets = np.arange(-h, h + 1)[:, None]   # the +- h bins of a peak, as a column
        with np.errstate(invalid='ignore'):
            self._band_gain = (10.0 ** (0.1 * self._band_crit[1:-1]) * (1.0 - 1e-9)) if centres.size >= 3 else None
        # Per bin, the four offsets of the tone-to-noise sums and the noise bins of its critical band.
        n_t = 2 * h + 1
        self._sum_at = _sum_offsets(self._cb_lo, self._cb_hi, np.arange(f.size), h)
        self._n_rest = np.maximum(self._cb_hi - self._cb_lo - n_t, 1)
        # Whether a searched bin's band can end on the last bin (the sums then need a padded row).
        self._sum_tail = bool(self._b1 > self._b0 and self._sum_at[self._b0:self._b1].max() >= f.size)

    def _band_rule_maxima(self, p: NDArray[np.floating], is_max: NDArray[np.bool_], bands_db: NDArray[np.float64]
                          ) -> tuple[NDArray[np.intp], NDArray[np.intp]] | None:
        """The local maxima (of ``is_max``, frames x searched bins of ``p``) that the band rule could
        pass: their one-third-octave band (``bands_db``, dB re 20 uPa) exceeds both neighbours by the
        Annex K criterion and the power of their +- h bins, an upper bound of the tone power W_t, is
        at least half the band's.

        Returns (frame rows, searched-bin columns) of these maxima; None when there is none or the
        band rule cannot make a candidate tonal on its own (switched off, or ``combine='all'``
        with the TNR rule on, which the guard bins stand for).
        """
        cfg = self.config
        if (self._band_gain is None or self._rule_bins is None or not cfg.use_third_octave
                or (cfg.combine == 'all' and cfg.use_tnr)):
            return None
        # Annex K in band powers (an empty band, -inf dB, is 0 Pa^2; no criterion: NaN, never true).
        # Over both neighbours at once: g a >= ... and g b >= ... is g max(a, b) (the product
        # rounds monotonically; a NaN fails either way).
        pw = 10.0 ** (0.1 * bands_db)
        mid = pw[:, 1:-1]
        standing = mid >= self._band_gain * np.maximum(pw[:, :-2], pw[:, 2:])
        if not standing.any():
            return None
        # The maxima in every band that stands out: the bands' flags spread over their run of bins
        # by one repeat (the same maxima, in the same row-then-bin order, as gathering each band's
        # bins).
        c0, c1, j0, j1, per_column = self._rule_bins
        inside = standing[:, j0:j1].repeat(per_column, axis=1)
        inside &= is_max[:, c0:c1]
        r, c = np.divmod(inside.reshape(-1).nonzero()[0], c1 - c0)
        c += c0
        k = c + self._b0
        # (2 h + 1, n) and summed over the first axis: row additions, far faster than short rows' sums.
        flat = np.ascontiguousarray(p).reshape(-1)
        lobe = flat.take(self._lobe_offsets + (r * p.shape[1] + k)[None, :]).sum(axis=0, dtype=np.float64)
        keep = lobe >= (0.5 * P_REF_PA**2) * pw.reshape(-1).take(r * pw.shape[1] + self._band_of_bin.take(k))
        return r[keep], c[keep]

    def continuations(self, power_pa2: ArrayLike, predicted_hz: Sequence[float], gates_hz: Sequence[float]
                      ) -> list[tuple[float, float, float, float] | None]:
        """Peaks of one spectrum that continue tones through a frame where they fail the rules.

        For each gate (a tone's predicted frequency ``predicted_hz[i]`` +- ``gates_hz[i]``, Hz) the
        largest line inside it continues the tone if it is the largest of its own +- h lines (not
        the skirt of a peak beside the gate), lies in the searched band (its critical band inside
        the grid), exceeds the masking noise line by ``min_peak_excess_db`` (the candidates' gate),
        its tone level W_t is at least ``min_level_db``, and it is audible by
        ``continue_audibility_db`` (None: no continuation):
        dL = 10 lg(W_t / W_G) - a_v (ISO/PAS 20065:2016: L_T - L_G - a_v, :func:`masking_index_db`),
        with W_G the masking noise per line (:func:`masked_noise_per_bin` over the critical band's
        lines other than the +- h tone lines) times the critical bandwidth in lines, and W_t the
        power of the +- h lines less that noise in them. Its frequency is the centroid, over the
        noise, of the run of lines around the peak inside the gate that stand 6 dB over the masking
        noise (the lines ISO/PAS 20065 gives the tone): a tone that wanders within the frame
        spreads over many lines and its largest one lies anywhere in the spread, while the first
        moment of the spectrum is its mean frequency over the frame.

        Noise alone seldom passes (5.9 Hz lines, h = 4): W_t must reach 11.8, 14.5 and 36 times
        the mean noise line at 500 Hz, 1 kHz and 3.3 kHz, which the sum of 9 lines of Gaussian
        noise does with probabilities 1e-3, 2e-4 and 1e-11 per line (5e-3, 1e-3 and 5e-10 when the
        masking noise reads 10 % low, as the 6 dB exclusion leaves it on pure noise, and more where
        a narrow critical band leaves few lines to estimate it: 19 at 1 kHz); the peak-excess gate
        (a line 10 times the masking noise: e^-9 = 1e-4 per line) keeps such maxima out; and a
        track must find a line at least every ``max_gap_frames + 1`` frames to live on.

        Args:
            power_pa2: 1-D line powers, Pa^2 (a row of :meth:`analyse`'s input).
            predicted_hz, gates_hz: per tone, its expected frequency and the gate half width, Hz.

        Returns:
            Per gate, (frequency Hz, level dB, power W_t Pa^2, W_t / W_G in dB) of its continuing
            peak, or None; a line continues one gate at most (the first).
        """
        margin = self.config.continue_audibility_db
        out: list[tuple[float, float, float, float] | None] = [None] * len(predicted_hz)
        if margin is None:
            return out
        p = np.asarray(power_pa2)
        f0, df, h = float(self.frequencies_hz[0]), self.df, self.config.tone_half_width_bins
        lo_bin, hi_bin = max(self._b0, h + 1), min(self._b1, p.size - h - 1)
        min_level, excess_gate = self.config.min_level_db, self._excess_gate
        seen: set[int] = set()
        for i, (fp, gate) in enumerate(zip(predicted_hz, gates_hz)):
            a = max(lo_bin, math.ceil((fp - gate - f0) / df))
            b = min(hi_bin, math.floor((fp + gate - f0) / df) + 1)
            if b <= a:
                continue
            k = a + int(p[a:b].argmax())
            lo, hi, cb_width, masking = self._cb_rows[k]
            # The critical band as Python floats: a few dozen lines, judged with scalar arithmetic
            # (numpy's cost per call would be most of the work on arrays this short).
            band = p[lo:hi].tolist()
            c = k - lo
            if c < h or c + h >= len(band):
                continue   # a critical band narrower than the tone's lines (a coarse grid): not judged
            pk = band[c]
            lines = band[c - h:c + h + 1]
            if k in seen or pk < max(lines):
                continue   # the gate's largest line is the skirt of a peak beside it, or already taken
            noise = _masked_noise(band[:c - h], band[c + h + 1:])
            tone = sum(lines) - (2 * h + 1) * noise
            if not (noise > 0.0 and tone > 0.0) or pk < excess_gate * noise:
                continue   # the peak-excess gate of the candidates, against the masking noise
            level = 10.0 * math.log10(tone / P_REF_PA**2)
            tnr = 10.0 * math.log10(tone / (noise * cb_width))
            if level < min_level or tnr - masking < margin:
                continue
            thr = _MASKING_EXCLUDE * noise
            run_lo, run_hi = c, c + 1
            while run_lo + lo > a and band[run_lo - 1] > thr:
                run_lo -= 1
            while run_hi + lo < b and band[run_hi] > thr:
                run_hi += 1
            weights = [v - noise for v in band[run_lo:run_hi]]
            centre = sum(w * j for w, j in zip(weights, range(run_lo, run_hi))) / sum(weights)
            seen.add(k)
            out[i] = (f0 + df * (lo + centre), level, tone, tnr)
        return out

    def analyse(self, power_pa2: ArrayLike, band_levels_db: ArrayLike) -> ToneCandidates:
        """Tonal peaks of a batch of spectra.

        Args:
            power_pa2: (n_frames, n_bins) bin powers, Pa^2 (float32 or float64; the
                sums of the tone-to-noise ratio are taken in float64).
            band_levels_db: (n_frames, n_bands) one-third-octave levels, dB re 20 uPa.

        Returns:
            The peaks that pass the gates and the combined rules, at most
            ``max_tones_per_frame`` per frame, ordered by frame then frequency.
        """
        cfg = self.config
        p = np.atleast_2d(np.asarray(power_pa2))
        if p.dtype not in (np.float32, np.float64):
            p = p.astype(np.float64)
        n_frames = p.shape[0]
        b0, b1 = self._b0, self._b1
        if b1 <= b0 or n_frames == 0:
            return _empty()
        core = p[:, b0:b1]
        # Local maxima, P_k > P_k-1 and P_k >= P_k+1, from one comparison of neighbours: with
        # rises[k] = P_k > P_k-1, a maximum is rises[k] and not rises[k + 1] (bools: >). The same
        # mask but where P_k+1 is NaN (called a maximum here, not by P_k >= P_k+1): that bin is
        # among the peak's tone and band bins, so its sums are NaN and the excess and level gates
        # drop it, as the band rule drops its NaN lobe (the same candidates for any input).
        rises = p[:, b0:b1 + 1] > p[:, b0 - 1:b1]
        is_max = rises[:, :-1] > rises[:, 1:]
        # Cheap pre-filter before the critical-band sums: a tone's lobe (+- h bins, a few more
        # when a glide smears it) stands 10 dB over the bins h + 3 and h + 6 away. A tone that passes the
        # TNR rule (>= 8 dB: its peak bin is >= 19 dB over the mean noise bin even in the
        # narrowest critical band searched, 19 bins at 400 Hz) fails this only if a noise bin
        # 9 dB over its mean sits there (probability e^-8 per guard bin). Noise maxima pass with
        # probability about 1/121 (two exponential ratios above 10), 1/121^2 with the second pair
        # of guard bins 3 bins further out: pure noise then rarely reaches the sums below.
        # A tone whose frequency wanders by tens of Hz within the frame (frequency modulation of a
        # squeal: 60-150 Hz wide at 3.3 kHz in a real recording) spreads over 10-25 bins: its skirt
        # fills the guard bins and the +-h tone bins miss much of it, so only the band rule, which
        # judges the band's power whatever its spread, can see it. The guard bins must not hide it
        # from that rule: maxima go on to the rules where their band stands out of its neighbours
        # by the Annex K criterion (broadband noise rarely makes a band do that) and their +- h
        # bins could hold half the band's power, as the rule requires.
        bands = np.atleast_2d(np.asarray(band_levels_db, dtype=float))
        band_maxima = self._band_rule_maxima(p, is_max, bands)
        # All four guard bins below a tenth of the peak: their maximum is (a NaN fails either way).
        # The maximum in two steps: pair[j] = max(P_j, P_j+3), so that pair[k - g - 3] holds the
        # two guard bins below bin k and pair[k + g] the two above (the same four values).
        g, g3 = self._guard, self._guard + 3
        pair = np.maximum(p[:, b0 - g3:b1 + g], p[:, b0 - g:b1 + g3])
        guard = np.maximum(pair[:, :b1 - b0], pair[:, g + g3:g + g3 + b1 - b0])
        is_max &= guard < 0.1 * core
        if band_maxima is not None:
            is_max[band_maxima] = True
        # nonzero of the flat mask and divmod: np.nonzero on a 2-D mask costs several times more.
        rows, bins = np.divmod(is_max.reshape(-1).nonzero()[0], b1 - b0)
        if rows.size == 0:
            return _empty()
        bins += b0
        h = cfg.tone_half_width_bins
        # Single bins of the peaks by flat index (p[rows, bins]: the same values; 2-D fancy indexing
        # costs several times more on these short index arrays).
        p = np.ascontiguousarray(p)
        flat = p.reshape(-1)
        row_starts = rows * p.shape[1]
        flat_at = row_starts + bins
        tone, per_bin, noise = _tnr_core(p, row_starts, self._sum_at.take(bins, axis=0), 2 * h + 1,
                                         self._n_rest.take(bins), self._cb_width.take(bins), self._sum_tail)
        with np.errstate(divide='ignore', invalid='ignore'):
            # The float32 peak is compared in float64 (numpy's promotion); the level is NaN or -inf
            # exactly where tone <= 0, which the level bound (finite) then drops.
            keep = flat.take(flat_at) >= self._excess_gate * per_bin
            level = 10.0 * np.log10(tone / P_REF_PA**2)
        keep &= level >= cfg.min_level_db
        rows, bins, tone, noise, level = rows[keep], bins[keep], tone[keep], noise[keep], level[keep]
        flat_at = flat_at[keep]
        if rows.size == 0:
            return _empty()
        # The criterion at the bin frequency: the interpolation moves f by half a bin at most,
        # which changes 8.33 lg(1000/f) by < 0.03 dB; the frequency is interpolated below, for
        # the tones that passed only.
        tnr = 10.0 * np.log10(tone / noise)
        tnr_crit = self._tnr_crit[bins]
        if self.band_centres_hz.size >= 3:
            band = self._band_of_bin.take(bins)
            # [rows, band] and its neighbours by flat index, as above: third_octave_excess_db at the
            # peaks' bands only (the first and last band have no excess: NaN, by _band_excess_ok;
            # their index is moved inside so that the neighbours exist).
            levels = bands.reshape(-1)
            band_at = rows * bands.shape[1] + self._band_mid.take(bins)
            mid = levels.take(band_at)
            excess = np.minimum(mid - levels.take(band_at - 1), mid - levels.take(band_at + 1))
            # The rule judges a band; it names this peak only if the peak holds at least half
            # the band's power, so that a noise peak sharing a band with a tone is not called tonal.
            band_power = 10.0 ** (mid / 10.0) * P_REF_PA**2
            excess = np.where(self._band_excess_ok.take(bins) & (tone >= 0.5 * band_power), excess, np.nan)
            band_crit = self._band_crit.take(band)
        else:
            excess = np.full(rows.size, np.nan)
            band_crit = np.full(rows.size, np.nan)
        passed = tnr >= tnr_crit if cfg.use_tnr else None
        if cfg.use_third_octave:
            band_rule = excess >= band_crit   # NaN: False (numpy's comparisons raise no FP warnings)
            passed = band_rule if passed is None else (passed | band_rule if cfg.combine == 'any'
                                                       else passed & band_rule)
        assert passed is not None   # TonalConfig: at least one rule
        idx = passed.nonzero()[0]
        if idx.size == 0:
            return _empty()
        # Two maxima within one tone's lobe (a tone switched on or off inside the window has a
        # broadened, rippled lobe) are one tone: keep the stronger peak bin (their W_t share the lobe).
        rows, bins, flat_at = rows[idx], bins[idx], flat_at[idx]
        if idx.size > 1:
            close = (rows[1:] == rows[:-1]) & (bins[1:] - bins[:-1] <= h)
            if close.any():
                peak = flat.take(flat_at)
                drop = np.where(peak[1:] > peak[:-1], np.arange(idx.size - 1), np.arange(1, idx.size))
                keep = np.ones(idx.size, bool)
                keep[drop[close]] = False
                idx, rows, bins, flat_at = idx[keep], rows[keep], bins[keep], flat_at[keep]
        # The peak offset d in bins. Hann: Grandke's estimate of interpolate_peak straight from the
        # peak bins (only d is needed). Other windows: interpolate_peak takes one 1-D spectrum, so
        # it gets the (k-1, k, k+1) triplets of the peaks side by side, peak i at index 3i+1, and d
        # is taken back out; d is rounded to 1e-6 bin so that the rounding of 3i+1+d (which depends
        # on i, i.e. on how the stream was cut into blocks) cannot change the result (Hann's d is
        # rounded alike: the frequencies of both ways agree).
        if self.window == 'hann':
            # The bins k-1, k, k+1 of every peak by one take, converted to float64 once.
            tri = flat.take(flat_at[:, None] + _TRIPLET).astype(np.float64)
            offset = _hann_offset_bins(tri[:, 0], tri[:, 1], tri[:, 2])
        else:
            triplets = p[rows[:, None], bins[:, None] + np.array([-1, 0, 1])].ravel().astype(np.float64)
            at = 3 * np.arange(rows.size) + 1
            pos, _ = interpolate_peak(triplets, at, 1.0, 0.0, self.window)
            offset = np.asarray(pos) - at
        freq = self.frequencies_hz[0] + (bins + offset.round(6)) * self.df   # np.round's method
        tnr, excess = tnr[idx], excess[idx]
        out = ToneCandidates(rows, freq, level[idx], tone[idx], tnr, tnr_crit[idx], excess, band_crit[idx],
                             tnr if cfg.use_tnr else excess)
        if cfg.comb_min_members is not None:
            out = self._without_combs(out)
        return _limit_per_frame(out, cfg.max_tones_per_frame)

    def _without_combs(self, c: ToneCandidates) -> ToneCandidates:
        """The candidates less those on a harmonic comb of a fundamental below the search band
        (:func:`harmonic_comb`), frame by frame (only frames with enough candidates are looked at)."""
        cfg = self.config
        n_min = cfg.comb_min_members
        assert n_min is not None
        counts = np.bincount(c.row)
        rows = np.flatnonzero(counts >= n_min)
        if rows.size == 0:
            return c
        keep = np.ones(len(c), bool)
        starts = np.searchsorted(c.row, rows)
        freqs = c.frequency_hz.tolist()
        for r0, n in zip(starts.tolist(), counts[rows].tolist()):
            flags = harmonic_comb(freqs[r0:r0 + n], cfg.f_min_hz, n_min, cfg.comb_tolerance)
            if any(flags):
                keep[r0:r0 + n] &= ~np.asarray(flags)
        return c if keep.all() else c.select(keep)


def harmonic_comb(frequencies_hz: Sequence[float], max_fundamental_hz: float, min_members: int = 3,
                  tolerance: float = 0.03) -> list[bool]:
    """Which of one frame's tones (Hz, ascending) lie on the harmonic series of a low-pitched source.

    A comb is a run of at least ``min_members`` consecutive multiples k f0, (k + 1) f0, ... of one
    fundamental f0 < ``max_fundamental_hz``, each tone within ``tolerance`` f0 of its multiple,
    that starts within the first three multiples at or above ``max_fundamental_hz`` (a source's
    harmonic series is strongest at its low harmonics; three tones spaced by any d at high k, the
    sidebands of an amplitude-modulated tone, fit multiples of some f0 near d to within f0 / k).
    Candidate fundamentals come from the spacings of the tones, each taken as exact on its lower
    tone (f0 = f_i / round(f_i / (f_j - f_i))), so that the error of a spacing does not grow with k.

    A squealing wheel sounds at its modes, which lie in the squeal band (400 Hz-10 kHz; Thompson
    et al. 2016): its tones are inharmonic to one another, and the harmonics of a squeal tone are
    spaced by its own frequency, at least the band's lower edge. A dense series of harmonics of a
    fundamental below the band (a voice at 85-255 Hz, a horn's lower note, an engine) is another
    source, even where each of its harmonics passes the tonal rules.
    """
    f = list(frequencies_hz)
    n = len(f)
    out = [False] * n
    if n < min_members:
        return out
    for i in range(n - 1):
        for j in range(i + 1, n):
            d = f[j] - f[i]
            if d >= max_fundamental_hz:
                break
            if d <= 0.0 or (out[i] and out[j]):
                continue
            f0 = f[i] / max(1, round(f[i] / d))
            if f0 >= max_fundamental_hz:
                continue
            on: dict[int, int] = {}
            for m in range(n):
                k = round(f[m] / f0)
                if k >= 1 and abs(f[m] - k * f0) <= tolerance * f0:
                    on.setdefault(k, m)
            lowest = math.ceil(max_fundamental_hz / f0) + 2   # the latest harmonic a comb may start at
            run: list[int] = []
            for k in sorted(on) + [-1]:
                if run and k == run[-1] + 1:
                    run.append(k)
                    continue
                if len(run) >= min_members and run[0] <= lowest:
                    for r in run:
                        out[on[r]] = True
                run = [k]
    return out


def _hann_offset_bins(left: NDArray[np.floating], centre: NDArray[np.floating], right: NDArray[np.floating]
                      ) -> NDArray[np.float64]:
    """Offset of a Hann-windowed sine from its peak bin, bins, from the powers of the bins k-1, k, k+1.

    The arithmetic of :func:`~squeal_ros.detection.spectrum.interpolate_peak` (Grandke: d = +-(2 r - 1) /
    (r + 1), r the amplitude ratio of the larger neighbour to the peak), in float64.
    """
    pl, pr = np.asarray(left, dtype=np.float64), np.asarray(right, dtype=np.float64)
    pc = np.maximum(np.asarray(centre, dtype=np.float64), _TINY)
    up = pr >= pl
    r = np.sqrt(np.where(up, pr, pl) / pc)
    # np.minimum(np.maximum(...)): np.clip's values (NaN stays NaN) without its wrapper's cost.
    d = np.minimum(np.maximum((2.0 * r - 1.0) / (r + 1.0), 0.0), 1.0)
    return np.where(up, d, -d)


#: Offsets of the bins k-1, k, k+1 of a peak at bin k.
_TRIPLET = np.array([-1, 0, 1], dtype=np.intp)

#: The smallest normal float64 (np.finfo(float).tiny, which costs a lookup of tens of microseconds per call).
_TINY = float(np.finfo(np.float64).tiny)


def _empty() -> ToneCandidates:
    e = np.zeros(0)
    return ToneCandidates(np.zeros(0, np.intp), e, e, e, e, e, e, e, e)


def _limit_per_frame(c: ToneCandidates, max_per_frame: int) -> ToneCandidates:
    """Keep the ``max_per_frame`` loudest peaks of each frame, then order by (frame, frequency)."""
    if len(c) <= max_per_frame or np.bincount(c.row).max() <= max_per_frame:
        return c
    order = np.lexsort((-c.level_db, c.row))
    rows = c.row[order]
    first = np.searchsorted(rows, rows, side='left')
    rank = np.arange(rows.size) - first
    chosen = order[rank < max_per_frame]
    chosen = chosen[np.lexsort((c.frequency_hz[chosen], c.row[chosen]))]
    mask = np.zeros(len(c), bool)
    mask[chosen] = True
    # select() keeps the original order, which is by frame then bin, i.e. by frequency.
    return c.select(mask)
