"""Time-domain frequency weighting, LAeq, LAF(t) and LAFmax (IEC 61672-1).

The A- (and C-) weighting filters are the IEC 61672-1 Annex E analogue
responses (poles at f1 = 20.6 Hz (double), f2 = 107.7 Hz, f3 = 737.9 Hz,
f4 = 12194 Hz (double), four zeros at 0 Hz for A) mapped to digital by the
bilinear transform. The bilinear transform compresses the frequency axis
near Nyquist (at 48 kHz the plain design reads -1.2 dB at 10 kHz and -6.4 dB
at 16 kHz); a 13-tap linear-phase FIR equaliser, fitted by least squares on
the relative error up to fs/3, undoes that droop, so the cascade follows
:func:`squeal_ros.acoustics.a_weighting_db` within 0.02 dB from 10 Hz to
fs/3 at 44.1 and 48 kHz (measured in the tests), well inside the IEC 61672-1
class-1 acceptance limits. The whole cascade is one second-order-section
array (the FIR's zeros as sections with poles at the origin), run with
carried state so results do not depend on how the stream is cut into blocks.

Time weighting F (Fast, tau = 0.125 s) and S (Slow, 1 s) are the exponential
averages of IEC 61672-1 eq. 2: L(t) = 10 lg[(1/tau) int p_w^2(x) e^{-(t-x)/tau}
dx / p0^2], discretised as y_n = a y_{n-1} + (1 - a) p_n^2 with
a = exp(-1 / (fs tau)). For a tone switched on at t = 0, y = P^2 (1 - e^{-t/tau})
(the analytic reference of the tests).

Levels are dB re 20 uPa. No ROS imports.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numpy.typing import ArrayLike, NDArray

from squeal_ros.acoustics import P_REF_PA, a_weighting_db, c_weighting_db
from squeal_ros.validation import ParameterError, check_choice, check_real, check_sample_rate

#: IEC 61672-1 Annex E pole frequencies, Hz (eqs E.2-E.5; same values as squeal_ros.acoustics).
_F1, _F2, _F3, _F4 = 20.598997, 107.65265, 737.86223, 12194.217
#: Frequency weightings available in the time domain ('Z': none).
WEIGHTINGS = ('A', 'C', 'Z')
#: Time constants of IEC 61672-1, s: F (Fast) and S (Slow).
TIME_CONSTANTS_S = {'F': 0.125, 'S': 1.0}

# Half-length of the linear-phase FIR equaliser of the bilinear droop, taps.
_EQ_HALF = 6
_DB_P_REF = 10.0 * math.log10(P_REF_PA**2)


def _check_fs(fs: float) -> float:
    return check_sample_rate(fs)


def _analogue_zpk(weighting: str) -> tuple[list[float], list[float]]:
    w1, w2, w3, w4 = (2.0 * math.pi * f for f in (_F1, _F2, _F3, _F4))
    if weighting == 'A':
        return [0.0] * 4, [-w1, -w1, -w2, -w3, -w4, -w4]
    return [0.0] * 2, [-w1, -w1, -w4, -w4]  # C


def _target_db(weighting: str, f: NDArray[np.float64]) -> NDArray[np.float64]:
    return a_weighting_db(f) if weighting == 'A' else c_weighting_db(f)


@lru_cache(maxsize=32)
def _weighting_sos(weighting: str, fs: float) -> NDArray[np.float64]:
    from scipy import signal  # imported where used: scipy.signal costs about 1 s at import

    z, p = _analogue_zpk(weighting)
    zd, pd, kd = signal.bilinear_zpk(z, p, 1.0, fs)
    # Least-squares linear-phase equaliser h(w) = sum_m c_m cos(m w), fitted on
    # the relative error so that the small low-frequency gains count as much
    # as the boost near fs/3.
    f = np.linspace(0.0, fs / 3.0, 2000)[1:]
    _, h = signal.freqz_zpk(zd, pd, kd, worN=f, fs=fs)
    target = 10.0 ** (_target_db(weighting, f) / 20.0) / np.abs(h)
    basis = np.cos(np.outer(2.0 * np.pi * f / fs, np.arange(_EQ_HALF + 1))) / target[:, None]
    c = np.linalg.lstsq(basis, np.ones_like(f), rcond=None)[0]
    fir = np.concatenate((c[:0:-1] / 2.0, [c[0]], c[1:] / 2.0))
    z_eq = np.roots(fir)
    zz = np.concatenate((zd, z_eq))
    pp = np.concatenate((pd, np.zeros(z_eq.size)))
    sos = signal.zpk2sos(zz, pp, kd * fir[0])
    _, h1k = signal.sosfreqz(sos, worN=[1000.0], fs=fs)
    sos[0, :3] *= 10.0 ** (_target_db(weighting, np.array([1000.0]))[0] / 20.0) / abs(h1k[0])
    sos.flags.writeable = False
    return sos


def a_weighting_filter(sample_rate_hz: float, weighting: str = 'A') -> NDArray[np.float64]:
    """Digital A- (or C-) weighting as second-order sections for ``scipy.signal.sosfilt``.

    Args:
        sample_rate_hz: sample rate, Hz, 8000..96000.
        weighting: 'A' or 'C' (IEC 61672-1 Annex E).

    Returns:
        (n_sections, 6) array (a fresh copy); bilinear transform of the analogue
        weighting followed by the FIR equaliser of the module notes (a delay
        of 6 samples). Gain at 1 kHz is exactly A(1 kHz) = 0 dB (C: -0.062 dB
        re the Annex E definition, i.e. c_weighting_db(1000)).
    """
    fs = _check_fs(sample_rate_hz)
    check_choice('weighting', weighting, ('A', 'C'))
    return _weighting_sos(weighting, fs).copy()  # sosfilt refuses read-only arrays


class WeightingFilter:
    """Streaming frequency weighting ('A', 'C' or 'Z') with carried state."""

    def __init__(self, sample_rate_hz: float, weighting: str = 'A') -> None:
        self.sample_rate_hz = _check_fs(sample_rate_hz)
        self.weighting = check_choice('weighting', weighting, WEIGHTINGS)
        self._sos = None if weighting == 'Z' else a_weighting_filter(self.sample_rate_hz, weighting)
        self.reset()

    def reset(self) -> None:
        """Zero the filter state (silence before the next sample)."""
        self._zi = None if self._sos is None else np.zeros((self._sos.shape[0], 2))

    def push(self, pressure_pa: ArrayLike) -> NDArray[np.float64]:
        """Weighted pressure, Pa, one value per input sample."""
        x = _as_pressure(pressure_pa)
        if self._sos is None or x.size == 0:
            return x.copy()
        from scipy.signal import sosfilt
        y, self._zi = sosfilt(self._sos, x, zi=self._zi)
        return y


class TimeWeightedLevel:
    """Streaming time-weighted level, e.g. LAF(t): weighting, squaring, exponential average.

    Args:
        sample_rate_hz: sample rate, Hz.
        weighting: 'A', 'C' or 'Z'.
        time_weighting: 'F' (0.125 s) or 'S' (1 s).

    Attributes:
        max_db: highest level since construction or :meth:`reset`, dB re 20 uPa
            (LAFmax for the defaults); -inf before any sample.
    """

    def __init__(self, sample_rate_hz: float, weighting: str = 'A', time_weighting: str = 'F') -> None:
        self.filter = WeightingFilter(sample_rate_hz, weighting)
        self.tau_s = TIME_CONSTANTS_S[check_choice('time_weighting', time_weighting, tuple(TIME_CONSTANTS_S))]
        self._a = math.exp(-1.0 / (self.filter.sample_rate_hz * self.tau_s))
        self.reset()

    def reset(self) -> None:
        """Start from silence; clears :attr:`max_db`."""
        self.filter.reset()
        self._y = np.zeros(1)
        self.max_db = -math.inf

    def push_mean_square(self, pressure_pa: ArrayLike) -> NDArray[np.float64]:
        """Time-weighted mean square of the weighted pressure, Pa^2, per input sample."""
        return self.push_squares(pressure_pa)[1]

    def push_squares(self, pressure_pa: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(squared weighted pressure, time-weighted mean square), Pa^2, per input sample."""
        pw = self.filter.push(pressure_pa)
        if pw.size == 0:
            return pw, pw
        e = pw * pw
        from scipy.signal import lfilter
        y, self._y = lfilter([1.0 - self._a], [1.0, -self._a], e, zi=self._y)
        self.max_db = max(self.max_db, _level(float(np.max(y))))
        return e, y

    def push(self, pressure_pa: ArrayLike) -> NDArray[np.float64]:
        """Time-weighted level, dB re 20 uPa, per input sample."""
        return _levels(self.push_mean_square(pressure_pa))


def laeq(pressure_pa: ArrayLike, sample_rate_hz: float, weighting: str = 'A') -> float:
    """Equivalent continuous level of a record, dB re 20 uPa (LAeq for 'A').

    The weighting filter starts from silence; for records shorter than about
    50 ms its onset transient (the 20.6 Hz poles) matters.
    """
    pw = WeightingFilter(sample_rate_hz, weighting).push(pressure_pa)
    if pw.size == 0:
        raise ParameterError('pressure_pa', 'an empty record', 'at least one sample')
    return _level(float(np.mean(pw * pw)))


def lafmax(pressure_pa: ArrayLike, sample_rate_hz: float, weighting: str = 'A',
           time_weighting: str = 'F') -> float:
    """Maximum time-weighted level of a record, dB re 20 uPa (LAFmax for the defaults)."""
    meter = TimeWeightedLevel(sample_rate_hz, weighting, time_weighting)
    if meter.push_mean_square(pressure_pa).size == 0:
        raise ParameterError('pressure_pa', 'an empty record', 'at least one sample')
    return meter.max_db


@dataclass(frozen=True)
class LevelSummary:
    """Levels over an interval of a stream, dB re 20 uPa.

    Attributes:
        start_s, end_s: the interval actually covered, s on the stream clock.
        leq_db: equivalent continuous level (LAeq for 'A').
        lmax_db: maximum time-weighted level (LAFmax for 'A', 'F').
    """

    start_s: float
    end_s: float
    leq_db: float
    lmax_db: float


class LevelHistory:
    """Streaming record of weighted energy and LAF(t) in short slots.

    Stores, per slot of ``slot_s`` (default 10 ms, counted in whole samples
    from stream sample 0), the weighted energy sum and the maximum of the
    time-weighted mean square, so that LAeq and LAFmax can be asked for any
    interval later (:meth:`summary`). Interval ends inside a slot count that
    slot's energy pro rata, so interval ends are resolved to about a slot.
    Stream time counts the samples pushed (the gap of a dropout is not
    counted; call :meth:`reset` to start a new stream).

    Args:
        sample_rate_hz: sample rate, Hz.
        weighting: 'A', 'C' or 'Z'.
        time_weighting: 'F' or 'S'.
        slot_s: slot duration, s, (0, 1].
        history_s: slots older than this are dropped, s (>= 1); None keeps all.
    """

    def __init__(self, sample_rate_hz: float, weighting: str = 'A', time_weighting: str = 'F',
                 slot_s: float = 0.01, history_s: float | None = 3600.0) -> None:
        self.meter = TimeWeightedLevel(sample_rate_hz, weighting, time_weighting)
        fs = self.meter.filter.sample_rate_hz
        self.sample_rate_hz = fs
        self.slot_samples = max(1, round(check_real('slot_s', slot_s, 0.0, 1.0, lo_open=True, unit='s') * fs))
        self.slot_s = self.slot_samples / fs
        self._keep = None if history_s is None else max(
            1, int(check_real('history_s', history_s, 1.0, None, unit='s') / self.slot_s))
        self.reset()

    def reset(self) -> None:
        """Forget everything; the next sample is stream sample 0."""
        self.meter.reset()
        # row 0: sum of p_w^2 per finished slot (Pa^2 samples);
        # row 1: max time-weighted mean square per finished slot (Pa^2)
        self._store = np.zeros((2, 1024))
        self._len = 0
        self._first_slot = 0         # slot number of _store[:, 0]
        self._n = 0                  # samples pushed
        self._part_e = 0.0           # running sums of the unfinished slot
        self._part_p = 0.0

    @property
    def duration_s(self) -> float:
        """Stream time covered so far, s."""
        return self._n / self.sample_rate_hz

    def push(self, pressure_pa: ArrayLike) -> None:
        """Append a block of pressure samples, Pa."""
        e, y = self.meter.push_squares(pressure_pa)
        if e.size == 0:
            return
        m = self.slot_samples
        pos = self._n % m  # samples already in the unfinished slot
        # Segments of this block between slot boundaries; the first one
        # continues the unfinished slot when pos > 0.
        starts = np.arange((m - pos) % m, e.size, m)
        if starts.size == 0 or starts[0] != 0:
            starts = np.concatenate(([0], starts))
        e_sum = np.add.reduceat(e, starts)
        p_max = np.maximum.reduceat(y, starts)
        e_sum[0] += self._part_e
        p_max[0] = max(p_max[0], self._part_p)
        last_done = (self._n + e.size) % m == 0
        n_done = starts.size if last_done else starts.size - 1
        self._append(e_sum[:n_done], p_max[:n_done])
        self._part_e, self._part_p = (0.0, 0.0) if last_done else (float(e_sum[-1]), float(p_max[-1]))
        self._n += e.size

    def _append(self, energy: NDArray[np.float64], peak: NDArray[np.float64]) -> None:
        """Append finished slots; amortised O(1) growth, old slots dropped past history_s."""
        need = self._len + energy.size
        if self._keep is not None and need > 2 * self._keep:
            drop = need - self._keep
            keep_old = max(0, self._len - drop)
            self._store[:, :keep_old] = self._store[:, self._len - keep_old:self._len]
            self._first_slot += drop
            energy, peak = energy[max(0, drop - self._len):], peak[max(0, drop - self._len):]
            self._len = keep_old
            need = self._len + energy.size
        if need > self._store.shape[1]:
            grown = np.zeros((2, max(need, 2 * self._store.shape[1])))
            grown[:, :self._len] = self._store[:, :self._len]
            self._store = grown
        self._store[0, self._len:need] = energy
        self._store[1, self._len:need] = peak
        self._len = need

    def summary(self, start_s: float = 0.0, end_s: float | None = None) -> LevelSummary:
        """Leq and Lmax between two stream times, s (clipped to the recorded span).

        Raises:
            ParameterError: the interval is empty or outside the kept history.
        """
        m, fs = self.slot_samples, self.sample_rate_hz
        n_full = self._first_slot + self._len
        energy = np.append(self._store[0, :self._len], self._part_e)
        peak = np.append(self._store[1, :self._len], self._part_p)
        span_lo = self._first_slot * m
        span_hi = self._n
        lo = max(span_lo, round(check_real('start_s', start_s, 0.0, None, unit='s') * fs))
        hi = span_hi if end_s is None else min(span_hi, round(check_real('end_s', end_s, unit='s') * fs))
        if hi <= lo:
            raise ParameterError('end_s', end_s, f'an interval overlapping the recorded '
                                 f'{span_lo / fs:g}..{span_hi / fs:g} s after start_s = {start_s:g} s')
        # Slot j (absolute) covers samples [j m, min((j+1) m, n)).
        j = np.arange(self._first_slot, n_full + 1)
        s_lo = j * m
        s_hi = np.minimum(s_lo + m, span_hi)
        width = np.maximum(s_hi - s_lo, 1)
        overlap = np.clip(np.minimum(s_hi, hi) - np.maximum(s_lo, lo), 0, None)
        total = float(np.sum(energy * overlap / width))
        touched = overlap > 0
        return LevelSummary(lo / fs, hi / fs, _level(total / (hi - lo)), _level(float(np.max(peak[touched]))))


def _as_pressure(pressure_pa: ArrayLike) -> NDArray[np.float64]:
    x = np.asarray(pressure_pa, dtype=np.float64)
    if x.ndim != 1:
        raise ParameterError('pressure_pa.shape', x.shape, 'a 1-D array')
    if not np.isfinite(x).all():
        raise ParameterError('pressure_pa', 'non-finite samples', 'finite values (condition the input first)')
    return x


def _level(mean_square: float) -> float:
    return 10.0 * math.log10(mean_square) - _DB_P_REF if mean_square > 0.0 else -math.inf


def _levels(mean_square: NDArray[np.float64]) -> NDArray[np.float64]:
    with np.errstate(divide='ignore'):
        return 10.0 * np.log10(mean_square) - _DB_P_REF
