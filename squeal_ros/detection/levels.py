"""Time-domain frequency weighting, LAeq, LAF(t) and LAFmax (IEC 61672-1).

The A- (and C-) weighting filters are the IEC 61672-1 Annex E analogue
responses (poles at f1 = 20.6 Hz (double), f2 = 107.7 Hz, f3 = 737.9 Hz,
f4 = 12194 Hz (double), four zeros at 0 Hz for A, two for C), built from three
factors (:class:`WeightingDesign`):

- the double pole f1 with two zeros at 0 Hz, by the bilinear transform (its
  frequency warping is negligible where this factor is not flat);
- the double pole f4 by a rational fit: the bilinear transform would put its
  zeros at Nyquist, and at 48 kHz the plain bilinear C reads -0.53 dB at 8 kHz,
  -1.22 dB at 10 kHz, -2.74 dB at 12.5 kHz, -6.22 dB at 16 kHz and -15.67 dB at
  20 kHz: inside the class-1 acceptance limits of IEC 61672-1 Table 3
  (-3.1, -3.6, -6.0, -17 dB, none at 20 kHz) but using most of them. Two fits
  are made at each rate: the square of a degree-3 fit of one pole (three
  second-order sections) and a free degree-4 fit of the square (two sections).
  The free fit is taken where none of its poles lies within 0.01 of a zero and
  its A and C errors (below) are no larger than the square's: from about
  30 kHz (32, 44.1, 48, 88.2, 96 kHz; 0.001 dB and better there). Below, it
  puts a near-cancelling pole-zero pair by Nyquist (distance 1e-10 to 1e-2, and
  0.03 dB off at 26 kHz), so 8 to about 29.5 kHz keep the square;
- for A, the poles f2, f3 with two more zeros at 0 Hz: (1 - z^-1)^2 exactly,
  times a rational fit of the rest (the bilinear map warps it by 0.16 dB at
  fs/3 at 8 kHz).

The fits are least squares on the relative error of |H|^2 from 0 Hz to
0.46 fs (Sanathanan-Koerner iterations of the linear fit of |H|^2 as a ratio
of cosine series, minimum-phase spectral factors). The cascades follow
:func:`squeal_ros.acoustics.a_weighting_db` and ``c_weighting_db`` within
0.015 dB (A) and 0.006 dB (C) from 10 Hz to 0.46 fs at every rate from 8 to
96 kHz (both within 0.001 dB from 10 Hz to 0.46 fs at 44.1 and 48 kHz;
measured in the tests), well inside the class-1 limits: 6 sections for A and 4
for C below about 30 kHz, 5 and 3 above (one recursion fewer per sample for
the pass-by meter), minimum phase. Each cascade is
one second-order-section array run with carried state, so results do not
depend on how the stream is cut into blocks.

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

from squeal_ros.acoustics import DB_P_REF, a_weighting_db, c_weighting_db
from squeal_ros.detection.recursion import first_order, sosfilt
from squeal_ros.validation import ParameterError, check_choice, check_real, check_sample_rate

#: IEC 61672-1 Annex E pole frequencies, Hz (eqs E.2-E.5; same values as squeal_ros.acoustics).
_F1, _F2, _F3, _F4 = 20.598997, 107.65265, 737.86223, 12194.217
#: Frequency weightings available in the time domain ('Z': none).
WEIGHTINGS = ('A', 'C', 'Z')
#: Time constants of IEC 61672-1, s: F (Fast) and S (Slow).
TIME_CONSTANTS_S = {'F': 0.125, 'S': 1.0}

#: Degree of the rational fit of one f4 pole (the low-pass is its square: three second-order sections).
_LP_DEGREE = 3
#: The free fit of the f4 square has twice this degree (two second-order sections).
_LP_FREE_HALF_DEGREE = 2
#: The free fit is refused when a pole lies this close to a zero (z plane): a near-cancelling pair,
#: a section spent on nothing and ill-conditioned where it closes in (fs 26.5 to 28.5 kHz: 1e-10).
_LP_FREE_MIN_SEPARATION = 0.01
#: Highest frequency of the fits, as a fraction of the sample rate.
FIT_TOP_FRACTION = 0.46


def _check_fs(fs: float) -> float:
    return check_sample_rate(fs)


def fit_top_hz(sample_rate_hz: float) -> float:
    """Upper end of the range in which the digital weightings follow IEC 61672-1 Annex E, Hz."""
    return FIT_TOP_FRACTION * sample_rate_hz


def _spectral_factor(c: NDArray[np.float64]) -> NDArray[np.float64]:
    """Minimum-phase b (b[0] > 0) with |B(e^jw)|^2 = c0 + 2 sum_k c_k cos(k w)."""
    m = c.size - 1
    roots = np.roots(np.concatenate((c[::-1], c[1:])))
    b = np.real(np.poly(roots[np.argsort(np.abs(roots))][:m]))
    return b * math.sqrt(float(c[0] + 2.0 * np.sum(c[1:]))) / abs(float(np.sum(b)))


def _magnitude_fit(target: NDArray[np.float64], omega: NDArray[np.float64], degree: int,
                   iterations: int = 10) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Minimum-phase (b, a), a[0] = 1, of the given degree with |B/A|^2 close to ``target`` on ``omega``.

    |B|^2 and |A|^2 are cosine series P and Q, so P - target Q is linear in their coefficients;
    weighting that equation error by 1 / (target Q) of the previous pass (Sanathanan-Koerner)
    makes the least squares act on the relative error of |H|^2, i.e. on dB.
    """
    basis = np.cos(np.outer(omega, np.arange(degree + 1)))
    basis[:, 1:] *= 2.0
    q = np.ones_like(omega)
    p_coef = d_coef = np.zeros(0)
    for _ in range(iterations):
        w = 1.0 / (target * q)
        lhs = np.hstack((basis, -target[:, None] * basis[:, 1:])) * w[:, None]
        sol = np.linalg.lstsq(lhs, target * basis[:, 0] * w, rcond=None)[0]
        p_coef, d_coef = sol[:degree + 1], np.concatenate(([1.0], sol[degree + 1:]))
        q = basis @ d_coef
    b, a = _spectral_factor(p_coef), _spectral_factor(d_coef)
    return b / a[0], a / a[0]


def _nearest(values: NDArray[np.complex128], to: complex, real_only: bool = False) -> int:
    """Index of the element of ``values`` nearest ``to`` (of the real ones only with ``real_only``)."""
    order = np.argsort(np.abs(values - to))
    if not real_only:
        return int(order[0])
    return int(order[np.nonzero(np.isreal(values[order]))[0][0]])


def _conjugate_halves(r: NDArray[np.complex128]) -> NDArray[np.complex128]:
    """One root of each conjugate pair (upper half plane, pairs averaged), then the real roots,
    each group by real part: the order scipy.signal's _cplxreal gives, for roots from np.roots."""
    tol = 100.0 * np.finfo(np.float64).eps
    r = r[np.lexsort((np.abs(r.imag), r.real))]
    real = np.abs(r.imag) <= tol * np.abs(r)
    # Sorted by real part, then |imag|: the i-th upper root is the conjugate of the i-th lower one
    # (np.roots gives a pair exactly equal real parts; scipy also reorders runs of real parts equal
    # within the tolerance, which changes nothing for roots equal or distinct in their real parts).
    upper, lower = r[~real & (r.imag > 0)], r[~real & (r.imag < 0)]
    if upper.size != lower.size or np.any(np.abs(upper - lower.conj()) > tol * np.abs(lower)):
        raise RuntimeError('weighting design: a complex root without its conjugate')
    return np.concatenate(((upper + lower.conj()) / 2, r[real].real))


def _section(zeros: list[complex], poles: list[complex]) -> NDArray[np.float64]:
    """One second-order section [b0, b1, b2, 1, a1, a2] from two zeros and two poles."""
    return np.concatenate((np.real(np.poly(zeros)), np.real(np.poly(poles))))


def _zpk_to_sos(z: NDArray[np.complex128], p: NDArray[np.complex128], k: float) -> NDArray[np.float64]:
    """Second-order sections of a digital filter with as many zeros as poles (an even number,
    real or in conjugate pairs), gain k: scipy.signal.zpk2sos with its default pairing 'nearest'.

    As scipy does it: the pole nearest the unit circle goes into the last section with the zero
    nearest to it (a complex one with its conjugate; a real zero with the next real zero nearest
    the pole), a real pole with the next real pole nearest the unit circle; repeated until all
    are used; the gain goes into the first section. (Design time only: this keeps scipy.signal,
    0.4 to 0.7 s of imports, off the start-up; the sections equal scipy's, tested.)
    """
    if z.size != p.size or p.size % 2:
        raise RuntimeError('weighting design: sections need as many zeros as poles, an even number')
    sos = np.zeros((p.size // 2, 6))
    # Real roots come in even numbers here, so a real pole always finds a second real pole and a
    # real zero a second real zero (scipy's special cases for odd counts do not arise).
    z, p = _conjugate_halves(z), _conjugate_halves(p)

    def worst(values: NDArray[np.complex128]) -> int:
        return int(np.argmin(np.abs(1.0 - np.abs(values))))

    for si in range(sos.shape[0] - 1, -1, -1):
        i = worst(p)
        p1 = p[i]
        p = np.delete(p, i)
        if np.isreal(p1) and np.isreal(p).sum() == 0:
            raise RuntimeError('weighting design: an odd number of real poles')
        if np.isreal(p1):
            real_idx = np.flatnonzero(np.isreal(p))
            j = int(real_idx[worst(p[real_idx])])
            p2 = p[j]
            p = np.delete(p, j)
        else:
            p2 = p1.conjugate()
        i = _nearest(z, p1)
        z1 = z[i]
        z = np.delete(z, i)
        if not np.isreal(z1):
            sos[si] = _section([z1, z1.conjugate()], [p1, p2])
        else:
            j = _nearest(z, p1, real_only=True)
            sos[si] = _section([z1, z[j]], [p1, p2])
            z = np.delete(z, j)
    sos[0, :3] *= k
    return sos


def _response(sections: NDArray[np.float64], f_hz: NDArray[np.float64], fs: float) -> NDArray[np.complex128]:
    z1 = np.exp(-2j * np.pi * np.asarray(f_hz, dtype=np.float64) / fs)[:, None]
    s = np.atleast_2d(sections)
    num = s[:, 0] + s[:, 1] * z1 + s[:, 2] * z1 * z1
    den = s[:, 3] + s[:, 4] * z1 + s[:, 5] * z1 * z1
    return np.prod(num / den, axis=1)


@dataclass(frozen=True)
class WeightingDesign:
    """The digital A and C weightings at one sample rate, as the factors of the module notes.

    C = c_gain hp lp; A = a_gain hp lp (1 - z^-1)^2 r_num / r_den.

    Attributes:
        sample_rate_hz: Hz.
        hp: (6,) second-order section: two zeros at z = 1, the double pole of f1 (bilinear).
        lp: (3, 6) or (2, 6) sections: the fitted low-pass of the double pole f4 (see the module notes).
        r_num, r_den: (3,) the fitted part with the poles of f2 and f3 (r_den[0] = 1).
        c_gain: C(1 kHz) = c_weighting_db(1000) (-0.062 dB re the Annex E definition).
        a_gain: A(1 kHz) = 0 dB.
    """

    sample_rate_hz: float
    hp: NDArray[np.float64]
    lp: NDArray[np.float64]
    r_num: NDArray[np.float64]
    r_den: NDArray[np.float64]
    c_gain: float
    a_gain: float

    def c_sos(self) -> NDArray[np.float64]:
        """C weighting, (4, 6) or (3, 6) second-order sections."""
        sos = np.vstack((self.hp, self.lp))
        sos[0, :3] *= self.c_gain
        return sos

    def c_to_a_sos(self) -> NDArray[np.float64]:
        """(2, 6) sections turning C-weighted into A-weighted pressure."""
        return np.array([[*(np.array([1.0, -2.0, 1.0]) * (self.a_gain / self.c_gain)), 1.0, 0.0, 0.0],
                         [*self.r_num, *self.r_den]])

    def a_sos(self) -> NDArray[np.float64]:
        """A weighting, (6, 6) or (5, 6) second-order sections."""
        return np.vstack((self.c_sos(), self.c_to_a_sos()))


@lru_cache(maxsize=32)
def weighting_design(sample_rate_hz: float) -> WeightingDesign:
    """The :class:`WeightingDesign` of a sample rate (8000..96000 Hz), cached."""
    fs = _check_fs(sample_rate_hz)
    w1 = 2.0 * math.pi * _F1
    k = 2.0 * fs
    p1 = (k - w1) / (k + w1)
    g1 = (k / (k + w1)) ** 2
    hp = np.array([g1, -2.0 * g1, g1, 1.0, -2.0 * p1, p1 * p1])
    top = fit_top_hz(fs)
    f = np.asarray((np.arange(1000) + 0.5) * (top / 1000.0), dtype=np.float64)
    omega = np.asarray(2.0 * np.pi * f / fs, dtype=np.float64)
    # The f2, f3 part without its two zeros at 0 Hz, which (1 - z^-1)^2 supplies exactly.
    s2 = f**4 / ((f**2 + _F2**2) * (f**2 + _F3**2))
    r_num, r_den = _magnitude_fit(np.asarray(s2 / (2.0 * np.sin(omega / 2.0)) ** 4, dtype=np.float64), omega, 2)
    # The double pole f4 as the square of one fitted pole (three sections), or where it is better
    # a free fit of the square (two sections: one recursion fewer per sample, see the module notes).
    target = np.asarray(1.0 / (1.0 + (f / _F4) ** 2), dtype=np.float64)
    b_lp, a_lp = _magnitude_fit(target, omega, _LP_DEGREE)
    z_lp, p_lp = np.tile(np.roots(b_lp), 2), np.tile(np.roots(a_lp), 2)
    design = _assemble(fs, hp, _zpk_to_sos(z_lp, p_lp, b_lp[0] ** 2), r_num, r_den)
    b_free, a_free = _magnitude_fit(np.asarray(target**2, dtype=np.float64), omega, 2 * _LP_FREE_HALF_DEGREE)
    z_free, p_free = np.roots(b_free), np.roots(a_free)
    if (np.min(np.abs(p_free[:, None] - z_free[None, :])) >= _LP_FREE_MIN_SEPARATION
            and np.all(np.abs(p_free) < 1.0)):
        free = _assemble(fs, hp, _zpk_to_sos(z_free.astype(np.complex128), p_free.astype(np.complex128),
                                             float(b_free[0])), r_num, r_den)
        if all(e_free <= e for e_free, e in zip(_design_errors_db(free), _design_errors_db(design))):
            design, p_lp = free, p_free
    for arr in (hp, design.lp, r_num, r_den):
        arr.flags.writeable = False
    poles = np.concatenate((p_lp, np.roots(r_den), [p1]))
    if not np.all(np.abs(poles) < 1.0):
        raise RuntimeError(f'weighting design at {fs:g} Hz: a fitted pole on or outside the unit circle')
    return design


def _assemble(fs: float, hp: NDArray[np.float64], lp: NDArray[np.float64], r_num: NDArray[np.float64],
              r_den: NDArray[np.float64]) -> WeightingDesign:
    """The design of these factors, its gains set at 1 kHz (C to c_weighting_db, A to 0 dB)."""
    k1 = np.array([1000.0])
    c_raw = abs(_response(np.vstack((hp, lp)), k1, fs)[0])
    s_raw = abs(_response(np.array([[1.0, -2.0, 1.0, 1.0, 0.0, 0.0], [*r_num, *r_den]]), k1, fs)[0])
    return WeightingDesign(fs, hp, lp, r_num, r_den,
                           c_gain=10.0 ** (float(c_weighting_db(k1)[0]) / 20.0) / c_raw,
                           a_gain=10.0 ** (float(a_weighting_db(k1)[0]) / 20.0) / (c_raw * s_raw))


def _design_errors_db(design: WeightingDesign) -> tuple[float, float]:
    """Largest |error| of the design's A and C against Annex E from 10 Hz to 0.46 fs, dB."""
    fs = design.sample_rate_hz
    f = np.geomspace(10.0, fit_top_hz(fs), 1500)
    return (float(np.max(np.abs(20.0 * np.log10(np.abs(_response(design.a_sos(), f, fs))) - a_weighting_db(f)))),
            float(np.max(np.abs(20.0 * np.log10(np.abs(_response(design.c_sos(), f, fs))) - c_weighting_db(f)))))


@lru_cache(maxsize=32)
def _weighting_sos(weighting: str, fs: float) -> NDArray[np.float64]:
    d = weighting_design(fs)
    sos = d.a_sos() if weighting == 'A' else d.c_sos()
    sos.flags.writeable = False
    return sos


def a_weighting_filter(sample_rate_hz: float, weighting: str = 'A') -> NDArray[np.float64]:
    """Digital A- (or C-) weighting as second-order sections (for :func:`~squeal_ros.detection.recursion.sosfilt`).

    Args:
        sample_rate_hz: sample rate, Hz, 8000..96000.
        weighting: 'A' or 'C' (IEC 61672-1 Annex E).

    Returns:
        (n_sections, 6) array (a fresh copy): A 6 sections and C 4, or 5 and 3 (the factors of
        :class:`WeightingDesign`, minimum phase). Gain at 1 kHz is exactly
        A(1 kHz) = 0 dB (C: -0.062 dB re the Annex E definition, i.e. c_weighting_db(1000)).
    """
    fs = _check_fs(sample_rate_hz)
    check_choice('weighting', weighting, ('A', 'C'))
    return _weighting_sos(weighting, fs).copy()  # scipy's sosfilt refuses read-only arrays


class WeightingFilter:
    """Streaming frequency weighting ('A', 'C' or 'Z') with carried state."""

    def __init__(self, sample_rate_hz: float, weighting: str = 'A') -> None:
        self.sample_rate_hz = _check_fs(sample_rate_hz)
        self.weighting = check_choice('weighting', weighting, WEIGHTINGS)
        self._sos = None if weighting == 'Z' else a_weighting_filter(self.sample_rate_hz, weighting)
        self.reset()

    def reset(self) -> None:
        """Zero the filter state (silence before the next sample)."""
        self._zi = np.zeros((0 if self._sos is None else self._sos.shape[0], 2))

    def push(self, pressure_pa: ArrayLike) -> NDArray[np.float64]:
        """Weighted pressure, Pa, one value per input sample."""
        x = _as_pressure(pressure_pa)
        if self._sos is None or x.size == 0:
            return x.copy()
        y, self._zi = sosfilt(self._sos, x, self._zi)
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
        self._y = 0.0   # the recursion's state: a times the last mean square, Pa^2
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
        y, self._y = first_order(1.0 - self._a, 0.0, -self._a, e, self._y)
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
    return 10.0 * math.log10(mean_square) - DB_P_REF if mean_square > 0.0 else -math.inf


def _levels(mean_square: NDArray[np.float64]) -> NDArray[np.float64]:
    with np.errstate(divide='ignore'):
        return 10.0 * np.log10(mean_square) - DB_P_REF
