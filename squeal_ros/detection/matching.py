"""Matching measured tones with the tones predicted by the squeal model.

Each predicted fundamental f_p carries a relative uncertainty u (the half-width
of the band its real frequency is expected in: its mode's, or
:attr:`MatchingConfig.relative_uncertainty`), a rank and a likelihood of being
the tone heard (:func:`squeal_ros.model.prediction.rank_fundamentals`).

Source frequency. A measured tone is matched by its source frequency f_s
(:mod:`squeal_ros.detection.doppler`): onboard the measured frequency; wayside
the one the track's glide gives, ``2 f_a f_r / (f_a + f_r)``. It matches f_p
when ``|f_s / f_p - 1| <= u`` (:func:`match_source`). Only where the source
frequency is not resolved (a live track, or a wayside track too short to show
its glide) is the received frequency f matched within the Doppler window
(:func:`match_frequency`)

    f_p (1 - u) / (1 + V/c)  <=  f  <=  f_p (1 + u) / (1 - V/c),

the classical moving-source, fixed-receiver Doppler range widened by u
(V the train speed, c :data:`squeal_ros.acoustics.SPEED_OF_SOUND_M_S`).
A track's glide so far narrows the window: the received-to-source ratios of the
positions where a wheel would have glided more than the track did are taken out
(:func:`squeal_ros.detection.doppler.track_ratios`); the error is then measured
from the nearest ratio left.

Harmonics. A tone matches the k-th harmonic k f_p (k = 2..max_harmonic, or a
harmonic the prediction lists) only together with its fundamental: a
simultaneous tone at f/k (within ``harmonic_tolerance_rel``) that itself matches
f_p. An isolated tone is matched as a fundamental only.

Confidence, in [0, 1]:

    confidence = exp(-z^2 / 2) * (1 + p / p_max) / 2 * m,

z the frequency error in units of u/2 (outside the Doppler interval
``[f_p/(1+V/c), f_p/(1-V/c)]`` for the window), p / p_max the tone's likelihood
over the most likely one's (1 when the prediction carries none), and m = 1 for a
resolved source frequency, :data:`WINDOW_CONFIDENCE` for the Doppler window (the
source frequency is anywhere in it). At the band edge (z = 2) a dominant tone
scores 0.14; a match needs at least :attr:`MatchingConfig.min_confidence`. Among
the candidates the most confident wins; an explicit tone of the prediction wins
over a harmonic generated here at equal confidence.
"""
from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from squeal_ros.acoustics import SPEED_OF_SOUND_M_S
from squeal_ros.validation import ParameterError, check_choice, check_fields, check_int, check_real, join, spec
from squeal_ros.wire import mode_label

__all__ = [
    'MOUNTINGS', 'WINDOW_CONFIDENCE', 'Match', 'MatchingConfig', 'PredictedSet', 'PredictedTone', 'doppler_band_hz',
    'load_predicted_tones', 'match_frequency', 'match_source', 'tones_from_rows',
]

#: Microphone mountings.
MOUNTINGS = ('wayside', 'onboard')


@dataclass(frozen=True)
class PredictedTone:
    """A tone predicted by the model (one entry of ``squeal-predict``'s ``tones``).

    Attributes:
        frequency_hz: predicted squeal frequency, Hz.
        spl_db: predicted sound pressure level at the receiver, dB re 20 uPa
            (unweighted), ``None`` if not predicted.
        lw_db: predicted sound power level, dB re 1 pW, or ``None``.
        harmonic_of_hz: the fundamental's frequency when this tone is a
            harmonic, Hz; ``None`` for a fundamental.
        label: mode name or other label.
        rank: 1 for the fundamental most likely heard (a harmonic: its fundamental's), or None.
        likelihood: probability that this fundamental is the tone heard, [0, 1], or None.
        dominant: the tone is among those most likely heard.
        relative_uncertainty: relative half-width of the band of its real
            frequency; None: :attr:`MatchingConfig.relative_uncertainty`.
        calibration_ratio: factor a site calibration applied to its mode's
            frequency (the model's tone is at frequency_hz / calibration_ratio), or None.
    """

    frequency_hz: float
    spl_db: float | None = None
    lw_db: float | None = None
    harmonic_of_hz: float | None = None
    label: str = ''
    rank: int | None = None
    likelihood: float | None = None
    dominant: bool = False
    relative_uncertainty: float | None = None
    calibration_ratio: float | None = None

    def __post_init__(self) -> None:
        check_real('tone.frequency_hz', self.frequency_hz, 0.0, 100000.0, lo_open=True, unit='Hz')
        for name in ('spl_db', 'lw_db'):
            value = getattr(self, name)
            if value is not None:
                check_real(f'tone.{name}', value, -100.0, 300.0, unit='dB')
        if self.harmonic_of_hz is not None:
            check_real('tone.harmonic_of_hz', self.harmonic_of_hz, 0.0, lo_open=True, unit='Hz')
        if self.rank is not None:
            check_int('tone.rank', self.rank, 0, 10000)
        if self.likelihood is not None:
            check_real('tone.likelihood', self.likelihood, 0.0, 1.0)
        if self.relative_uncertainty is not None:
            check_real('tone.relative_uncertainty', self.relative_uncertainty, 0.0, 0.5, lo_open=True, hi_open=True)
        if self.calibration_ratio is not None:
            check_real('tone.calibration_ratio', self.calibration_ratio, 0.5, 2.0)


def tones_from_rows(columns: Sequence[str],
                    rows: Sequence[Sequence[float]] | NDArray[np.float64]) -> tuple[PredictedTone, ...]:
    """PredictedTone items from a /squeal/predicted_tones table (NaN -> None).

    The table is the predictor node's /squeal/predicted_tones layout (columns by name). Used by
    the detector node on received tables and by the offline analysis on the predictor's rows, so
    that both match against the same tones. A ``mode_id`` column gives each tone its mode's label
    (:func:`squeal_ros.wire.mode_label`), a ``calibration_ratio`` column its calibration factor;
    a table without them (an older predictor) gives unlabelled, uncalibrated tones.
    """
    idx = {c: i for i, c in enumerate(columns)}
    if 'frequency_hz' not in idx:
        raise ParameterError('layout.dim[1].label', ','.join(columns), 'columns including frequency_hz')

    def col(row: Sequence[float], name: str) -> float | None:
        i = idx.get(name)
        return None if i is None or not math.isfinite(row[i]) else float(row[i])

    out = []
    for row in rows:
        f = col(row, 'frequency_hz')
        if f is None or f <= 0.0:
            continue
        rank, u = col(row, 'rank'), col(row, 'relative_uncertainty')
        out.append(PredictedTone(frequency_hz=f, spl_db=col(row, 'spl_db'), lw_db=col(row, 'lw_db'),
                                 harmonic_of_hz=col(row, 'harmonic_of_hz'),
                                 rank=None if rank is None else int(rank), likelihood=col(row, 'likelihood'),
                                 dominant=bool(col(row, 'dominant')), relative_uncertainty=u or None,
                                 label=mode_label(col(row, 'mode_id') or math.nan),
                                 calibration_ratio=col(row, 'calibration_ratio')))
    return tuple(out)


def _optional_real(field: str, value: Any, lo: float, hi: float) -> float | None:
    return None if value is None else check_real(field, value, lo, hi)


def load_predicted_tones(
    source: str | Path | Mapping[str, Any] | Sequence[Mapping[str, Any]],
) -> tuple[PredictedTone, ...]:
    """Predicted tones from the JSON of ``squeal-predict`` (a path, or the parsed data).

    Accepted forms: ``{"operating_point": {...}, "tones": [...]}`` or the
    bare list of tones. Each tone needs ``frequency_hz``; ``spl_db``,
    ``lw_db``, ``harmonic_of`` (null or the fundamental's frequency_hz) and
    ``mode`` (the label) are read when present; the other fields of
    ``squeal-predict`` (loop_gain, growth_rate_per_s, ...) are not needed
    for matching and are ignored.

    Raises:
        ParameterError: unreadable file, not JSON, or a tone without a valid frequency.
    """
    data: Any = source
    if isinstance(source, (str, Path)):
        path = Path(source)
        try:
            data = json.loads(path.read_text())
        except OSError as exc:
            raise ParameterError('predicted', str(path), 'a readable JSON file', exc.strerror or str(exc)) from None
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise ParameterError('predicted', str(path), 'a JSON file written by squeal-predict', str(exc)) from None
    if isinstance(data, Mapping):
        if 'tones' not in data:
            raise ParameterError('predicted.tones', None, 'a list of tones (required key is missing)')
        tones, field = data['tones'], 'predicted.tones'
    else:
        tones, field = data, 'predicted'
    if not isinstance(tones, Sequence) or isinstance(tones, (str, bytes)):
        raise ParameterError(field, type(tones).__name__, 'a list of tone objects')
    out = []
    for i, item in enumerate(tones):
        f = join(field, i)
        if not isinstance(item, Mapping):
            raise ParameterError(f, type(item).__name__, 'an object with frequency_hz')
        if 'frequency_hz' not in item:
            raise ParameterError(join(f, 'frequency_hz'), None, 'a frequency in Hz (required key is missing)')
        out.append(PredictedTone(
            frequency_hz=check_real(join(f, 'frequency_hz'), item['frequency_hz'], 0.0, 100000.0, lo_open=True),
            spl_db=_optional_real(join(f, 'spl_db'), item.get('spl_db'), -100.0, 300.0),
            lw_db=_optional_real(join(f, 'lw_db'), item.get('lw_db'), -100.0, 300.0),
            harmonic_of_hz=_optional_real(join(f, 'harmonic_of'), item.get('harmonic_of'), 0.0, 100000.0),
            label=str(item.get('mode', item.get('label', ''))),
            rank=None if item.get('rank') is None else check_int(join(f, 'rank'), item['rank'], 0, 10000),
            likelihood=_optional_real(join(f, 'likelihood'), item.get('likelihood'), 0.0, 1.0),
            dominant=bool(item.get('dominant', False)),
            relative_uncertainty=_optional_real(join(f, 'relative_uncertainty'), item.get('relative_uncertainty'),
                                                1e-9, 0.499),
        ))
    return tuple(out)


#: Confidence factor of a match within the Doppler window (the source frequency is unresolved).
WINDOW_CONFIDENCE = 0.7


@dataclass(frozen=True)
class MatchingConfig:
    """Tolerance of the matching.

    Attributes:
        relative_uncertainty: relative frequency uncertainty of tones that carry
            none of their own, [0, 0.5) (a generic preset: 2 %).
        mounting: ``'wayside'`` (Doppler shift of the moving source) or
            ``'onboard'`` (microphone moves with the source: none).
        max_harmonic: harmonics k = 2..max_harmonic of every predicted
            fundamental are matched too (1: none), each only with its fundamental.
        min_confidence: a candidate scoring less is no match, [0, 1].
        harmonic_tolerance_rel: relative tolerance of f/k for the simultaneous fundamental.
        receiver_distance_m: closest distance of the wheels from a wayside
            microphone, m (how long a track must last to show its glide).
        audible_range_m: distance along the track within which a squealing wheel
            is heard, m (a flat track lasting 2 r / V is a stationary source).
        speed_tolerance_rel: relative uncertainty of the train speed, for the glide a
            live track must show at its place in the Doppler window.
        glide_distance_factor: the wheels may be up to this many times farther than
            ``receiver_distance_m`` (far rail, far track) when judging that glide.
    """

    relative_uncertainty: float = spec(0.02, 'relative frequency uncertainty of predicted tones that carry none of '
                                             'their own', '', 0.0, 0.5, hi_open=True)
    mounting: str = spec('wayside', 'microphone mounting: wayside (Doppler tolerance applies) or onboard',
                         choices=MOUNTINGS)
    max_harmonic: int = spec(3, 'harmonics 2..max_harmonic of each predicted fundamental are matched too, each only '
                                'with its fundamental', '', 1, 20)
    min_confidence: float = spec(0.2, 'a candidate scoring less is no match', '', 0.0, 1.0)
    harmonic_tolerance_rel: float = spec(0.01, 'relative tolerance of f/k for the simultaneous fundamental', '',
                                         0.0, 0.1)
    receiver_distance_m: float = spec(7.5, 'closest distance of the wheels from a wayside microphone', 'm', 0.0,
                                      1000.0, lo_open=True)
    audible_range_m: float = spec(30.0, 'distance along the track within which a squealing wheel is heard', 'm',
                                  0.0, 10000.0, lo_open=True)
    speed_tolerance_rel: float = spec(0.1, 'relative uncertainty of the train speed, for the glide a track must show '
                                           'in the Doppler window', '', 0.0, 0.9)
    glide_distance_factor: float = spec(2.0, 'the wheels may be this many times farther than receiver_distance_m '
                                             'when judging the glide of a track in the Doppler window', '', 1.0,
                                        100.0)

    def __post_init__(self) -> None:
        check_fields(self, 'matching')


def doppler_band_hz(frequency_hz: float, speed_m_s: float, relative_uncertainty: float,
                    mounting: str = 'wayside', speed_of_sound_m_s: float = SPEED_OF_SOUND_M_S) -> tuple[float, float]:
    """Band of received frequencies, Hz, that a predicted tone explains.

    ``(f (1 - u) / (1 + V/c), f (1 + u) / (1 - V/c))`` for a wayside
    microphone; ``(f (1 - u), f (1 + u))`` onboard.
    """
    f = check_real('frequency_hz', frequency_hz, 0.0, lo_open=True, unit='Hz')
    u = check_real('relative_uncertainty', relative_uncertainty, 0.0, 0.5, hi_open=True)
    c = check_real('speed_of_sound_m_s', speed_of_sound_m_s, 0.0, lo_open=True, unit='m/s')
    v = check_real('speed_m_s', speed_m_s, 0.0, c, hi_open=True, unit='m/s')
    lo, hi = _band_factors(u, v / c if check_choice('mounting', mounting, MOUNTINGS) == 'wayside' else 0.0)
    return f * lo, f * hi


def _band_factors(u: float, mach: float) -> tuple[float, float]:
    """(lower, upper) factors of the tolerance band for uncertainty u and Mach number V/c."""
    return (1.0 - u) / (1.0 + mach), (1.0 + u) / (1.0 - mach)


@dataclass(frozen=True)
class Match:
    """A measured tone explained by a predicted tone.

    Attributes:
        tone: the predicted tone (the fundamental for a generated harmonic).
        harmonic: 1 for the tone itself, k for its k-th harmonic generated here.
        predicted_frequency_hz: k times the tone's frequency, Hz.
        frequency_error_hz: measured (source) minus predicted frequency, Hz.
        relative_error: frequency_error / predicted frequency.
        level_difference_db: measured level minus the predicted spl_db, dB
            (``None`` when the prediction gives no level, e.g. for a generated harmonic).
        band_hz: the tolerance band that contained the measured tone, Hz.
        confidence: match confidence, [0, 1] (module docstring).
        method: 'source' (a resolved source frequency) or 'doppler_window'.
    """

    tone: PredictedTone
    harmonic: int
    predicted_frequency_hz: float
    frequency_error_hz: float
    relative_error: float
    level_difference_db: float | None
    band_hz: tuple[float, float]
    confidence: float = 1.0
    method: str = 'source'

    @property
    def rank(self) -> int | None:
        """Rank of the predicted tone (its fundamental's for a harmonic)."""
        return self.tone.rank

    @property
    def frequency_error_percent(self) -> float:
        """100 relative_error, %."""
        return 100.0 * self.relative_error


def match_frequency(frequency_hz: float, level_db: float | None, tones: Sequence[PredictedTone] | PredictedSet,
                    speed_m_s: float, config: MatchingConfig,
                    simultaneous_hz: Sequence[float] = (),
                    ratios: Sequence[tuple[float, float]] | None = None) -> Match | None:
    """Match of a received frequency within the Doppler window (unresolved source frequency).

    Wayside with a speed > 0: the window of the module docstring, confidence
    factor :data:`WINDOW_CONFIDENCE`; onboard or at speed 0 the received
    frequency is the source frequency (as :func:`match_source`).

    Args:
        frequency_hz: measured frequency, Hz.
        level_db: measured level, dB re 20 uPa (``None``: no level comparison).
        tones: the predicted tones, or a :class:`PredictedSet` of them (prepared once).
        speed_m_s: train speed, m/s (0 when unknown: only the model uncertainty).
        config: the tolerance.
        simultaneous_hz: frequencies of the other tones heard at the same time, Hz
            (a harmonic matches only with its fundamental among them).
        ratios: the received-to-source frequency ratios the track's glide allows
            (:func:`squeal_ros.detection.doppler.track_ratios`; None: the whole window).
    """
    v = check_real('speed_m_s', speed_m_s, 0.0, SPEED_OF_SOUND_M_S, hi_open=True, unit='m/s')
    mach = v / SPEED_OF_SOUND_M_S if config.mounting == 'wayside' else 0.0
    return _match(frequency_hz, level_db, tones, config, mach, simultaneous_hz, ratios if mach > 0.0 else None)


def match_source(source_frequency_hz: float, level_db: float | None, tones: Sequence[PredictedTone] | PredictedSet,
                 config: MatchingConfig, simultaneous_hz: Sequence[float] = ()) -> Match | None:
    """Match of a resolved source frequency (the glide's, or onboard) within each tone's uncertainty only.

    ``simultaneous_hz`` are source frequencies of the tones heard at the same time, Hz.
    """
    return _match(source_frequency_hz, level_db, tones, config, 0.0, simultaneous_hz)


class PredictedSet:
    """Predicted tones prepared for matching: their candidates, in the order the matching tries them.

    Each candidate is (tone, u, k, k f_p, f_1, rank factor): a listed harmonic once, a fundamental
    for k = 1..max_harmonic. Whoever matches many frequencies against one set of tones (the
    detector, from one ``set_predicted`` to the next) builds it once and passes it to
    :func:`match_frequency` and :func:`match_source`, which then score only the candidates whose
    band can hold the frequency (``near``) instead of every one of them. A plain sequence of tones
    is prepared anew at each call.

    Args:
        tones: the predicted tones.
        config: the tolerance (``relative_uncertainty``, ``max_harmonic``) the candidates are built with.
    """

    __slots__ = ('tones', 'relative_uncertainty', 'max_harmonic', 'items', 'fp', 'u', '_bands')

    def __init__(self, tones: Sequence[PredictedTone], config: MatchingConfig) -> None:
        self.tones = tuple(tones)
        tones = self.tones
        self.relative_uncertainty = config.relative_uncertainty
        self.max_harmonic = config.max_harmonic
        p_max = max((t.likelihood for t in tones if t.likelihood is not None and t.harmonic_of_hz is None),
                    default=0.0)
        funds = {round(t.frequency_hz, 6): t for t in tones if t.harmonic_of_hz is None}
        explicit = {round(t.frequency_hz, 6) for t in tones if t.harmonic_of_hz is not None}

        def rank_factor(t: PredictedTone) -> float:
            fund = t if t.harmonic_of_hz is None else funds.get(round(t.harmonic_of_hz, 6), t)
            if fund.likelihood is None or p_max <= 0.0:
                return 1.0
            return 0.5 * (1.0 + fund.likelihood / p_max)

        items: list[tuple[PredictedTone, float, int, float, float, float]] = []
        for tone in tones:
            u = tone.relative_uncertainty or config.relative_uncertainty
            if tone.harmonic_of_hz is not None:
                k = max(2, round(tone.frequency_hz / tone.harmonic_of_hz))
                cands = [(k, tone.frequency_hz, tone.harmonic_of_hz)]
            else:
                # The prediction lists some harmonics itself, with their level: not generated here.
                cands = [(k, k * tone.frequency_hz, tone.frequency_hz) for k in range(1, config.max_harmonic + 1)
                         if k == 1 or round(k * tone.frequency_hz, 6) not in explicit]
            rf = rank_factor(tone)
            items += [(tone, u, k, fp, f1, rf) for k, fp, f1 in cands]
        self.items = items
        self.fp = np.array([it[3] for it in items], float)
        self.u = np.array([it[1] for it in items], float)
        self._bands: dict[float, tuple[NDArray[np.float64], NDArray[np.float64]]] = {}

    def fits(self, config: MatchingConfig) -> bool:
        """Whether the candidates were built with the tolerance of ``config``."""
        return self.relative_uncertainty == config.relative_uncertainty and self.max_harmonic == config.max_harmonic

    def near(self, frequency_hz: float, mach: float) -> list[int]:
        """Indices, ascending, of the candidates whose band at Mach number ``mach`` may hold the frequency.

        The bands are widened by 1e-9 relative so that rounding never drops a candidate; the exact
        test is the caller's.
        """
        bands = self._bands.get(mach)
        if bands is None:
            if len(self._bands) > 16:
                self._bands.clear()
            bands = self._bands[mach] = (self.fp * (1.0 - self.u) / (1.0 + mach) * (1.0 - 1e-9),
                                         self.fp * (1.0 + self.u) / (1.0 - mach) * (1.0 + 1e-9))
        lo, hi = bands
        return np.flatnonzero((lo <= frequency_hz) & (frequency_hz <= hi)).tolist()


def _prepared(tones: Sequence[PredictedTone] | PredictedSet, config: MatchingConfig) -> PredictedSet:
    if isinstance(tones, PredictedSet):
        return tones if tones.fits(config) else PredictedSet(tones.tones, config)
    return PredictedSet(tones, config)


def _match(frequency_hz: float, level_db: float | None, tones: Sequence[PredictedTone] | PredictedSet,
           config: MatchingConfig,
           mach: float, simultaneous_hz: Sequence[float],
           ratios: Sequence[tuple[float, float]] | None = None) -> Match | None:
    if not (frequency_hz > 0.0 and math.isfinite(frequency_hz)):
        return None
    table = _prepared(tones, config)
    if not table.items:
        return None
    near = table.near(frequency_hz, mach)
    if not near:
        return None
    method = 'doppler_window' if mach > 0.0 else 'source'
    scale = WINDOW_CONFIDENCE if mach > 0.0 else 1.0
    others = [float(g) for g in simultaneous_hz if g > 0.0 and math.isfinite(g)]

    def score(f: float, fp: float, u: float, glide: Sequence[tuple[float, float]] | None = None
              ) -> tuple[float, float, float]:
        """(confidence before the rank factor, lower, upper band edge) of f against fp."""
        lo, hi = fp * (1.0 - u) / (1.0 + mach), fp * (1.0 + u) / (1.0 - mach)
        if not lo <= f <= hi:
            return 0.0, lo, hi
        a, b = fp / (1.0 + mach), fp / (1.0 - mach)
        if glide is None:
            e = (a - f) / fp if f < a else ((f - b) / fp if f > b else 0.0)
        else:
            e = _distance(f / fp, glide, a / fp, b / fp)
        z = e / (0.5 * u)
        return math.exp(-0.5 * z * z) * scale, lo, hi

    def has_fundamental(fund_hz: float, k: int, u: float) -> bool:
        tol = config.harmonic_tolerance_rel
        for g in others:
            if abs(g * k / frequency_hz - 1.0) <= tol and score(g, fund_hz, u)[0] > 0.0:
                return True
        return False

    best: tuple[float, int, Match] | None = None
    items = table.items
    for i in near:
        tone, u, k, fp, f1, rf = items[i]
        c, lo, hi = score(frequency_hz, fp, u, ratios)
        if c <= 0.0:
            continue
        if k > 1 and not has_fundamental(f1, k, u):
            continue  # a harmonic without its fundamental is no squeal harmonic
        c *= rf
        if c < config.min_confidence:
            continue
        diff = None
        if (k == 1 or tone.harmonic_of_hz is not None) and tone.spl_db is not None and level_db is not None:
            diff = float(level_db) - tone.spl_db
        harmonic = 1 if tone.harmonic_of_hz is not None else k
        m = Match(tone, harmonic, fp, frequency_hz - fp, (frequency_hz - fp) / fp, diff, (lo, hi), c, method)
        key = (-c, 0 if tone.harmonic_of_hz is not None else 1)
        if best is None or key < best[:2]:
            best = (key[0], key[1], m)
    return None if best is None else best[2]


def _distance(q: float, ratios: Sequence[tuple[float, float]], lo: float, hi: float) -> float:
    """Distance of the ratio q from the allowed ratios within the Doppler interval [lo, hi].

    The ratios always reach beyond the interval at both ends (doppler.consistent_ratios), so the
    set is never empty; if it were, the interval's edges stand in.
    """
    best = math.inf
    for a, b in ratios:
        a, b = max(a, lo), min(b, hi)
        if a > b:
            continue
        best = min(best, 0.0 if a <= q <= b else min(abs(q - a), abs(q - b)))
    if best == math.inf:
        best = min(abs(q - lo), abs(q - hi)) if not lo <= q <= hi else 0.0
    return best
