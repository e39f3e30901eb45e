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

- fluctuation: the standard deviation of the high band's floor level over the last
  ``fluctuation_s`` (1 s), dB. Flanging is the flange's intermittent rubbing: its level fluctuates
  by several dB within a second; a steady hiss of the same spectral shape (equipment, wind, a
  recorder's own noise) does not. A run starts only where the fluctuation exceeds three times the
  scatter of one frame's floor estimate of a steady noise (:meth:`FlangingAnalyzer._fluctuation`).

- rise: the ratio over the site's own baseline ratio, dB: the lowest of the median ratios of the
  seconds of the last ``baseline_s`` (30 s) whose low-band floor level lies within
  ``baseline_level_range_db`` (10 dB) of the frame's (:class:`SiteBaseline`): the rolling
  noise of this train, at this site, through this microphone. A microphone's response and its
  distance from the track move the absolute ratio and slope (a -3 dB per octave tilt lowers the
  ratio by about 8 dB and the slope by 3 dB per octave; 50 m more air, ISO 9613-1, lowers them by
  about 2 dB and 3 dB per octave) and so the bounds of a flat microphone near the track miss
  flanging heard through them; they move ratio and baseline alike, so the rise stays.

The floors are averaged over the last ``smooth_s`` (0.15 s, three frames): the rule judges
the spectral shape of a noise, whose estimate from one frame scatters; the events are placed at
the centre of the frames averaged.

A run starts on a frame with ratio >= ``min_ratio_db`` and slope >=
``min_slope_db_per_octave`` (the absolute bounds) or with a rise >= ``min_rise_db`` (the relative
bound), and the fluctuation above, and continues (the noise fluctuates: it is
amplitude-modulated and intermittent) while frames keep the weaker
``hold_*`` bounds (ratio and slope, or rise >= ``hold_rise_db``), bridging gaps up to ``max_gap_s``; a run is an event when
it lasts ``min_duration_s``. For ``resume_s`` after an event, frames within
the hold bounds start a new run: flanging once heard resumes at the next
wheelset without having to pass the start bounds again. The hysteresis works
alike forwards and backwards in time (:class:`FlangingSegmenter`): the frames
within the hold bounds before the first start frame belong to the run, and a
run within the hold bounds that ends within ``resume_s`` before an event is one. The defaults place the bounds between the two
sources: rolling noise with its corner at 1.5 kHz (the synthetic model)
gives a ratio of -15.3 dB and a slope of -12 dB per octave; a run starts
at a ratio of -6 dB and a slope of -6 dB per octave (f^-2) or flatter, and
holds while the ratio stays above that of rolling noise (-15 dB) and the
slope above -9 dB per octave (f^-3). The relative bounds say the same against the site's rolling
noise: a rise of 9 dB (the start bound's distance above the model's rolling noise, -6 against
-15.3 dB) is a flange noise with about 7 times the rolling noise's high-band power, and a rise of
3 dB one with as much as the rolling noise has there. They need rolling noise without flanging to
measure: in a recording that is flanging from its first second to its last the baseline is the
flanging itself (no rise), and there only the absolute bounds judge.
Measured (``bench/bench_robustness.py``): zischen.wav's flanging found 94.4 -> 100 % as recorded,
0 -> 80 % behind a -3 dB per octave tilt, 55.0 -> 90.5 % and 28.7 -> 88.0 % behind 25 and 50 m
more air, 50.0 -> 88.6 % behind an 8 kHz low-pass; kreischen.wav's squeal still never flanging.
A loud low-frequency background within 10 dB of the train's low band (a diesel engine idling by
the microphone, its ratio some 25 dB under rolling noise's) makes the train's own rolling noise a
rise as it arrives: a synthetic case of that is called flanging through the pass-by.
"""
from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numpy.typing import ArrayLike, NDArray

from squeal_ros.acoustics import P_REF_PA
from squeal_ros.detection.tracking import Event
from squeal_ros.validation import ParameterError, check_real

__all__ = ['FlangingAnalyzer', 'FlangingConfig', 'FlangingFeatures', 'FlangingSegmenter', 'SiteBaseline',
           'flanging_features']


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
        fluctuation_s: the time over which the high band's floor level must have fluctuated for a
            run to start, s.
        min_fluctuation_factor: that fluctuation (the standard deviation of the level, dB, over
            ``fluctuation_s``) as a multiple of the scatter of one frame's floor estimate of a
            steady noise (see :class:`FlangingAnalyzer`); 0 switches the test off.
        baseline_s: the site's own rolling-noise ratio (the baseline of the relative bounds) is
            taken from the last this long of the stream, s; 0 switches the relative bounds off.
        min_rise_db, hold_rise_db: the rise of the ratio over that baseline that starts a run and
            that keeps an open run going, dB (the relative bounds; see the module notes).
        baseline_level_range_db: a second of the stream enters a frame's baseline only where its
            low-band floor level lies within this of the frame's, dB (the same rolling noise, not
            the quiet before the train).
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
    fluctuation_s: float = 1.0
    min_fluctuation_factor: float = 3.0
    baseline_s: float = 30.0
    min_rise_db: float = 9.0
    hold_rise_db: float = 3.0
    baseline_level_range_db: float = 10.0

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
        check_real('flanging.fluctuation_s', self.fluctuation_s, 0.1, 10.0, unit='s')
        check_real('flanging.min_fluctuation_factor', self.min_fluctuation_factor, 0.0, 20.0)
        check_real('flanging.baseline_s', self.baseline_s, 0.0, 600.0, unit='s')
        rise = check_real('flanging.min_rise_db', self.min_rise_db, 0.0, 40.0, unit='dB')
        check_real('flanging.hold_rise_db', self.hold_rise_db, 0.0, rise, unit='dB')
        check_real('flanging.baseline_level_range_db', self.baseline_level_range_db, 0.0, 60.0, unit='dB')


@dataclass(frozen=True)
class FlangingFeatures:
    """Per-frame flanging features of a batch (arrays over frames).

    Attributes:
        ratio_db: broadband high-band over low-band power, dB.
        high_level_db: broadband high-band level, dB re 20 uPa.
        slope_db_per_octave: broadband spectral slope across the high band, dB per octave.
        tonal_fraction: share of the high-band power above the broadband floor (narrow peaks), 0-1.
        centroid_hz: power-weighted mean frequency of the broadband high band, Hz.
        fluctuation_db: standard deviation of the high band's measured floor level over the last
            ``fluctuation_s``, dB (NaN until that much of the stream has been seen).
        fluctuation_limit_db: the fluctuation a steady noise stays under (the factor times the
            scatter of one frame's estimate), dB.
        rise_db: the ratio over the site's baseline ratio (:class:`SiteBaseline`), dB
            (NaN where there is no baseline yet, or the relative bounds are off).
        start: the frame may start a flanging run.
        hold: the frame may continue an open run.
    """

    ratio_db: NDArray[np.float64]
    high_level_db: NDArray[np.float64]
    slope_db_per_octave: NDArray[np.float64]
    tonal_fraction: NDArray[np.float64]
    centroid_hz: NDArray[np.float64]
    fluctuation_db: NDArray[np.float64]
    fluctuation_limit_db: NDArray[np.float64]
    rise_db: NDArray[np.float64]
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


def _median(values: list[float]) -> float:
    """Median of a non-empty list (the mean of the two middle values of an even count)."""
    v = sorted(values)
    m = len(v)
    return 0.5 * (v[(m - 1) // 2] + v[m // 2])


def _trailing_mean(history: NDArray[np.float64], new: NDArray[np.float64], n: int,
                   seen: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Mean of each new row and the up to ``n - 1`` rows before it; ``history`` holds the last
    ``n - 1`` rows of earlier batches (zeros before the stream's first row) and ``seen`` counts the
    rows before ``new``. Every row's mean adds the same rows in the same order whatever the batch
    it came in, so the result does not depend on how the stream was cut into blocks.

    Returns (the means, the last ``n - 1`` rows of history and ``new``: the next call's history).
    """
    stack = np.concatenate([history, new])
    k = new.shape[0]
    if n == 1:
        acc = stack[:k].copy()
    else:
        acc = stack[n - 1:n - 1 + k] + stack[n - 2:n - 2 + k]
        for o in range(2, n):
            acc += stack[n - 1 - o:n - 1 - o + k]
    rest = stack[stack.shape[0] - (n - 1):]
    if seen + 1 >= n:
        return acc / n, rest   # every row has its n - 1 predecessors: the same division by n
    count = np.minimum(seen + 1 + np.arange(k), n)
    return acc / count[:, None], rest


#: Batches of at most this many frames get their per-frame features on Python floats (FlangingAnalyzer._few_features).
_FEW_FRAMES = 4


#: Length of the pieces of stream whose median ratio and low-band level make the site baseline, s
#: (:class:`SiteBaseline`): a median over a second of frames is steady for rolling noise
#: and long against a single wheel's burst of flanging.
BASELINE_WINDOW_S = 1.0


#: Share of the sample rate up to which a recording's spectrum is the sound's: the anti-aliasing
#: filter of a converter passes up to about 0.45 fs (the passband of delta-sigma decimation
#: filters, 0.45-0.4535 fs) and rolls off between there and fs/2 (scipy's resample_poly is -6 dB
#: at fs/2). A floor measured above would fall with the filter, not with the sound.
USABLE_BAND_FRACTION = 0.45


class SiteBaseline:
    """The site's own rolling-noise ratio, and the rise of each frame's ratio over it.

    The stream is cut into seconds (:data:`BASELINE_WINDOW_S`) counted from its first frame; each
    second whose frames are at least half within the level and tonal bounds gives the median ratio
    and median low-band floor level (dB) of those frames. A frame's baseline is the lowest median
    ratio among the seconds completed before it within the last ``baseline_s`` whose low-band level
    lies within ``baseline_level_range_db`` of the frame's: the rolling noise of this train at this
    site through this microphone, so the rise does not depend on the microphone's response or
    distance (a response tilt or air absorption moves ratio and baseline alike). The seconds are
    fixed by frame number and a frame sees only seconds completed before it, so the result does not
    depend on how the stream was cut.

    Args:
        config: the rule (``baseline_s``, ``baseline_level_range_db``).
        hop_s: frame hop, s; None: frames without a time axis, no baseline.
    """

    def __init__(self, config: FlangingConfig, hop_s: float | None) -> None:
        self.config = config
        #: frames per second of the baseline and seconds kept; 0 without a hop or with
        #: ``baseline_s`` 0 (the relative bounds are off)
        self.n_window = 0 if hop_s is None else max(1, int(round(BASELINE_WINDOW_S / hop_s)))
        self.n_keep = 0 if hop_s is None else int(round(config.baseline_s / BASELINE_WINDOW_S))
        self._frames_seen = 0
        #: (ratio, low-band level) of the frames within the bounds of the unfinished second, dB
        self._part: list[tuple[float, float]] = []
        #: (second, median ratio, median low-band level) of the last seconds with enough such frames
        self._seconds: deque[tuple[int, float, float]] = deque(maxlen=max(1, self.n_keep))
        self._ranked: list[tuple[float, float]] = []
        self._ranked_for = -1

    def rise(self, ratio: NDArray[np.float64], low_db: NDArray[np.float64], base: Sequence[bool]
             ) -> NDArray[np.float64]:
        """Per frame of a batch: the ratio over the baseline, dB; NaN where there is none.

        Args:
            ratio: the frames' high/low broadband ratio, dB.
            low_db: their low-band floor level, dB re 20 uPa (or dBFS).
            base: the frames within the level and tonal bounds (only those make a baseline).
        """
        n_win, n_keep = self.n_window, self.n_keep
        n = ratio.size
        if not n_keep:
            return np.full(n, np.nan)
        # Frame by frame on Python floats: a frame costs a few list operations, where numpy's
        # per-call cost would dominate the two frames of a 100 ms block.
        out = [math.nan] * n
        span = self.config.baseline_level_range_db
        part = self._part
        for i, (r, lo, ok) in enumerate(zip(ratio.tolist(), low_db.tolist(), base)):
            g = self._frames_seen
            self._frames_seen = g + 1
            second = g // n_win
            if second != self._ranked_for:
                # The seconds this one may use, lowest ratio first (kept until the next second).
                self._ranked = sorted((r_w, l_w) for k, r_w, l_w in self._seconds if k >= second - n_keep)
                self._ranked_for = second
            for r_w, l_w in self._ranked:
                if abs(lo - l_w) <= span:   # NaN compares False
                    out[i] = r - r_w
                    break
            if ok:
                part.append((r, lo))
            if (g + 1) % n_win == 0:   # this frame ends its second
                if 2 * len(part) >= n_win:
                    self._seconds.append((second, _median([v[0] for v in part]), _median([v[1] for v in part])))
                part.clear()
        return np.array(out)


class FlangingAnalyzer:
    """Per-frame flanging features of a stream of spectra, the broadband floors averaged over the
    last ``config.smooth_s`` (the rule judges the noise's spectral shape, whose estimate from one
    frame scatters; the trailing mean carries across batches).

    Where the sample rate cuts the high band (``USABLE_BAND_FRACTION`` fs below ``high_hz``: fs
    below 22.2 kHz), the band ends there (its slope is not bent by the anti-aliasing roll-off), and
    where at least half of the nominal band [split, high] is seen, its floor power is that of the
    nominal band, the floor continued by its own slope: the ratio compares the same bands of the
    sound at every such rate (a flat noise gives the same ratio at 16 kHz as at 48 kHz, instead of
    1.5 dB less for a band 4 instead of 7 kHz wide). Where less is seen (11.025 kHz: 2 of 7 kHz) the
    ratio is that of the part seen: a power law continued over more than the width it was measured
    on is a guess (kreischen.wav's squeal skirts at 3-5 kHz, so continued to 10 kHz, were called
    flanging 17 % of the time at 11.025 kHz; 4.6 % with the part seen).

    Args:
        config: the rule.
        frequencies_hz: bin frequencies of the spectra, Hz (uniform, sorted).
        hop_s: frame hop, s; None: no averaging.
        sample_rate_hz: the sample rate of the spectra, Hz; None: the bins up to ``high_hz`` are
            all taken as the sound's.
    """

    def __init__(self, config: FlangingConfig, frequencies_hz: ArrayLike, hop_s: float | None = None,
                 sample_rate_hz: float | None = None) -> None:
        self.config = config
        self.frequencies_hz = np.asarray(frequencies_hz, dtype=float)
        self._top_hz = config.high_hz if sample_rate_hz is None else min(
            config.high_hz, USABLE_BAND_FRACTION * float(sample_rate_hz))
        self.n_smooth = 1 if hop_s is None else max(1, int(round(config.smooth_s / hop_s)))
        #: The trailing mean describes the time this much before the newest frame, s (the centre of
        #: the frames averaged): flanging events are placed there.
        self.delay_s = 0.0 if hop_s is None else 0.5 * (self.n_smooth - 1) * hop_s
        self._history: NDArray[np.float64] | None = None
        self._seen = 0
        #: frames over which the fluctuation is judged (``fluctuation_s``); 0 without a hop (frames
        #: without a time axis: the test is not applied)
        self.n_fluctuation = 0 if hop_s is None else max(2, int(round(config.fluctuation_s / hop_s)))
        self._level_history = np.zeros(0)
        self.baseline = SiteBaseline(config, hop_s)
        self._window_at: dict[tuple[int, int], NDArray[np.intp]] = {}   # _fluctuation's gathers by (start, size)
        self._slope_axis: tuple[float, float] | None = None
        f = self.frequencies_hz
        # Sub-band width of the floor, bins sampled (odd, at least 9).
        self._width = max(9, int(round(config.floor_width_hz / (_STEP * (f[1] - f[0])))) | 1) if f.size > 1 else 9
        self._bins: tuple[NDArray[np.intp], int, int, int, int, NDArray[np.float64]] | None = None
        #: (upper end of the sub-bands seen, nominal upper end of the high band), Hz, where the sample
        #: rate cuts the high band; None where it does not.
        self._hidden: tuple[float, float] | None = None

    @property
    def judged(self) -> bool:
        """Whether the spectra hold enough of the high band to judge flanging at all: a low sub-band
        and two high ones (the slope needs two), so not where ``USABLE_BAND_FRACTION`` fs lies
        within one sub-band of ``split_hz`` (8 kHz: 3.0-3.6 kHz seen of 3-10 kHz; 11.025 kHz
        holds four sub-bands)."""
        _, nl, nh, _, _, _ = self._grid_bins()
        return nl >= 1 and nh >= 2

    @property
    def not_judged_reason(self) -> str | None:
        """Why flanging is not judged, for reports (None where it is)."""
        if self.judged:
            return None
        c = self.config
        return (f'flanging not judged: the spectra hold {c.split_hz / 1e3:g}-{self._top_hz / 1e3:.2g} kHz of its '
                f'{c.split_hz / 1e3:g}-{c.high_hz / 1e3:g} kHz band (two {c.floor_width_hz:g} Hz floor sub-bands '
                'are needed: a sample rate of at least 9 kHz)')

    def push(self, power_pa2: ArrayLike) -> FlangingFeatures:
        """Features of a batch of spectra, (n_frames, n_bins) bin powers in Pa^2."""
        p = np.atleast_2d(np.asarray(power_pa2))
        if p.dtype not in (np.float32, np.float64):
            p = p.astype(np.float64)
        n = p.shape[0]
        width = self._width
        _, nl, nh, _, _, _ = self._grid_bins()
        if nl < 1 or nh < 2:
            # The sample rate leaves too little of the high band: no flanging can be seen (judged).
            nan = np.full(n, np.nan)
            no = np.zeros(n, bool)
            return FlangingFeatures(nan, np.full(n, -np.inf), nan, nan, nan, nan, nan, nan, no, no)
        if self.n_smooth > 1:
            # One array for the three floors [low | high | high total]: one trailing mean.
            both, centres = self._floor_rows(p)
            if self._history is None or self._history.shape[1] != both.shape[1]:
                self._history = np.zeros((self.n_smooth - 1, both.shape[1]))
            both, self._history = _trailing_mean(self._history, both, self.n_smooth, self._seen)
            self._seen += n
            low, high, high_total = both[:, :nl], both[:, nl:nl + nh], both[:, -1]
        else:
            low, high, centres, high_total = self._floors(p)
        if n <= _FEW_FRAMES and self._hidden is None:
            return self._few_features(low, high, high_total, centres)
        tiny = 1e-30
        # Floor power of a band: mean bin power times the bins (every bin, not only the ones sampled).
        # One product by _STEP * width: the one by _STEP (a power of two) before it was exact.
        bins = _STEP * width
        high_sum = np.add.reduce(high, axis=1)   # high.sum(axis=1), used thrice
        p_low = np.maximum(np.add.reduce(low, axis=1) * bins, tiny)
        p_high = np.maximum(high_sum * bins, tiny)
        centroid = (high @ centres) / np.maximum(high_sum, tiny)
        # Slope: mean floor of the upper half of the sub-bands over that of the lower half, per octave
        # between the halves' geometric centres.
        h = high.shape[1] // 2
        # sum / h: np.mean's arithmetic without its wrapper.
        d_lo = np.maximum(np.add.reduce(high[:, :h], axis=1) / h, tiny)
        d_hi = np.maximum(np.add.reduce(high[:, -h:], axis=1) / h, tiny)
        f_upper, octaves = self._octaves(centres, h)
        slope = 10.0 * np.log10(d_hi / d_lo) / octaves
        p_band = p_high
        if self._hidden is not None:
            # The part of the nominal high band above what the sample rate lets be seen: the floor
            # continued as the power law of its slope, D(f) = D(f_u) (f / f_u)^e, from the upper
            # half's mean floor at its centre f_u (the floor's own shape: flat noise counts in full,
            # rolling noise falling as f^-4 adds little), so that the ratio and level compare the
            # same bands of the sound as at a rate that sees them whole.
            f_a, f_b = self._hidden
            e = slope / (10.0 * math.log10(2.0))
            xa, xb = f_a / f_upper, f_b / f_upper
            with np.errstate(divide='ignore', invalid='ignore', over='ignore'):
                near = np.abs(e + 1.0) < 1e-6
                span = np.where(near, math.log(xb / xa), (xb ** (e + 1.0) - xa ** (e + 1.0)) / np.where(near, 1.0, e + 1.0))
            df = float(self.frequencies_hz[1] - self.frequencies_hz[0])
            p_band = p_high + d_hi / df * f_upper * span
        ratio = 10.0 * np.log10(p_band / p_low)
        level = 10.0 * np.log10(p_band / P_REF_PA**2)
        # np.minimum(np.maximum(...)): np.clip's values without its wrapper's cost.
        tonal = np.minimum(np.maximum(1.0 - p_high / np.maximum(high_total, tiny), 0.0), 1.0)
        fluctuation, limit = self._fluctuation(p_high, high, high_sum)
        base = self._within(level.tolist(), tonal.tolist())
        rise = self.baseline.rise(ratio, 10.0 * np.log10(p_low / P_REF_PA**2), base)
        start, hold = self._bounds(base, ratio.tolist(), slope.tolist(), rise.tolist(), fluctuation.tolist(),
                                   limit.tolist())
        return FlangingFeatures(ratio, level, slope, tonal, centroid, fluctuation, limit, rise, start, hold)

    def _within(self, level_db: list[float], tonal: list[float]) -> list[bool]:
        """Per frame: the level and tonal bounds that every start and hold needs (and the rule on)."""
        c = self.config
        return [c.enabled and lv >= c.min_level_db and tf <= c.max_tonal_fraction for lv, tf in zip(level_db, tonal)]

    def _bounds(self, base: list[bool], ratio: list[float], slope: list[float], rise: list[float],
                fluctuation: list[float], limit: list[float]) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
        """(start, hold) per frame: the absolute or the relative bounds within the level and tonal
        bounds ``base``, starts only above the fluctuation limit. Python floats: the few frames of a
        batch cost less so than in numpy calls; NaN (no baseline, too little stream for the
        fluctuation) compares False."""
        c = self.config
        relative = self.baseline.n_keep > 0
        gate = c.min_fluctuation_factor > 0.0 and self.n_fluctuation > 0
        start = [b and ((r >= c.min_ratio_db and s >= c.min_slope_db_per_octave) or (relative and u >= c.min_rise_db))
                 and (not gate or f >= lim)
                 for b, r, s, u, f, lim in zip(base, ratio, slope, rise, fluctuation, limit)]
        hold = [b and ((r >= c.hold_ratio_db and s >= c.hold_slope_db_per_octave) or (relative and u >= c.hold_rise_db))
                for b, r, s, u in zip(base, ratio, slope, rise)]
        return np.array(start, dtype=bool), np.array(hold, dtype=bool)

    def _fluctuation(self, p_high: NDArray[np.float64], high: NDArray[np.float64], high_sum: NDArray[np.float64]
                     ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Per frame: the standard deviation, dB, of the measured high-band floor level (``p_high``,
        Pa^2, the sub-bands seen, not the part continued above them; ``high_sum`` the sum of the
        sub-band floors ``high``) over the last
        :attr:`n_fluctuation` frames, NaN before so many have been seen (and without a hop); and the
        limit a steady noise stays under, dB.

        The limit is ``min_fluctuation_factor`` times the scatter of one frame's floor estimate of a
        steady Gaussian noise: each sub-band's mean is a median of ``w`` exponential bin powers
        over ln 2, whose relative standard deviation is 1 / (ln 2 sqrt(w)) (the median's asymptotic
        variance 1 / (4 w f(m)^2) with the density f(m) = 1 / (2 mu) at the median); the sum over
        sub-bands of unequal floors has n_eff = (sum D)^2 / sum D^2 equal ones, so one frame's level
        scatters by 10 lg(e) / (ln 2 sqrt(w n_eff)) dB: 0.37 dB at 48 kHz for a flat noise (14
        sub-bands of 21 bins), more for a floor that falls across the band. The trailing mean and
        the frames' overlap only lower the scatter of a steady noise (its 1-s standard deviation
        measured 0.19-0.41 dB for white and pink noise at 16-96 kHz, 0.33-0.71 dB for the rolling
        noise model, against limits of 1.1 dB and more). Flanging, the flange's intermittent rubbing,
        fluctuates by several dB within a second (zischen.wav: median 2.5 dB); a steady hiss of the
        same spectral shape (equipment, wind, a recorder's noise) does not start a run.
        """
        n_eff = high_sum ** 2 / np.maximum(np.add.reduce(high**2, axis=1), 1e-300)
        scatter = 10.0 * math.log10(math.e) / (math.log(2.0) * np.sqrt(self._width * np.maximum(n_eff, 1.0)))
        limit = self.config.min_fluctuation_factor * scatter
        if self.n_fluctuation == 0:
            return np.full(p_high.size, np.nan), limit
        return self._level_deviation(10.0 * np.log10(p_high)), limit   # p_high >= 1e-30 (push): no -inf

    def _level_deviation(self, level: NDArray[np.float64]) -> NDArray[np.float64]:
        """The standard deviation, dB, of the high band's floor level over the last
        :attr:`n_fluctuation` frames ending at each new frame's ``level``, dB (NaN before so many)."""
        n = self.n_fluctuation
        stack = np.concatenate((self._level_history, level))
        first = stack.size - n + 1 - level.size   # the window that ends at the first new frame
        self._level_history = stack[-(n - 1):]
        if stack.size < n:
            return np.full(level.size, np.nan)
        # The windows ending at the new frames (those complete), gathered: every window's
        # standard deviation is the same arithmetic on the same values whatever the batch.
        start = max(0, first)
        key = (start, stack.size)
        at = self._window_at.get(key)
        if at is None:
            at = self._window_at[key] = np.arange(start, stack.size - n + 1)[:, None] + np.arange(n)
            if len(self._window_at) > 16:
                self._window_at = {key: at}
        windows = stack[at]
        dev = windows - (np.add.reduce(windows, axis=1) / n)[:, None]
        sd = np.sqrt(np.add.reduce(dev * dev, axis=1) / n)
        if start == first:
            return sd
        out = np.full(level.size, np.nan)
        out[start - first:] = sd
        return out

    def _few_features(self, low: NDArray[np.float64], high: NDArray[np.float64], high_total: NDArray[np.float64],
                      centres: NDArray[np.float64]) -> FlangingFeatures:
        """:meth:`push`'s features of a batch of a few frames (a short block: two frames per 100 ms)
        whose high band is seen whole, the per-frame arithmetic on Python floats.

        The sums over sub-bands, the centroid's product and the logarithms stay numpy's (their
        order of summation and numpy's log10 give the bits); the rest is the same IEEE arithmetic
        as push()'s on arrays, operand by operand (maximum and minimum as max() and min() with the
        value first: NaN propagates as in numpy), without a numpy call per operation on arrays of
        two values.
        """
        config = self.config
        tiny = 1e-30
        bins = _STEP * self._width
        h = high.shape[1] // 2
        _, octaves = self._octaves(centres, h)
        high_sum = np.add.reduce(high, axis=1)
        hs = high_sum.tolist()
        p_low = [max(v * bins, tiny) for v in np.add.reduce(low, axis=1).tolist()]
        p_high = [max(v * bins, tiny) for v in hs]
        centroid = [a / max(b, tiny) for a, b in zip((high @ centres).tolist(), hs)]
        d_lo = [max(v / h, tiny) for v in np.add.reduce(high[:, :h], axis=1).tolist()]
        d_hi = [max(v / h, tiny) for v in np.add.reduce(high[:, -h:], axis=1).tolist()]
        n = len(hs)
        # The five logarithms of every frame by one call (numpy's log10 of each value): slope,
        # ratio, level, the measured level for the fluctuation and the low band's level for the rise.
        p_ref2 = P_REF_PA**2
        logs = np.log10(np.array([a / b for a, b in zip(d_hi, d_lo)] + [a / b for a, b in zip(p_high, p_low)]
                                 + [a / p_ref2 for a in p_high] + p_high + [a / p_ref2 for a in p_low]))
        lg = logs.tolist()
        slope = [10.0 * v / octaves for v in lg[:n]]
        ratio = [10.0 * v for v in lg[n:2 * n]]
        level = [10.0 * v for v in lg[2 * n:3 * n]]
        tonal = [min(max(1.0 - a / max(b, tiny), 0.0), 1.0) for a, b in zip(p_high, high_total.tolist())]
        base = self._within(level, tonal)
        # The limit of _fluctuation: its n_eff (high_sum ** 2 is the square), scatter and factor.
        c_db, ln2, width = 10.0 * math.log10(math.e), math.log(2.0), self._width
        n_eff = [a * a / max(b, 1e-300) for a, b in zip(hs, np.add.reduce(high**2, axis=1).tolist())]
        limit = [config.min_fluctuation_factor * (c_db / (ln2 * math.sqrt(width * max(v, 1.0)))) for v in n_eff]
        if self.n_fluctuation == 0:
            fluctuation = np.full(n, np.nan)
        else:
            fluctuation = self._level_deviation(10.0 * logs[3 * n:4 * n])
        # The features as the rows of one array (one conversion instead of one per feature).
        rows = np.array([ratio, level, slope, tonal, centroid, limit], dtype=np.float64)
        # The rise as push() computes it (the same operations on the same values).
        rise = self.baseline.rise(rows[0], 10.0 * logs[4 * n:], base)
        start, hold = self._bounds(base, ratio, slope, rise.tolist(), fluctuation.tolist(), limit)
        return FlangingFeatures(rows[0], rows[1], rows[2], rows[3], rows[4], fluctuation, rows[5], rise, start, hold)

    def _octaves(self, centres: NDArray[np.float64], h: int) -> tuple[float, float]:
        """The upper half's geometric centre, Hz, and the octaves between the halves' centres
        (constant for the analyser: kept after the first batch)."""
        if self._slope_axis is None:
            f_upper = math.sqrt(centres[-1] * centres[-h])
            self._slope_axis = (f_upper, math.log2(f_upper / math.sqrt(centres[0] * centres[h - 1])))
        return self._slope_axis

    def _floors(self, p: NDArray[np.floating]) -> tuple[NDArray[np.float64], NDArray[np.float64],
                                                        NDArray[np.float64], NDArray[np.float64]]:
        """:func:`_floor` of the low and the high band (low floor, high floor, high sub-band centres,
        high-band total power), both bands' medians from one gather and one partition."""
        sampled, n_lo, n_hi, i_hi, span, centres = self._grid_bins()
        width = self._width
        total = p[:, i_hi:i_hi + span].sum(axis=1, dtype=np.float64)
        seg = p[:, sampled].reshape(p.shape[0], n_lo + n_hi, width)
        k = width // 2
        # The floors keep the memory layout of this gather (it depends on the batch), which the
        # sums over sub-bands in push() see: _floor_rows gives the same values in C order.
        mean = np.partition(seg, k, axis=2)[:, :, k].astype(np.float64) / math.log(2.0)
        return mean[:, :n_lo], mean[:, n_lo:], centres, total

    def _floor_rows(self, p: NDArray[np.floating]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The floors of :meth:`_floors` as one C-ordered array, (frames, low sub-bands + high
        sub-bands + 1): the low floors, the high floors and the high band's total power (the
        layout of their concatenation, which the sums over sub-bands see); and the high sub-band
        centres, Hz."""
        sampled, n_lo, n_hi, i_hi, span, centres = self._grid_bins()
        width = self._width
        out = np.empty((p.shape[0], n_lo + n_hi + 1))
        np.add.reduce(p[:, i_hi:i_hi + span], axis=1, dtype=np.float64, out=out[:, -1])
        seg = p.take(sampled, axis=1).reshape(p.shape[0], n_lo + n_hi, width)   # p[:, sampled], faster
        k = width // 2
        seg.partition(k, axis=2)   # in place: seg is a copy (np.partition's, without another)
        # The medians in float64 over ln 2 (as astype(float64) / ln 2).
        np.divide(seg[:, :, k], math.log(2.0), out=out[:, :-1], dtype=np.float64)
        return out, centres

    def _grid_bins(self) -> tuple[NDArray[np.intp], int, int, int, int, NDArray[np.float64]]:
        """The sampled bins of both bands, the low and high sub-band counts, the high band's first
        bin and span in bins, and the high sub-band centres, Hz (computed at the first batch)."""
        if self._bins is None:
            f, c, width = self.frequencies_hz, self.config, self._width
            f0, df = float(f[0]), float(f[1] - f[0])
            i_lo, n_lo, _ = _grid(f0, df, f.size, c.low_hz, c.split_hz, width)
            i_hi, n_hi, centres = _grid(f0, df, f.size, c.split_hz, self._top_hz * (1 + 1e-12), width)
            n_lo, n_hi = max(n_lo, 0), max(n_hi, 0)
            if n_hi >= 2 and self._top_hz < c.high_hz:
                # Upper ends of the sub-bands seen and of those the grid would hold up to high_hz
                # (the band a rate that sees it whole measures), Hz.
                seen_hz = f0 + df * (i_hi + _STEP * n_hi * width)
                i_end = math.ceil((c.high_hz * (1 + 1e-12) - f0) / df)
                nominal_hz = f0 + df * (i_hi + _STEP * ((i_end - i_hi) // (_STEP * width)) * width)
                # The floor is continued over at most as much again as was seen: further out the
                # power law of a slope measured over a narrow band is a guess (at 11.025 kHz, 2 kHz
                # seen of 7: a squeal's skirts in 3-5 kHz continued to 10 kHz read as flanging).
                # Continued only where at least half the band is seen (see the class notes).
                if nominal_hz > seen_hz and 2.0 * (seen_hz - (f0 + df * i_hi)) >= nominal_hz - (f0 + df * i_hi):
                    self._hidden = (seen_hz, nominal_hz)
            sampled = np.concatenate((i_lo + _STEP * np.arange(n_lo * width), i_hi + _STEP * np.arange(n_hi * width)))
            self._bins = (sampled.astype(np.intp), n_lo, n_hi, i_hi, _STEP * n_hi * width, centres)
        return self._bins


def flanging_features(power_pa2: ArrayLike, frequencies_hz: ArrayLike, config: FlangingConfig,
                      hop_s: float | None = None, sample_rate_hz: float | None = None) -> FlangingFeatures:
    """Flanging features of one batch of spectra (see :class:`FlangingAnalyzer`).

    Args:
        power_pa2: (n_frames, n_bins) bin powers, Pa^2.
        frequencies_hz: bin frequencies, Hz (uniform, sorted).
        config: the rule.
        hop_s: frame hop, s, for the trailing mean over ``config.smooth_s``; None: frame by frame.
        sample_rate_hz: sample rate of the spectra, Hz (see :class:`FlangingAnalyzer`); None: not known.
    """
    return FlangingAnalyzer(config, frequencies_hz, hop_s, sample_rate_hz).push(power_pa2)


@dataclass
class _Run:
    """A run of flanging frames (see :class:`FlangingSegmenter`): first and last frame time, s, frame
    count, peak high-band level, dB, and ratio, dB, the level-weighted centroid's moment and weight,
    and whether a frame passed the start bounds (or the run lies in a resumption window)."""

    start: float
    last: float
    n: int = 0
    peak_level: float = -math.inf
    peak_ratio: float = -math.inf
    moment: float = 0.0
    weight: float = 0.0
    confirmed: bool = False

    def add(self, time_s: float, ratio_db: float, high_level_db: float, centroid_hz: float) -> None:
        self.last = time_s
        self.n += 1
        self.peak_level = max(self.peak_level, high_level_db)
        self.peak_ratio = max(self.peak_ratio, ratio_db)
        w = 10.0 ** (high_level_db / 10.0)
        self.moment += w * centroid_hz
        self.weight += w


class FlangingSegmenter:
    """Streams per-frame flanging flags into :class:`Event` objects of kind ``'flanging'``.

    The start and hold bounds are a hysteresis, and it is applied alike forwards and backwards in
    time: an event is a run of frames within the hold bounds (gaps up to ``max_gap_s`` bridged)
    that holds a frame within the start bounds, whether that frame comes first or last, and a run
    within the hold bounds that ends within ``resume_s`` before an event starts is an event as well
    as one that starts within ``resume_s`` after an event ends. The flange noise grows out of the
    rolling noise and fades back into it; the frames of its rise before the first frame loud enough
    to start a run are the same noise as those of its fade after the last (a recording played
    backwards has the same noise statistics and gives the same events). The frame flag is causal:
    a frame is flagged once its run holds a start frame (or lies in a resumption window).

    Args:
        config: the rule.
        hop_s: frame hop, s; a frame stands for +- hop/2 around its time.
    """

    def __init__(self, config: FlangingConfig, hop_s: float) -> None:
        self.config = config
        self.hop_s = hop_s
        self._resume_until = -np.inf
        #: Closed runs within the hold bounds only, long enough to be events, that a later event
        #: starting within resume_s of their end (chained) makes events.
        self._waiting: list[_Run] = []
        self.reset()

    def reset(self) -> None:
        """Drop the open run without emitting it."""
        self._run: _Run | None = None

    @property
    def active(self) -> bool:
        """A flanging run is open (one that holds a start frame)."""
        return self._run is not None and self._run.confirmed

    @property
    def open(self) -> bool:
        """A run is open (confirmed or not): :meth:`update` of a frame outside the hold bounds
        returns ([], False) exactly when none is."""
        return self._run is not None

    def update(self, time_s: float, start: bool, ratio_db: float, high_level_db: float,
               centroid_hz: float, hold: bool | None = None) -> tuple[list[Event], bool]:
        """Feed one frame; return the flanging events that ended, if any, and whether the frame is flanging.

        Args:
            time_s: frame time, s.
            start: the frame may start a run (:attr:`FlangingFeatures.start`).
            ratio_db, high_level_db, centroid_hz: the frame's features (dB, dB, Hz).
            hold: the frame may continue an open run (:attr:`FlangingFeatures.hold`); default ``start``.
        """
        out: list[Event] = []
        run = self._run
        if run is not None and time_s - run.last > self.config.max_gap_s + 1e-9:
            out = self.finish()
            run = None
        within = bool(start or hold)
        if not within:
            return out, False
        if run is None:
            run = self._run = _Run(time_s, time_s, confirmed=time_s <= self._resume_until + 1e-9)
        run.add(time_s, ratio_db, high_level_db, centroid_hz)
        if start and not run.confirmed:
            run.confirmed = True
            out += self._resumed_before(run.start)
        return out, run.confirmed

    def _chain_before(self, start_s: float) -> list[_Run]:
        """The waiting runs that end within resume_s before ``start_s``, each of the earlier ones
        within resume_s before the start of the next (latest first)."""
        chain: list[_Run] = []
        ref = start_s
        for w in reversed(self._waiting):
            if ref - (w.last + 0.5 * self.hop_s) > self.config.resume_s + 1e-9:
                break
            chain.append(w)
            ref = w.start - 0.5 * self.hop_s
        return chain

    def _resumed_before(self, start_s: float) -> list[Event]:
        chain = self._chain_before(start_s)
        self._waiting = []
        return [self._event(w) for w in reversed(chain)]

    def _event(self, run: _Run) -> Event:
        return Event(start_s=run.start - 0.5 * self.hop_s, end_s=run.last + 0.5 * self.hop_s, kind='flanging',
                     frequency_hz=run.moment / run.weight, level_db=float(run.peak_level),
                     prominence_db=float(run.peak_ratio), n_frames=run.n)

    def finish(self) -> list[Event]:
        """Close the open run; return it as an event if it lasted long enough and holds a start frame."""
        run = self._run
        if run is None:
            return []
        self.reset()
        long_enough = run.last - run.start + self.hop_s >= self.config.min_duration_s - 1e-9
        if not long_enough:
            return []
        if not run.confirmed:
            # Kept while a later event could still start within resume_s of it (or of a run chained to it).
            self._waiting.append(run)
            self._waiting = list(reversed(self._chain_before(run.last + 0.5 * self.hop_s)))
            return []
        end = run.last + 0.5 * self.hop_s
        self._resume_until = end + self.config.resume_s
        return [self._event(run)]
