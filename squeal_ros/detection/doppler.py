"""Source frequency of a tracked tone: the Doppler glide of a wayside pass-by undone.

A source moving at speed V on a straight line at closest distance d from a fixed
microphone is received at ``f = f0 / (1 - M cos theta)``, M = V/c, theta between
its velocity and the direction to the microphone: ``f_a = f0 / (1 - M)`` long
before the pass, ``f_r = f0 / (1 + M)`` long after it, f0 itself at the closest
approach. The approach and recession frequencies give back both the source
frequency and the speed:

    f_s = 2 f_a f_r / (f_a + f_r),     V = c (f_a - f_r) / (f_a + f_r),

exactly (the harmonic mean of f0/(1-M) and f0/(1+M) is f0).

A track seldom starts and ends far enough from the pass for ``f_a`` and ``f_r``
to be read off directly (at x = -/+2d, cos theta = +/-0.89 only), so they are the
asymptotes of the pass-by curve fitted to the whole track (least squares on 1/f,
linear in 1/f0 and M/f0 for a given pass time and time scale; :func:`_fit`):

    f(t) = f0 / (1 + M u / sqrt(1 + u^2)),    u = (t - t0) / tau,  tau = d / V,

with f0, M, t0 and tau free. The sound's travel time shifts and slightly skews
the received curve (the retarded time of
:func:`squeal_ros.detection.synthetic.passby_received_frequency`), which the model
above leaves out: on exact retarded-time tracks (d = 3.75-25 m, from -3 or -1.5 d/V
to 3 d/V) the fitted f0 is within 0.004 % of the source frequency at 5 m/s, 0.011 %
at 8.33 m/s, 0.035 % at 15 m/s and 0.13 % at 30 m/s (about M^2 / 6).

A track shows the glide when it lasts at least the time the source takes from
x = -d to x = +d (2 d / V, 71 % of the full glide) and the fitted pass time lies
inside it. A track that does not glide (fitted M below a fifth of V/c) may be a
wheel still far away (approaching from 30 m at 8.33 m/s its frequency changes
by 0.2 % in 1.8 s, below the 0.5 % = V/(5c) that counts as a glide) or a
stationary source: it is resolved only when it stays flat for the time a wheel
takes to cross the whole audible stretch, 2 r / V (r =
``audible_range_m``, default 30 m, where a squeal is 12 dB below its level at
7.5 m): then it is a stationary source, not a wheel of the passing train (a
bell, a signal, a fixed machine), method ``'stationary'``, never matched.
Without a known speed a flat track is taken at its frequency (method
``'glide'``, implied speed about 0). Shorter tracks cannot tell: the caller
falls back to the window ``f (1 -/+ V/c)``.
An onboard microphone moves with the wheel: no Doppler shift.

Glide rate of a live track (:func:`track_ratios`, :func:`consistent_ratios`). Before a
track shows its glide it is matched within the Doppler window, but how little it glided
already says where the wheel can be. A tone heard at r = f / f0 is at cos theta =
(1 - 1/r) / M, and glides at

    |d ln f / dt| = M (V / d) sin^3 theta / (1 - M cos theta),    d cos theta / dt = -(V/d) sin^3 theta,

fastest at the closest approach (at 8.33 m/s and 7.5 m: 2.7 %/s, 1.35 % in 0.5 s, ten bins of
5.9 Hz at 4 kHz). The positions whose glide over the track's span exceeds its measured change
(first and last 0.2 s, medians) by more than the measurement tolerance (a quarter bin, the
worst bias of the interpolated peak with noise and chirp, plus three standard errors of the
two medians from the track's own frame-to-frame jitter) are not the wheel's: the ratios
they would give are taken out of the window. The glide is judged at its slowest: speed
``V (1 - speed_tolerance)`` and the wheel ``distance_factor`` times farther than the
receiver distance d of the configuration (default 2: the far rail, the far track of a double
line), both of which slow it; a shorter distance or a higher speed only glide faster. A
steady tone at a predicted line is thus refused within about a second (the wheel would
have to be beyond +-d, heard at ``f0 / (1 -/+ M cos theta)`` with ``|cos theta| >= 0.7`` at
2-4 kHz after 0.5 s),
while a tone far out in the window (a wheel 30 m away glides little) keeps its match.

Units SI: s, Hz, m, m/s. No ROS.
"""
from __future__ import annotations

import bisect
import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numpy.typing import ArrayLike, NDArray

from squeal_ros.acoustics import SPEED_OF_SOUND_M_S
from squeal_ros.validation import ParameterError, check_real

__all__ = ['SOURCE_METHODS', 'SourceFrequency', 'consistent_ratios', 'glide_duration_s', 'passby_curve',
           'source_frequency', 'track_ratios']

#: How a source frequency was obtained: from the glide of a wayside track, as the tone of an
#: onboard microphone, not resolved (wayside track too short: the Doppler window applies), or
#: a stationary source (a long wayside track that does not glide while the train moves).
SOURCE_METHODS = ('glide', 'onboard', 'doppler_window', 'stationary')
#: Track length needed without a known speed, s (2 d / V for 7.5 m at 7.5 m/s).
_DEFAULT_GLIDE_S = 2.0
#: Largest Mach number of a train the fit accepts (100 m/s).
_MAX_MACH = 0.3
#: Points the fit uses at most (medians over groups of frames of a longer track).
_FIT_POINTS = 60
#: cos theta of the positions judged by :func:`consistent_ratios` (0.005 apart: 0.012 % of ratio at 8.33 m/s).
_COS = np.linspace(-1.0, 1.0, 401)
#: Length of the end segments whose medians give a track's change, s.
_END_S = 0.2
#: Shortest span over which a track's change is judged, s (shorter: the tolerance is all there is).
_MIN_SPAN_S = 0.3
#: Floor of the tolerance of a change, bins (the interpolated peak's bias under noise and glide).
_RESOLUTION_BINS = 0.25
#: Ratio intervals, sorted and disjoint: (lower, upper) received / source frequency.
Ratios = tuple[tuple[float, float], ...]


@dataclass(frozen=True)
class SourceFrequency:
    """The source frequency of a tone and how it was found.

    Attributes:
        frequency_hz: source frequency, Hz (for ``doppler_window`` the track's
            peak-level frequency, Doppler-shifted by an unknown amount).
        method: one of :data:`SOURCE_METHODS`.
        approach_hz, recession_hz: f_a and f_r of the fitted glide, Hz (None unless ``glide``).
        implied_speed_m_s: c (f_a - f_r) / (f_a + f_r), m/s (None unless ``glide``).
        pass_time_s: fitted time of closest approach, s (None unless ``glide``).
        note: what limited the estimate ('' when nothing did).
    """

    frequency_hz: float
    method: str
    approach_hz: float | None = None
    recession_hz: float | None = None
    implied_speed_m_s: float | None = None
    pass_time_s: float | None = None
    note: str = ''


def passby_curve(t_s, f0_hz: float, mach: float, t0_s: float, tau_s: float):
    """Received frequency, Hz, of the pass-by model at times ``t_s`` (module docstring)."""
    u = (np.asarray(t_s, float) - t0_s) / tau_s
    return f0_hz / (1.0 + mach * u / np.sqrt(1.0 + u * u))


def glide_duration_s(speed_m_s: float, distance_m: float) -> float:
    """Shortest track, s, that shows the glide: 2 d / V (2 s when the speed is unknown, V < 0.5 m/s)."""
    v = check_real('speed_m_s', speed_m_s, 0.0, SPEED_OF_SOUND_M_S, hi_open=True, unit='m/s')
    d = check_real('receiver_distance_m', distance_m, 0.0, 1000.0, lo_open=True, unit='m')
    return 2.0 * d / v if v >= 0.5 else _DEFAULT_GLIDE_S


def source_frequency(times_s: ArrayLike, frequencies_hz: ArrayLike, mounting: str = 'wayside',
                     speed_m_s: float = 0.0, distance_m: float = 7.5, peak_frequency_hz: float | None = None,
                     speed_of_sound_m_s: float = SPEED_OF_SOUND_M_S,
                     audible_range_m: float = 30.0) -> SourceFrequency:
    """The source frequency of a track (module docstring).

    Args:
        times_s, frequencies_hz: the track, one entry per frame (s, Hz).
        mounting: 'wayside' or 'onboard'.
        speed_m_s: train speed, m/s (0: unknown).
        distance_m: closest distance of the wheels from the microphone, m.
        peak_frequency_hz: the frequency reported when the glide cannot be
            resolved (default the track's median), Hz.
        audible_range_m: distance along the track within which a squealing wheel is
            heard, m: a flat track lasting 2 r / V is a stationary source.
    """
    t = np.asarray(times_s, float)
    f = np.asarray(frequencies_hz, float)
    if t.shape != f.shape or t.ndim != 1 or t.size == 0:
        raise ParameterError('track', f'{t.shape} and {f.shape}', 'times and frequencies of equal length >= 1')
    ok = np.isfinite(t) & np.isfinite(f) & (f > 0)
    t, f = t[ok], f[ok]
    if t.size == 0:
        raise ParameterError('track.frequencies_hz', 'no finite value', 'frequencies > 0 Hz')
    peak = float(np.median(f)) if peak_frequency_hz is None else float(peak_frequency_hz)
    if mounting == 'onboard':
        return SourceFrequency(peak, 'onboard')
    need = glide_duration_s(speed_m_s, distance_m)
    span = float(t[-1] - t[0])
    if span < need or t.size < 8:
        return SourceFrequency(peak, 'doppler_window',
                               note=f'track {span:.2f} s shorter than the {need:.2f} s that show the glide')
    fit = _fit(t, f, speed_m_s, distance_m, speed_of_sound_m_s)
    f0, mach, t0 = fit
    f_a, f_r = f0 / (1.0 - mach), f0 / (1.0 + mach)
    f_s = 2.0 * f_a * f_r / (f_a + f_r)
    v_implied = speed_of_sound_m_s * (f_a - f_r) / (f_a + f_r)
    # A glide shows its pass time; a tone that does not glide over this long is a stationary source.
    expected = speed_m_s / speed_of_sound_m_s if speed_m_s >= 0.5 else 0.0
    gliding = mach > max(0.2 * expected, 5e-4)
    if gliding and not t[0] <= t0 <= t[-1]:
        return SourceFrequency(peak, 'doppler_window',
                               note='glide without its pass time (only the approach or the recession)')
    if not gliding and expected > 0.0:
        if span < 2.0 * audible_range_m / speed_m_s:
            return SourceFrequency(peak, 'doppler_window',
                                   note=f'no glide over {span:.1f} s: a distant wheel or a stationary source')
        return SourceFrequency(float(f_s), 'stationary', float(f_a), float(f_r), float(v_implied), None,
                               f'no glide over {span:.1f} s at {speed_m_s:.1f} m/s: a stationary source, '
                               'not a wheel of the passing train')
    note = '' if gliding else 'no glide (speed unknown): taken as a stationary tone'
    return SourceFrequency(float(f_s), 'glide', float(f_a), float(f_r), float(v_implied), float(t0), note)


def _fit(t, f, speed_m_s: float, distance_m: float, c: float) -> tuple[float, float, float]:
    """(f0, M, t0) of the pass-by curve fitted to a track.

    ``1/f = (1 + M s(t)) / f0`` is linear in a = 1/f0 and b = M/f0 for a given pass time t0
    and time scale tau (s = u / sqrt(1 + u^2), u = (t - t0)/tau): the least-squares (a, b) have a
    closed form, and (t0, tau) are found on a grid refined four times around its best point.
    A Huber reweighting of the final (a, b) keeps a few tracker outliers from pulling the estimate.
    """
    # Quantiles from one sort (np.median and np.percentile cost more than the whole fit here).
    fs = np.sort(f)
    q = (fs.size - 1) * np.array([0.05, 0.5, 0.95])
    lo_q, f_mid, hi_q = (float(v) for v in np.interp(q, np.arange(fs.size), fs))
    t_mid = float(t[t.size // 2])
    expected = speed_m_s / c if speed_m_s >= 0.5 else 0.0
    # A flat track (its whole range below a fifth of the glide a passing wheel would show) needs
    # no fit: a stationary tone at its median.
    if expected > 0.0 and (hi_q - lo_q) / f_mid < 0.2 * expected:
        return f_mid, 0.0, t_mid
    if t.size > _FIT_POINTS:
        # Means over equal groups of frames: the fit's cost does not grow with the track.
        edges = np.linspace(0, t.size, _FIT_POINTS + 1).astype(int)[:-1]
        counts = np.diff(np.append(edges, t.size))
        t = np.add.reduceat(t, edges) / counts
        f = np.add.reduceat(f, edges) / counts
    y = 1.0 / f
    yc = y - float(y.mean())
    ss = float(np.sum(yc ** 2))
    span = max(float(t[-1] - t[0]), 1e-3)
    t0s = np.linspace(t[0] - 0.5 * span, t[-1] + 0.5 * span, 25)
    taus = np.exp(np.linspace(math.log(max(0.01, span / 400.0)), math.log(10.0 * span), 16))
    n1 = taus.size
    for _ in range(5):
        cost = _grid_terms(t, yc, t0s, taus, ss)[0]
        best = int(np.argmin(cost))
        i, j = best // n1, best % n1
        dt0 = t0s[1] - t0s[0]
        rt = taus[1] / taus[0]
        best_t0, best_tau = float(t0s[i]), float(taus[j])
        t0s = _linspace(best_t0 - dt0, best_t0 + dt0, 9)
        taus = best_tau * np.exp(_linspace(-math.log(rt), math.log(rt), 9))
        n1 = 9
    s = _shape(t, best_t0, best_tau)
    w = np.ones_like(y)
    for _ in range(2):
        a_, b_ = _weighted_line(s, y, w)
        r = y - a_ - b_ * s
        sigma = 1.4826 * float(np.sort(np.abs(r))[r.size // 2]) + 1e-15
        w = np.minimum(1.0, 2.0 * sigma / np.maximum(np.abs(r), 1e-300))
    if not (a_ > 0.0 and math.isfinite(a_)):
        return f_mid, 0.0, t_mid
    f0, mach = 1.0 / a_, b_ / a_
    if mach < 0.0:
        # A rising tone is no pass-by: report its centre as a flat tone.
        return f_mid, 0.0, t_mid
    return float(f0), float(min(mach, _MAX_MACH)), best_t0


def _shape(t, t0: float, tau: float):
    u = (t - t0) / tau
    return u / np.sqrt(1.0 + u * u)


def _linspace(start: float, stop: float, num: int) -> NDArray[np.float64]:
    """np.linspace(start, stop, num) for finite scalars and num >= 2, by its own arithmetic (start
    plus k times the step, the last point set to stop) without its overhead, which was a sixth of a fit."""
    step = (stop - start) / (num - 1)
    if step == 0.0 or not math.isfinite(step):
        return np.linspace(start, stop, num)   # numpy's separate path for a vanishing step
    y = np.arange(num, dtype=np.float64) * step
    y += start
    y[-1] = stop
    return y


def _linear_fit(t, y, t0s, taus):
    """Residual sum of squares and (a, b) of y = a + b s(t; t0, tau) on a (t0, tau) grid."""
    ym = float(y.mean())
    yc = y - ym
    cost, b, sm = _grid_terms(t, yc, t0s, taus, float(np.sum(yc ** 2)))
    return cost, ym - b * sm, b


def _grid_terms(t, yc, t0s, taus, ss: float):
    """Residual sum of squares, slope b and mean of s(t; t0, tau) on a (t0, tau) grid, from the
    deviations ``yc`` of y from its mean and their sum of squares ``ss``."""
    # s = u / sqrt(1 + u^2), u = (t - t0) / tau, in place: two grid-sized arrays instead of six
    # (the first grid's temporaries outgrew the cache and tripled the time), the same arithmetic.
    s = (t[None, None, :] - t0s[:, None, None]) / taus[None, :, None]
    w = s * s
    w += 1.0
    np.sqrt(w, out=w)
    np.divide(s, w, out=s)
    del w
    sm = np.add.reduce(s, axis=2) / t.size   # np.mean's sum and division, without its wrapper
    ds = np.subtract(s, sm[..., None], out=s)
    var_s = np.einsum('ijk,ijk->ij', ds, ds)
    cov = ds @ yc
    b = cov / np.maximum(var_s, 1e-300)
    cost = ss - cov * b
    return np.where(var_s > 1e-12, cost, np.inf), b, sm


def _weighted_line(s, y, w):
    sw = float(w.sum())
    sm, ym = float(w @ s) / sw, float(w @ y) / sw
    var = float(w @ ((s - sm) ** 2))
    b = float(w @ ((s - sm) * (y - ym))) / var if var > 1e-300 else 0.0
    return ym - b * sm, b


def consistent_ratios(span_s: float, change_rel: float, tolerance_rel: float, speed_m_s: float,
                      distance_m: float, after_s: float = 0.0, speed_tolerance_rel: float = 0.1,
                      distance_factor: float = 2.0,
                      speed_of_sound_m_s: float = SPEED_OF_SOUND_M_S) -> Ratios:
    """Received-to-source frequency ratios at which a wheel glides as little as a track did.

    The track is heard from ``span_s - after_s`` before the moment judged to ``after_s`` after
    it and changed by ``change_rel`` (|ln f_end / f_start|) in that time. A wheel at cos theta
    at that moment, at the slowest glide (module docstring), changes by
    ``|ln (1 - M' cos theta_end) - ln (1 - M' cos theta_start)|``; the positions where that exceeds
    ``change_rel + tolerance_rel`` are left out. The result is the ratios ``1 / (1 - M' cos theta)``
    of the other positions, each widened by ``tolerance_rel``, as disjoint intervals; they always
    include everything beyond the slowest window ``1 / (1 -/+ M')`` (a wheel far away glides as
    slowly as you like).

    Args:
        span_s: duration over which the change was measured, s.
        change_rel: measured |ln f_end / f_start|.
        tolerance_rel: its uncertainty, relative.
        speed_m_s: train speed, m/s (> 0).
        distance_m: receiver distance of the configuration, m.
        after_s: part of the span after the moment judged, s (0: the track's latest frame).
        speed_tolerance_rel: relative uncertainty of the speed.
        distance_factor: the wheel may be up to this many times farther than ``distance_m``.
    """
    v = check_real('speed_m_s', speed_m_s, 0.0, speed_of_sound_m_s, lo_open=True, hi_open=True, unit='m/s')
    d = check_real('receiver_distance_m', distance_m, 0.0, 1000.0, lo_open=True, unit='m')
    v_slow = v * (1.0 - check_real('speed_tolerance_rel', speed_tolerance_rel, 0.0, 1.0, hi_open=True))
    d_far = d * check_real('distance_factor', distance_factor, 1.0, 100.0)
    mach = v_slow / speed_of_sound_m_s
    before = max(float(span_s) - float(after_s), 0.0)
    x, ratio = _positions(d_far, mach)

    def cos_at(xx):
        return -xx / np.hypot(xx, d_far)

    change = np.abs(np.log1p(-mach * cos_at(x + v_slow * float(after_s))) - np.log1p(-mach * cos_at(x - v_slow * before)))
    ok = np.concatenate(([True], change <= float(change_rel) + float(tolerance_rel), [True]))
    # Runs of consistent positions, as ratio intervals widened by the tolerance.
    edges = np.flatnonzero(np.diff(np.concatenate(([0], ok.astype(np.int8), [0]))))
    widen = 1.0 + float(tolerance_rel)
    out: list[tuple[float, float]] = []
    for a, b in zip(edges[::2], edges[1::2]):
        lo = 0.0 if a == 0 else float(ratio[a]) / widen
        hi = math.inf if b == ratio.size else float(ratio[b - 1]) * widen
        if out and lo <= out[-1][1]:
            out[-1] = (out[-1][0], hi)
        else:
            out.append((lo, hi))
    return tuple(out)


@lru_cache(maxsize=64)
def _positions(d_far: float, mach: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The positions along the track of the cosines _COS[1:-1], m, and the ratios 1 / (1 - M cos theta)
    of all of _COS (read-only): one configuration asks for the same few at every call."""
    c = _COS[1:-1]
    out = (-d_far * c / np.sqrt(1.0 - c * c), 1.0 / (1.0 - mach * _COS))
    for a in out:
        a.setflags(write=False)
    return out


def track_ratios(times_s: Sequence[float], frequencies_hz: Sequence[float], speed_m_s: float, distance_m: float,
                 resolution_hz: float, speed_tolerance_rel: float = 0.1, distance_factor: float = 2.0,
                 moments: Sequence[float] = (1.0,)) -> Ratios | None:
    """The ratios of :func:`consistent_ratios` for a wayside track (None: nothing to judge).

    The change is that of the medians of the track's first and last 0.2 s, between their
    median times; its tolerance a quarter of ``resolution_hz`` (the bin spacing) plus three
    standard errors of the two medians, from the track's frame-to-frame jitter (second
    differences). None when the speed is unknown (< 0.5 m/s) or the span is below 0.3 s.

    Args:
        times_s, frequencies_hz: the track so far (s, Hz).
        speed_m_s: train speed, m/s.
        distance_m: receiver distance of the configuration, m.
        resolution_hz: bin spacing of the spectrum, Hz.
        moments: where in the span the frequency to be matched was heard, as fractions of it
            (1: the latest frame; several: the union of their ratios, for a frequency heard
            anywhere in the track).
    """
    n = len(times_s)
    if speed_m_s < 0.5 or n < 6:
        return None
    t_first, t_last = float(times_s[0]), float(times_s[-1])
    if t_last - t_first < _MIN_SPAN_S + _END_S:
        return None
    # Only the end segments are read: the cost does not grow with the track.
    h = bisect.bisect_right(times_s, t_first + _END_S)
    k = bisect.bisect_left(times_s, t_last - _END_S)
    head_t, tail_t = list(times_s[:h]), list(times_s[k:])
    head_f, tail_f = list(frequencies_hz[:h]), list(frequencies_hz[k:])
    span = _median(tail_t) - _median(head_t)
    if span < _MIN_SPAN_S:
        return None
    f_start, f_end = _median(head_f), _median(tail_f)
    change = abs(math.log(f_end / f_start))
    # Second differences remove a glide; their MAD gives the frame-to-frame jitter.
    d2 = [a - 2.0 * b + c for seg in (head_f, tail_f) for a, b, c in zip(seg, seg[1:], seg[2:])]
    jitter = 0.0
    if d2:
        mid = _median(d2)
        jitter = 1.4826 * _median([abs(v - mid) for v in d2]) / math.sqrt(6.0)
    # Standard error of a median of n frames: 1.25 sigma / sqrt(n); two medians differ.
    se = 1.25 * jitter * math.hypot(1.0 / math.sqrt(len(head_f)), 1.0 / math.sqrt(len(tail_f)))
    tol = (_RESOLUTION_BINS * resolution_hz + 3.0 * se) / min(f_start, f_end)
    out: list[tuple[float, float]] = []
    for frac in moments:
        out += consistent_ratios(span, change, tol, speed_m_s, distance_m, (1.0 - float(frac)) * span,
                                 speed_tolerance_rel, distance_factor)
    out.sort()
    merged: list[tuple[float, float]] = []
    for lo, hi in out:
        if merged and lo <= merged[-1][1]:
            merged[-1] = (merged[-1][0], max(hi, merged[-1][1]))
        else:
            merged.append((lo, hi))
    return tuple(merged)


def _median(v: Sequence[float]) -> float:
    """Median of a short list (sorting a few values costs less than numpy's call)."""
    w = sorted(v)
    m = len(w) // 2
    return float(w[m]) if len(w) % 2 else 0.5 * float(w[m - 1] + w[m])
