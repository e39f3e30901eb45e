"""Flanging noise: broadband high-frequency noise without a tonal peak.

Thompson et al. 2016 (curve squeal review, section 1) separate tonal curve
squeal from the "more intermittent, higher frequency noise that is
sometimes called flanging noise": a broadband, noise-like sound of the
flange rubbing the gauge face, with its energy at a few kHz up to 10 kHz.
The rule judges the *broadband floor* of each frame, not its total power:
the mean bin power of 500 Hz sub-bands estimated from their median (a
Hann periodogram bin of noise is exponentially distributed: mean = median
/ ln 2), which ignores every narrow peak with its skirts and harmonics,
detected or not. A squeal tone above 3 kHz therefore neither makes nor
hides flanging. Per frame:

- tonal fraction: the share of the high-band power [split, high] above the
  floor; at most ``max_tonal_fraction`` (no narrow peaks holding as much
  power as the noise: a squealing frame is squeal, not flanging);
- ratio: floor power of the high band over that of the low band [low,
  split), dB;
- slope: the high band's floor across the band, dB per octave. Rolling
  noise falls above a few kHz about as f^-4 (the contact filter; 1/f over
  (1 + (f/f_c)^3) in :func:`squeal_ros.detection.synthetic.rolling_noise`),
  -12 dB per octave; the flange's broadband noise is flat or falls slowly.

The floors are averaged over the last ``smooth_s`` (0.15 s, three frames): the rule judges
the spectral shape of a noise, whose estimate from one frame scatters; the events are placed at
the centre of the frames averaged.

A run starts on a frame with ratio >= ``min_ratio_db`` and slope >=
``min_slope_db_per_octave`` and continues (the noise fluctuates: it is
amplitude-modulated and intermittent) while frames keep the weaker
``hold_*`` bounds, bridging gaps up to ``max_gap_s``; a run is an event when
it lasts ``min_duration_s``. For ``resume_s`` after an event, frames within
the hold bounds start a new run: flanging once heard resumes at the next
wheelset without having to pass the start bounds again. The defaults place the bounds between the two
sources: rolling noise with its corner at 1.5 kHz (the synthetic model)
gives a ratio of -15.3 dB and a slope of -12 dB per octave; a run starts
at a ratio of -6 dB and a slope of -6 dB per octave (f^-2) or flatter, and
holds while the ratio stays above that of rolling noise (-15 dB) and the
slope above -9 dB per octave (f^-3).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numpy.typing import ArrayLike, NDArray

from squeal_ros.acoustics import P_REF_PA
from squeal_ros.detection.tracking import Event
from squeal_ros.validation import ParameterError, check_real

__all__ = ['FlangingAnalyzer', 'FlangingConfig', 'FlangingFeatures', 'FlangingSegmenter', 'flanging_features']


@dataclass(frozen=True)
class FlangingConfig:
    """Flanging rule.

    Attributes:
        enabled: report flanging at all.
        low_hz, split_hz, high_hz: the low band [low, split) and the high
            band [split, high], Hz.
        min_ratio_db: high-band over low-band broadband power that starts a
            flanging run, dB.
        min_slope_db_per_octave: broadband spectral slope of the high band
            that starts a run, dB per octave.
        hold_ratio_db, hold_slope_db_per_octave: the weaker bounds that keep
            an open run going, dB and dB per octave.
        max_tonal_fraction: largest share of the high-band power in narrow
            peaks above the broadband floor, 0-1 (start and hold).
        min_level_db: minimum broadband high-band level, dB re 20 uPa (or dBFS).
        min_duration_s: minimum event duration, s.
        max_gap_s: longest gap inside one event, s.
        resume_s: for this long after a flanging event ended, frames within
            the hold bounds start a new one, s (flanging is intermittent: it
            resumes at the next wheelset or bogie once it has been heard).
        floor_width_hz: width of the sub-bands whose median gives the broadband floor, Hz.
        smooth_s: the floors are averaged over the frames of this trailing time, s.
    """

    enabled: bool = True
    low_hz: float = 400.0
    split_hz: float = 3000.0
    high_hz: float = 10000.0
    min_ratio_db: float = -6.0
    min_slope_db_per_octave: float = -6.0
    hold_ratio_db: float = -15.0
    hold_slope_db_per_octave: float = -9.0
    max_tonal_fraction: float = 0.5
    min_level_db: float = 30.0
    min_duration_s: float = 0.2
    max_gap_s: float = 0.3
    resume_s: float = 1.0
    floor_width_hz: float = 500.0
    smooth_s: float = 0.15

    def __post_init__(self) -> None:
        if not isinstance(self.enabled, bool):
            raise ParameterError('flanging.enabled', self.enabled, 'true or false')
        lo = check_real('flanging.low_hz', self.low_hz, 0.0, 20000.0, unit='Hz')
        sp = check_real('flanging.split_hz', self.split_hz, lo, 20000.0, lo_open=True, unit='Hz')
        check_real('flanging.high_hz', self.high_hz, sp, 48000.0, lo_open=True, unit='Hz')
        r = check_real('flanging.min_ratio_db', self.min_ratio_db, -40.0, 40.0, unit='dB')
        s = check_real('flanging.min_slope_db_per_octave', self.min_slope_db_per_octave, -40.0, 40.0,
                       unit='dB per octave')
        check_real('flanging.hold_ratio_db', self.hold_ratio_db, -40.0, r, unit='dB')
        check_real('flanging.hold_slope_db_per_octave', self.hold_slope_db_per_octave, -40.0, s,
                   unit='dB per octave')
        check_real('flanging.max_tonal_fraction', self.max_tonal_fraction, 0.0, 1.0)
        check_real('flanging.min_level_db', self.min_level_db, -300.0, 200.0, unit='dB')
        check_real('flanging.min_duration_s', self.min_duration_s, 0.0, 60.0, unit='s')
        check_real('flanging.max_gap_s', self.max_gap_s, 0.0, 10.0, unit='s')
        check_real('flanging.resume_s', self.resume_s, 0.0, 60.0, unit='s')
        check_real('flanging.floor_width_hz', self.floor_width_hz, 20.0, 2000.0, unit='Hz')
        check_real('flanging.smooth_s', self.smooth_s, 0.0, 2.0, unit='s')


@dataclass(frozen=True)
class FlangingFeatures:
    """Per-frame flanging features of a batch (arrays over frames).

    Attributes:
        ratio_db: broadband high-band over low-band power, dB.
        high_level_db: broadband high-band level, dB re 20 uPa.
        slope_db_per_octave: broadband spectral slope across the high band, dB per octave.
        tonal_fraction: share of the high-band power above the broadband floor (narrow peaks), 0-1.
        centroid_hz: power-weighted mean frequency of the broadband high band, Hz.
        start: the frame may start a flanging run.
        hold: the frame may continue an open run.
    """

    ratio_db: NDArray[np.float64]
    high_level_db: NDArray[np.float64]
    slope_db_per_octave: NDArray[np.float64]
    tonal_fraction: NDArray[np.float64]
    centroid_hz: NDArray[np.float64]
    start: NDArray[np.bool_]
    hold: NDArray[np.bool_]


#: The floor's median is taken over every STEP-th bin: Hann-windowed bins of white noise three or
#: more apart are uncorrelated (the squared window has Fourier coefficients at 0, +-1 and +-2 bins
#: only: correlation -2/3, 1/6, 0 at 1, 2, 3 bins), so this keeps the statistics of the median of
#: independent samples and costs a quarter.
_STEP = 4


@lru_cache(maxsize=32)
def _grid(f0: float, df: float, n: int, lo: float, hi: float, width: int) -> tuple[int, int, NDArray[np.float64]]:
    """First bin, number of sub-bands and sub-band centres, Hz, of [lo, hi) on a uniform grid."""
    f = f0 + df * np.arange(n)
    i0, i1 = (int(i) for i in np.searchsorted(f, [lo, hi]))
    n_sub = (i1 - i0) // (_STEP * width)
    centres = f[i0:i0 + _STEP * n_sub * width:_STEP].reshape(n_sub, width).mean(axis=1)
    return i0, n_sub, centres


def _floor(p: NDArray[np.floating], f: NDArray[np.float64], lo: float, hi: float, width: int
           ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Broadband floor of the bins in [lo, hi): per sub-band mean bin power (frames, sub-bands), the
    sub-band centres, Hz, and the total power of the sub-bands' bins per frame.

    A Hann periodogram bin of Gaussian noise is exponentially distributed, so the mean bin power of
    a sub-band is its median over ln 2; the median ignores every narrow peak with its skirts (and
    harmonics, and tones too weak to be detected) as long as they hold fewer than half the bins.
    ``width`` is the (odd) number of bins sampled per sub-band, every ``_STEP``-th.
    """
    i0, n_sub, centres = _grid(float(f[0]), float(f[1] - f[0]), f.size, lo, hi, width)
    span = _STEP * n_sub * width
    total = p[:, i0:i0 + span].sum(axis=1, dtype=np.float64)
    if n_sub < 1:
        return np.zeros((p.shape[0], 0)), centres, total
    seg = p[:, i0:i0 + span:_STEP].reshape(p.shape[0], n_sub, width)
    k = width // 2
    mean = np.partition(seg, k, axis=2)[:, :, k].astype(np.float64) / math.log(2.0)
    return mean, centres, total


def _trailing_mean(history: NDArray[np.float64], new: NDArray[np.float64], n: int,
                   seen: int) -> NDArray[np.float64]:
    """Mean of each new row and the up to ``n - 1`` rows before it; ``history`` holds the last
    ``n - 1`` rows of earlier batches (zeros before the stream's first row) and ``seen`` counts the
    rows before ``new``. Every row's mean adds the same rows in the same order whatever the batch
    it came in, so the result does not depend on how the stream was cut into blocks."""
    stack = np.concatenate([history, new])
    k = new.shape[0]
    acc = stack[n - 1:n - 1 + k].copy()
    for o in range(1, n):
        acc += stack[n - 1 - o:n - 1 - o + k]
    count = np.minimum(seen + 1 + np.arange(k), n)
    return acc / count[:, None]


class FlangingAnalyzer:
    """Per-frame flanging features of a stream of spectra, the broadband floors averaged over the
    last ``config.smooth_s`` (the rule judges the noise's spectral shape, whose estimate from one
    frame scatters; the trailing mean carries across batches).

    Args:
        config: the rule.
        frequencies_hz: bin frequencies of the spectra, Hz (uniform, sorted).
        hop_s: frame hop, s; None: no averaging.
    """

    def __init__(self, config: FlangingConfig, frequencies_hz: ArrayLike, hop_s: float | None = None) -> None:
        self.config = config
        self.frequencies_hz = np.asarray(frequencies_hz, dtype=float)
        self.n_smooth = 1 if hop_s is None else max(1, int(round(config.smooth_s / hop_s)))
        #: The trailing mean describes the time this much before the newest frame, s (the centre of
        #: the frames averaged): flanging events are placed there.
        self.delay_s = 0.0 if hop_s is None else 0.5 * (self.n_smooth - 1) * hop_s
        self._history: NDArray[np.float64] | None = None
        self._seen = 0
        f = self.frequencies_hz
        # Sub-band width of the floor, bins sampled (odd, at least 9).
        self._width = max(9, int(round(config.floor_width_hz / (_STEP * (f[1] - f[0])))) | 1) if f.size > 1 else 9
        self._bins: tuple[NDArray[np.intp], int, int, int, int, NDArray[np.float64]] | None = None

    def push(self, power_pa2: ArrayLike) -> FlangingFeatures:
        """Features of a batch of spectra, (n_frames, n_bins) bin powers in Pa^2."""
        config = self.config
        p = np.atleast_2d(np.asarray(power_pa2))
        if p.dtype not in (np.float32, np.float64):
            p = p.astype(np.float64)
        n = p.shape[0]
        width = self._width
        low, high, centres, high_total = self._floors(p)
        if low.shape[1] < 1 or high.shape[1] < 2:
            # The sample rate leaves no high band (fs/2 below the split): no flanging can be seen.
            nan = np.full(n, np.nan)
            no = np.zeros(n, bool)
            return FlangingFeatures(nan, np.full(n, -np.inf), nan, nan, nan, no, no)
        if self.n_smooth > 1:
            # One array for the three floors: one trailing mean.
            nl, nh = low.shape[1], high.shape[1]
            both = np.concatenate([low, high, high_total[:, None]], axis=1)
            if self._history is None or self._history.shape[1] != both.shape[1]:
                self._history = np.zeros((self.n_smooth - 1, both.shape[1]))
            mean = _trailing_mean(self._history, both, self.n_smooth, self._seen)
            self._history = np.concatenate([self._history, both])[-(self.n_smooth - 1):]
            self._seen += n
            low, high, high_total = mean[:, :nl], mean[:, nl:nl + nh], mean[:, -1]
        tiny = 1e-30
        # Floor power of a band: mean bin power times the bins (every bin, not only the ones sampled).
        p_low = np.maximum(low.sum(axis=1) * _STEP * width, tiny)
        p_high = np.maximum(high.sum(axis=1) * _STEP * width, tiny)
        ratio = 10.0 * np.log10(p_high / p_low)
        level = 10.0 * np.log10(p_high / P_REF_PA**2)
        centroid = (high @ centres) / np.maximum(high.sum(axis=1), tiny)
        # Slope: mean floor of the upper half of the sub-bands over that of the lower half, per octave
        # between the halves' geometric centres.
        h = high.shape[1] // 2
        # sum / h: np.mean's arithmetic without its wrapper.
        d_lo = np.maximum(high[:, :h].sum(axis=1) / h, tiny)
        d_hi = np.maximum(high[:, -h:].sum(axis=1) / h, tiny)
        octaves = math.log2(math.sqrt(centres[-1] * centres[-h]) / math.sqrt(centres[0] * centres[h - 1]))
        slope = 10.0 * np.log10(d_hi / d_lo) / octaves
        # np.minimum(np.maximum(...)): np.clip's values without its wrapper's cost.
        tonal = np.minimum(np.maximum(1.0 - p_high / np.maximum(high_total, tiny), 0.0), 1.0)
        base = (level >= config.min_level_db) & (tonal <= config.max_tonal_fraction) & config.enabled
        start = base & (ratio >= config.min_ratio_db) & (slope >= config.min_slope_db_per_octave)
        hold = base & (ratio >= config.hold_ratio_db) & (slope >= config.hold_slope_db_per_octave)
        return FlangingFeatures(ratio, level, slope, tonal, centroid, start, hold)

    def _floors(self, p: NDArray[np.floating]) -> tuple[NDArray[np.float64], NDArray[np.float64],
                                                        NDArray[np.float64], NDArray[np.float64]]:
        """:func:`_floor` of the low and the high band (low floor, high floor, high sub-band centres,
        high-band total power), both bands' medians from one gather and one partition."""
        if self._bins is None:
            f, c, width = self.frequencies_hz, self.config, self._width
            f0, df = float(f[0]), float(f[1] - f[0])
            i_lo, n_lo, _ = _grid(f0, df, f.size, c.low_hz, c.split_hz, width)
            i_hi, n_hi, centres = _grid(f0, df, f.size, c.split_hz, c.high_hz * (1 + 1e-12), width)
            n_lo, n_hi = max(n_lo, 0), max(n_hi, 0)
            sampled = np.concatenate((i_lo + _STEP * np.arange(n_lo * width), i_hi + _STEP * np.arange(n_hi * width)))
            self._bins = (sampled.astype(np.intp), n_lo, n_hi, i_hi, _STEP * n_hi * width, centres)
        sampled, n_lo, n_hi, i_hi, span, centres = self._bins
        width = self._width
        total = p[:, i_hi:i_hi + span].sum(axis=1, dtype=np.float64)
        seg = p[:, sampled].reshape(p.shape[0], n_lo + n_hi, width)
        k = width // 2
        mean = np.partition(seg, k, axis=2)[:, :, k].astype(np.float64) / math.log(2.0)
        return mean[:, :n_lo], mean[:, n_lo:], centres, total


def flanging_features(power_pa2: ArrayLike, frequencies_hz: ArrayLike, config: FlangingConfig,
                      hop_s: float | None = None) -> FlangingFeatures:
    """Flanging features of one batch of spectra (see :class:`FlangingAnalyzer`).

    Args:
        power_pa2: (n_frames, n_bins) bin powers, Pa^2.
        frequencies_hz: bin frequencies, Hz (uniform, sorted).
        config: the rule.
        hop_s: frame hop, s, for the trailing mean over ``config.smooth_s``; None: frame by frame.
    """
    return FlangingAnalyzer(config, frequencies_hz, hop_s).push(power_pa2)


class FlangingSegmenter:
    """Streams per-frame flanging flags into :class:`Event` objects of kind ``'flanging'``.

    Args:
        config: the rule.
        hop_s: frame hop, s; a frame stands for +- hop/2 around its time.
    """

    def __init__(self, config: FlangingConfig, hop_s: float) -> None:
        self.config = config
        self.hop_s = hop_s
        self._resume_until = -np.inf
        self.reset()

    def reset(self) -> None:
        """Drop the open run without emitting it."""
        self._start: float | None = None
        self._last = 0.0
        self._n = 0
        self._peak_level = -np.inf
        self._peak_ratio = -np.inf
        self._moment = 0.0
        self._weight = 0.0

    @property
    def active(self) -> bool:
        """A flanging run is open."""
        return self._start is not None

    def update(self, time_s: float, start: bool, ratio_db: float, high_level_db: float,
               centroid_hz: float, hold: bool | None = None) -> tuple[list[Event], bool]:
        """Feed one frame; return the flanging event that ended, if any, and whether the frame is flanging.

        Args:
            time_s: frame time, s.
            start: the frame may start a run (:attr:`FlangingFeatures.start`).
            ratio_db, high_level_db, centroid_hz: the frame's features (dB, dB, Hz).
            hold: the frame may continue an open run (:attr:`FlangingFeatures.hold`); default ``start``.
        """
        out: list[Event] = []
        if self._start is not None and time_s - self._last > self.config.max_gap_s + 1e-9:
            out = self.finish()
        flag = bool(start or (hold and (self._start is not None or time_s <= self._resume_until + 1e-9)))
        if flag:
            if self._start is None:
                self._start = time_s
            self._last = time_s
            self._n += 1
            self._peak_level = max(self._peak_level, high_level_db)
            self._peak_ratio = max(self._peak_ratio, ratio_db)
            w = 10.0 ** (high_level_db / 10.0)
            self._moment += w * centroid_hz
            self._weight += w
        return out, flag

    def finish(self) -> list[Event]:
        """Close the open run; return it as an event if it lasted long enough."""
        if self._start is None:
            return []
        start = self._start - 0.5 * self.hop_s
        end = self._last + 0.5 * self.hop_s
        ev = Event(start_s=start, end_s=end, kind='flanging', frequency_hz=self._moment / self._weight,
                   level_db=float(self._peak_level), prominence_db=float(self._peak_ratio), n_frames=self._n)
        long_enough = end - start >= self.config.min_duration_s - 1e-9
        self.reset()
        if not long_enough:
            return []
        self._resume_until = end + self.config.resume_s
        return [ev]
