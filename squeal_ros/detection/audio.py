"""Input conditioning of microphone blocks: checks, calibration, DC removal.

:class:`AudioConditioner` turns raw blocks (float samples in Pa, or integer
or float samples in arbitrary units with a sensitivity in Pa per unit) into
calibrated float64 pressure, checks each block for the faults of a real
acquisition chain (empty, non-finite, beyond any sound pressure, clipped, DC offset, sample-count gaps,
wrong sample rate, wrong shape or type) and reports them in a
:class:`BlockReport`. It never raises on bad data: a bad block is reported
and refused, and the next good block is processed normally.

DC offset is removed by a first-order high-pass IIR (bilinear transform of
s / (s + 2 pi f_c), default f_c = 2 Hz: -0.04 dB at 20 Hz) whose state is
carried from block to block, so the output does not depend on how the
stream is cut into blocks. The filter state is initialised with the first
sample of the stream (steady state for a constant input), so a constant
offset present from the start causes no transient.

:func:`sensitivity_from_calibrator` derives Pa per unit from a recording of
an acoustic calibrator (94 dB re 20 uPa at 1 kHz, IEC 60942).

No ROS imports.
"""
from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from squeal_ros.acoustics import P_REF_PA
from squeal_ros.detection.recursion import butter_highpass_first_order, first_order, first_order_zi
from squeal_ros.validation import ParameterError, check_real, check_sample_rate


class IssueKind(str, enum.Enum):
    """Kinds of input fault found in a block."""

    EMPTY = 'empty'
    NON_FINITE = 'non_finite'
    OUT_OF_RANGE = 'out_of_range'
    CLIPPING = 'clipping'
    DC_OFFSET = 'dc_offset'
    DROPOUT = 'dropout'
    SAMPLE_RATE = 'sample_rate'
    WRONG_SHAPE = 'wrong_shape'


#: Kinds after which the block's samples must not be trusted. DC offset is
#: removed by the high-pass and a dropout is a gap before the block (the
#: streaming state restarts and the block itself is good).
INVALIDATING = frozenset({IssueKind.EMPTY, IssueKind.NON_FINITE, IssueKind.OUT_OF_RANGE, IssueKind.CLIPPING,
                          IssueKind.SAMPLE_RATE, IssueKind.WRONG_SHAPE})
#: Kinds of a block whose samples are no pressure at all (refused: nothing downstream may use them).
REFUSED = frozenset({IssueKind.EMPTY, IssueKind.NON_FINITE, IssueKind.OUT_OF_RANGE,
                     IssueKind.SAMPLE_RATE, IssueKind.WRONG_SHAPE})

#: Largest calibrated sample the conditioner takes, Pa: ten times the atmosphere's pressure (214 dB
#: re 20 uPa). A sound wave in air cannot swing the pressure below zero, so no sound exceeds about
#: 1e5 Pa (194 dB); a larger sample is a wrong sensitivity or full scale, or a file that holds no
#: pressure. Beyond about 1e15 the single-precision spectra (and the pass-by meter's band frames)
#: would overflow to infinities.
MAX_PRESSURE_PA = 1.0e6


@dataclass(frozen=True)
class BlockIssue:
    """One fault of a block.

    Attributes:
        kind: the :class:`IssueKind`.
        message: what was found, with the value and the allowed range.
        count: number of samples concerned (clipped or non-finite samples,
            gap length of a dropout, negative for an overlap), else 0.
    """

    kind: IssueKind
    message: str
    count: int = 0


@dataclass(frozen=True)
class BlockReport:
    """Result of the checks of one block.

    Attributes:
        start_sample: stream index of the block's first sample.
        n_samples: samples in the block (0 when its shape or rate was refused).
        issues: the faults found, in the order checked.
    """

    start_sample: int
    n_samples: int
    issues: tuple[BlockIssue, ...] = ()

    @property
    def ok(self) -> bool:
        """True when no issue invalidates the block (see :data:`INVALIDATING`)."""
        return not any(i.kind in INVALIDATING for i in self.issues)

    @property
    def refused(self) -> bool:
        """True when the block's samples were refused (see :data:`REFUSED`): no pressure came out."""
        return any(i.kind in REFUSED for i in self.issues)

    @property
    def clipped(self) -> bool:
        """True when samples reached the clipping threshold."""
        return self.has(IssueKind.CLIPPING)

    @property
    def restarted(self) -> bool:
        """True when a dropout preceded the block and the streaming state was reset."""
        return self.has(IssueKind.DROPOUT)

    def has(self, kind: IssueKind) -> bool:
        """True when an issue of ``kind`` was found."""
        return any(i.kind is kind for i in self.issues)


@dataclass(frozen=True)
class AudioConfig:
    """Acquisition parameters of one microphone channel.

    Attributes:
        sample_rate_hz: expected sample rate, Hz, 8000..96000.
        sensitivity_pa_per_unit: Pa per input unit, > 0 (1.0 for float
            samples in Pa; from :func:`sensitivity_from_calibrator`).
        full_scale: clipping threshold in input units (32767 for int16);
            None: integer arrays are checked against their dtype's range,
            float arrays are not checked.
        clip_fraction: a sample with ``|x| >= clip_fraction * full_scale``
            counts as clipped, (0, 1].
        dc_threshold_pa: a block mean above this (Pa, after calibration) is
            reported as DC offset, > 0.
        highpass_hz: corner of the DC-removing first-order high-pass, Hz,
            [0, 20]; 0 disables it.
    """

    sample_rate_hz: float
    sensitivity_pa_per_unit: float = 1.0
    full_scale: float | None = None
    clip_fraction: float = 0.999
    dc_threshold_pa: float = 1.0
    highpass_hz: float = 2.0

    def __post_init__(self) -> None:
        check_sample_rate(self.sample_rate_hz, 'audio.sample_rate_hz')
        check_real('audio.sensitivity_pa_per_unit', self.sensitivity_pa_per_unit, 0.0, None,
                   lo_open=True, unit='Pa per unit')
        if self.full_scale is not None:
            check_real('audio.full_scale', self.full_scale, 0.0, None, lo_open=True, unit='input units')
        check_real('audio.clip_fraction', self.clip_fraction, 0.0, 1.0, lo_open=True)
        check_real('audio.dc_threshold_pa', self.dc_threshold_pa, 0.0, None, lo_open=True, unit='Pa')
        check_real('audio.highpass_hz', self.highpass_hz, 0.0, 20.0, unit='Hz')


class AudioConditioner:
    """Streaming checks, calibration and DC removal of one channel.

    Args:
        config: the :class:`AudioConfig`.
    """

    def __init__(self, config: AudioConfig) -> None:
        if not isinstance(config, AudioConfig):
            raise ParameterError('config', type(config).__name__, 'an AudioConfig')
        self.config = config
        self._hp: tuple[float, float, float] | None = None   # b0, b1, a1 of the high-pass
        if config.highpass_hz > 0.0:
            b, a = butter_highpass_first_order(config.highpass_hz, config.sample_rate_hz)
            self._hp = (float(b[0]), float(b[1]), float(a[1]))
            self._zi_unit = float(first_order_zi(b, a)[0])
        self.reset()

    def reset(self) -> None:
        """Forget the stream: the next block starts it afresh (at sample 0, or at
        its ``first_sample``) with a fresh filter."""
        self._next = 0
        self._started = False
        self._zi: float | None = None

    @property
    def next_sample(self) -> int:
        """Stream index expected for the next block's first sample."""
        return self._next

    def push(self, samples: ArrayLike, sample_rate_hz: float | None = None,
             first_sample: int | None = None) -> tuple[NDArray[np.float64], BlockReport]:
        """Check and calibrate one block.

        Args:
            samples: 1-D block, float in Pa (sensitivity 1) or integer/float
                in input units.
            sample_rate_hz: the block's sample rate, Hz, if the source states
                it; a different value from the configured one is a
                SAMPLE_RATE issue and the block is refused (reconfigure).
            first_sample: stream index of the block's first sample, if the
                source numbers its samples; a jump is a DROPOUT (gap length
                reported), after which the streaming state is reset. On the
                first block after construction or :meth:`reset` it sets the
                stream origin (reports then count on the source's clock).

        Returns:
            (pressure, report): pressure in Pa, float64, high-passed, one
            value per sample of the block, or an empty array when the block
            was refused (empty, wrong shape or type, wrong rate, non-finite
            samples, samples beyond :data:`MAX_PRESSURE_PA`). Clipped blocks are returned (the stream stays
            continuous) with ``report.ok`` False.
        """
        cfg = self.config
        issues: list[BlockIssue] = []
        start = self._next
        empty = np.zeros(0)

        arr, problem = _as_samples(samples)
        if problem:
            issues.append(BlockIssue(IssueKind.WRONG_SHAPE, problem))
            return empty, BlockReport(start, 0, tuple(issues))
        if sample_rate_hz is not None and not _same_rate(sample_rate_hz, cfg.sample_rate_hz):
            issues.append(BlockIssue(
                IssueKind.SAMPLE_RATE,
                f'sample_rate_hz = {sample_rate_hz!r} differs from the configured '
                f'{cfg.sample_rate_hz:g} Hz: block refused, reconfigure the conditioner'))
            return empty, BlockReport(start, 0, tuple(issues))
        if first_sample is not None:
            try:
                first = int(first_sample)
                if first < 0:
                    raise ValueError(first)
            except (TypeError, ValueError, OverflowError):
                first = start
                issues.append(BlockIssue(
                    IssueKind.DROPOUT,
                    f'first_sample = {first_sample!r}: allowed an integer >= 0; ignored'))
            if not self._started:
                start = first  # the source's sample clock sets the origin: no gap
            elif first != start:
                gap = first - start
                issues.append(BlockIssue(
                    IssueKind.DROPOUT,
                    f'first_sample = {first} but {start} expected: '
                    f'{"gap" if gap > 0 else "overlap"} of {abs(gap)} samples, stream state reset',
                    gap))
                self._zi = None
                start = first
        self._next = start
        n = arr.size
        if n == 0:
            issues.append(BlockIssue(IssueKind.EMPTY, 'block has 0 samples: allowed >= 1'))
            return empty, BlockReport(start, 0, tuple(issues))
        self._next = start + n
        self._started = True

        # Integers become float64 before abs() (abs(int16(-32768)) overflows); float input is
        # only read here, and the calibration below makes the one copy that is returned.
        x = arr if arr.dtype.kind == 'f' else arr.astype(np.float64)
        # The calibrated block's sum (for its mean below) tests the samples: a finite sum has only
        # finite terms (NaN and infinities propagate through additions), and a finite sensitivity
        # > 0 keeps a sample finite or not. Only a sum that is not finite (non-finite samples, or
        # an overflow of finite ones) needs the test of every sample; the floating-point warnings
        # are those of the calibration of finite samples only (computed again for them below).
        with np.errstate(over='ignore', invalid='ignore'):
            pressure = np.multiply(x, cfg.sensitivity_pa_per_unit, dtype=np.float64)
            total = float(np.add.reduce(pressure))
        finite_sum = math.isfinite(total)
        if arr.dtype.kind == 'f' and not finite_sum and not np.isfinite(x).all():
            n_bad = n - int(np.count_nonzero(np.isfinite(x)))
            issues.append(BlockIssue(
                IssueKind.NON_FINITE,
                f'{n_bad} of {n} samples are NaN or infinite: allowed finite values; block refused',
                n_bad))
            return empty, BlockReport(start, n, tuple(issues))

        full_scale = cfg.full_scale
        if full_scale is None and arr.dtype.kind == 'i':
            full_scale = float(np.iinfo(arr.dtype).max)
        if full_scale is not None:
            limit = cfg.clip_fraction * full_scale
            n_clip = int(np.count_nonzero(np.abs(x) >= limit))
            if n_clip:
                issues.append(BlockIssue(
                    IssueKind.CLIPPING,
                    f'{n_clip} of {n} samples at or above {limit:g} '
                    f'({cfg.clip_fraction:g} of full scale {full_scale:g}): allowed below',
                    n_clip))

        if not finite_sum:   # finite samples that overflow: the calibration again, with its warnings
            pressure = np.multiply(x, cfg.sensitivity_pa_per_unit, dtype=np.float64)
            total = float(np.add.reduce(pressure))
        # Two reductions, no temporary |p| array: about 15 us per second of 48 kHz audio (measured).
        peak = max(float(pressure.max()), -float(pressure.min()))
        if not peak <= MAX_PRESSURE_PA:
            n_bad = int(np.count_nonzero(np.abs(pressure) > MAX_PRESSURE_PA))
            issues.append(BlockIssue(
                IssueKind.OUT_OF_RANGE,
                f'{n_bad} of {n} samples beyond {MAX_PRESSURE_PA:g} Pa (peak {peak:.3g} Pa with '
                f'{cfg.sensitivity_pa_per_unit:g} Pa per unit): allowed |p| <= {MAX_PRESSURE_PA:g} Pa '
                '(214 dB re 20 uPa; no sound in air comes near it: check the sensitivity or full scale); '
                'block refused', n_bad))
            return empty, BlockReport(start, n, tuple(issues))
        mean = total / n   # np.mean's sum and division, without its wrapper
        if abs(mean) > cfg.dc_threshold_pa:
            action = (f'removed by the {cfg.highpass_hz:g} Hz high-pass' if self._hp is not None
                      else 'not removed: high-pass off (Hann-windowed spectra hold DC in bins 0 and 1 only)')
            issues.append(BlockIssue(
                IssueKind.DC_OFFSET,
                f'block mean {mean:.4g} Pa: allowed |mean| <= {cfg.dc_threshold_pa:g} Pa ({action})'))
        if self._hp is not None:
            if self._zi is None:
                self._zi = self._zi_unit * pressure[0]
            pressure, self._zi = first_order(*self._hp, pressure, self._zi)
        return pressure, BlockReport(start, n, tuple(issues))


def _same_rate(rate: object, expected: float) -> bool:
    try:
        r = float(rate)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return False
    return math.isfinite(r) and abs(r - expected) <= 1e-9 * expected


def _as_samples(samples: ArrayLike) -> tuple[NDArray, str]:
    """(array, '') for a 1-D real numeric block, else (empty, what is wrong)."""
    try:
        arr = np.asarray(samples)
    except (TypeError, ValueError) as exc:  # ragged lists and the like
        return np.zeros(0), f'samples cannot be read as an array ({exc}): allowed a 1-D real array'
    if arr.dtype.kind not in 'iuf':
        return np.zeros(0), f'samples have dtype {arr.dtype}: allowed integer or float'
    if arr.ndim != 1:
        return np.zeros(0), f'samples have shape {arr.shape}: allowed a 1-D array (one channel)'
    return arr, ''


def sensitivity_from_calibrator(samples: ArrayLike, sample_rate_hz: float, level_db: float = 94.0,
                                frequency_hz: float = 1000.0) -> float:
    """Pa per unit from a recording of an acoustic calibrator.

    The calibrator makes ``level_db`` re 20 uPa at ``frequency_hz`` (94 dB:
    1.0024 Pa rms). The tone's mean square in units is the Hann-windowed
    periodogram of the whole recording summed over +-2 % of the frequency
    around the peak (at least +-8 bins), which rejects hum and broadband
    noise; sensitivity = p_rms / unit_rms.

    Args:
        samples: 1-D recording in input units (integer or float), >= 0.1 s.
        sample_rate_hz: sample rate, Hz.
        level_db: calibrator level, dB re 20 uPa.
        frequency_hz: calibrator frequency, Hz (the peak is searched within
            +-5 %).

    Raises:
        ParameterError: not a 1-D finite recording of at least 0.1 s, or no
            dominant tone (less than half the power) near ``frequency_hz``.
    """
    fs = check_sample_rate(sample_rate_hz)
    level = check_real('level_db', level_db, 40.0, 160.0, unit='dB re 20 uPa')
    f0 = check_real('frequency_hz', frequency_hz, 20.0, fs / 2.2, unit='Hz')
    arr, problem = _as_samples(samples)
    if problem:
        raise ParameterError('samples', np.shape(samples), 'a 1-D real array', problem)
    x = arr.astype(np.float64)
    if x.size < 0.1 * fs:
        raise ParameterError('samples', f'{x.size} samples', f'at least {math.ceil(0.1 * fs)} (0.1 s)')
    if not np.isfinite(x).all():
        raise ParameterError('samples', 'non-finite values', 'finite samples')
    x = x - np.mean(x)
    n = x.size
    w = np.hanning(n + 1)[:n]  # periodic Hann
    power = np.abs(np.fft.rfft(x * w)) ** 2 * (2.0 / (n * np.sum(w * w)))
    df = fs / n
    search = slice(int(f0 * 0.95 / df), int(math.ceil(f0 * 1.05 / df)) + 1)
    k = search.start + int(np.argmax(power[search]))
    half = max(8, int(math.ceil(0.02 * f0 / df)))
    tone = float(np.sum(power[max(k - half, 1):k + half + 1]))
    total = float(np.sum(power[1:]))
    if not total > 0.0 or tone < 0.5 * total:
        raise ParameterError('samples', f'tone power {tone:.3g} of total {total:.3g} units^2',
                             f'a calibrator recording dominated by the {f0:g} Hz tone')
    p_rms = P_REF_PA * 10.0 ** (level / 20.0)
    return p_rms / math.sqrt(tone)
