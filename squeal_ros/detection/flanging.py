"""Flanging noise: broadband high-frequency noise without a tonal peak.

Thompson et al. 2016 (curve squeal review, section 1) separate tonal curve
squeal from the "more intermittent, higher frequency noise that is
sometimes called flanging noise". Here a frame is flanging when the
broadband power above ``split_hz`` (default 3 kHz, up to ``high_hz``)
exceeds the broadband power between ``low_hz`` and ``split_hz`` by
``min_ratio_db``, and the high band is loud enough. "Broadband" means with
the power of the frame's tonal peaks removed, so that a squeal tone above
3 kHz (or loud below) neither makes nor hides flanging: a tone is squeal,
never flanging, and flanging is never called squeal. Flanging frames form
events of at least ``min_duration_s``, bridging gaps up to ``max_gap_s``
(the noise is amplitude-modulated).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from squeal_ros.acoustics import P_REF_PA
from squeal_ros.detection.tracking import Event
from squeal_ros.validation import ParameterError, check_real

__all__ = ['FlangingConfig', 'FlangingFeatures', 'FlangingSegmenter', 'flanging_features']


@dataclass(frozen=True)
class FlangingConfig:
    """Flanging rule.

    Attributes:
        enabled: report flanging at all.
        low_hz, split_hz, high_hz: the low band [low, split) and the high
            band [split, high], Hz.
        min_ratio_db: high-band over low-band broadband power, dB.
        min_level_db: minimum high-band level, dB re 20 uPa (or dBFS).
        min_duration_s: minimum event duration, s.
        max_gap_s: longest gap inside one event, s.
    """

    enabled: bool = True
    low_hz: float = 400.0
    split_hz: float = 3000.0
    high_hz: float = 10000.0
    min_ratio_db: float = 0.0
    min_level_db: float = 30.0
    min_duration_s: float = 0.2
    max_gap_s: float = 0.3

    def __post_init__(self) -> None:
        if not isinstance(self.enabled, bool):
            raise ParameterError('flanging.enabled', self.enabled, 'true or false')
        lo = check_real('flanging.low_hz', self.low_hz, 0.0, 20000.0, unit='Hz')
        sp = check_real('flanging.split_hz', self.split_hz, lo, 20000.0, lo_open=True, unit='Hz')
        check_real('flanging.high_hz', self.high_hz, sp, 48000.0, lo_open=True, unit='Hz')
        check_real('flanging.min_ratio_db', self.min_ratio_db, -40.0, 40.0, unit='dB')
        check_real('flanging.min_level_db', self.min_level_db, -300.0, 200.0, unit='dB')
        check_real('flanging.min_duration_s', self.min_duration_s, 0.0, 60.0, unit='s')
        check_real('flanging.max_gap_s', self.max_gap_s, 0.0, 10.0, unit='s')


@dataclass(frozen=True)
class FlangingFeatures:
    """Per-frame flanging features of a batch (arrays over frames).

    Attributes:
        ratio_db: broadband high-band over low-band power, dB.
        high_level_db: broadband high-band level, dB re 20 uPa.
        centroid_hz: power-weighted mean frequency of the high band, Hz.
        flag: the frame is flanging.
    """

    ratio_db: NDArray[np.float64]
    high_level_db: NDArray[np.float64]
    centroid_hz: NDArray[np.float64]
    flag: NDArray[np.bool_]


def flanging_features(power_pa2: ArrayLike, frequencies_hz: ArrayLike, config: FlangingConfig,
                      tonal_rows: ArrayLike = (), tonal_frequencies_hz: ArrayLike = (),
                      tonal_powers_pa2: ArrayLike = ()) -> FlangingFeatures:
    """Flanging features of a batch of spectra.

    Args:
        power_pa2: (n_frames, n_bins) bin powers, Pa^2.
        frequencies_hz: bin frequencies, Hz.
        config: the rule.
        tonal_rows, tonal_frequencies_hz, tonal_powers_pa2: the tonal peaks
            of the batch (frame row, frequency in Hz, tone power in Pa^2),
            removed from the band powers.
    """
    p = np.atleast_2d(np.asarray(power_pa2))
    if p.dtype not in (np.float32, np.float64):
        p = p.astype(np.float64)
    f = np.asarray(frequencies_hz, dtype=float)
    # Bin frequencies are sorted: the bands are slices (views, no copies). Sums in float64
    # whatever the spectrum's precision: the tonal powers are subtracted from them below.
    i0, i1, i2 = np.searchsorted(f, [config.low_hz, config.split_hz, config.high_hz * (1 + 1e-12)])
    p_low = p[:, i0:i1].sum(axis=1, dtype=np.float64)
    p_high_bins = p[:, i1:i2]
    p_high = p_high_bins.sum(axis=1, dtype=np.float64)
    moment = np.einsum('ij,j->i', p_high_bins, f[i1:i2].astype(p.dtype)).astype(np.float64)
    rows = np.asarray(tonal_rows, dtype=np.intp)
    if rows.size:
        tf = np.asarray(tonal_frequencies_hz, dtype=float)
        tp = np.asarray(tonal_powers_pa2, dtype=float)
        in_low = (tf >= config.low_hz) & (tf < config.split_hz)
        in_high = (tf >= config.split_hz) & (tf <= config.high_hz)
        p_low = p_low - np.bincount(rows[in_low], tp[in_low], minlength=p.shape[0])
        p_high = p_high - np.bincount(rows[in_high], tp[in_high], minlength=p.shape[0])
        moment = moment - np.bincount(rows[in_high], tp[in_high] * tf[in_high], minlength=p.shape[0])
    tiny = 1e-30
    p_low = np.maximum(p_low, tiny)
    p_high = np.maximum(p_high, tiny)
    ratio = 10.0 * np.log10(p_high / p_low)
    level = 10.0 * np.log10(p_high / P_REF_PA**2)
    centroid = moment / p_high
    flag = (ratio >= config.min_ratio_db) & (level >= config.min_level_db) & config.enabled
    return FlangingFeatures(ratio, level, centroid, flag)


class FlangingSegmenter:
    """Streams per-frame flanging flags into :class:`Event` objects of kind ``'flanging'``.

    Args:
        config: the rule.
        hop_s: frame hop, s; a frame stands for +- hop/2 around its time.
    """

    def __init__(self, config: FlangingConfig, hop_s: float) -> None:
        self.config = config
        self.hop_s = hop_s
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

    def update(self, time_s: float, flag: bool, ratio_db: float, high_level_db: float,
               centroid_hz: float) -> list[Event]:
        """Feed one frame; return the flanging event that ended, if any."""
        out = []
        if self._start is not None and time_s - self._last > self.config.max_gap_s + 1e-9:
            out = self.finish()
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
        return out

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
        return [ev] if long_enough else []
