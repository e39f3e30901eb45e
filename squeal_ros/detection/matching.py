"""Matching measured tones with the tones predicted by the squeal model.

A predicted tone f_p (or its k-th harmonic k f_p) explains a measured tone f
when f lies in the tolerance band

    f_p k (1 - u) / (1 + V/c)  <=  f  <=  f_p k (1 + u) / (1 - V/c)

with u the relative frequency uncertainty of the model (e.g. 3 %), V the
train speed and c the speed of sound (:data:`squeal_ros.acoustics.SPEED_OF_SOUND_M_S`):
a source moving at V and heard by a wayside microphone is received between
``f0 / (1 + V/c)`` (receding) and ``f0 / (1 - V/c)`` (approaching), the
classical Doppler formula for a moving source and a fixed receiver. An
onboard microphone moves with the wheel: no Doppler shift (V/c -> 0).

Among the tones whose band contains f the one with the smallest
``|ln(f / f_pred)|`` wins; an explicit tone of the prediction wins over a
harmonic generated here at equal distance.
"""
from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from squeal_ros.acoustics import SPEED_OF_SOUND_M_S
from squeal_ros.validation import ParameterError, check_choice, check_fields, check_real, join, spec

__all__ = [
    'MOUNTINGS', 'Match', 'MatchingConfig', 'PredictedTone', 'doppler_band_hz', 'load_predicted_tones',
    'match_frequency', 'tones_from_rows',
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
    """

    frequency_hz: float
    spl_db: float | None = None
    lw_db: float | None = None
    harmonic_of_hz: float | None = None
    label: str = ''

    def __post_init__(self) -> None:
        check_real('tone.frequency_hz', self.frequency_hz, 0.0, 100000.0, lo_open=True, unit='Hz')
        for name in ('spl_db', 'lw_db'):
            value = getattr(self, name)
            if value is not None:
                check_real(f'tone.{name}', value, -100.0, 300.0, unit='dB')
        if self.harmonic_of_hz is not None:
            check_real('tone.harmonic_of_hz', self.harmonic_of_hz, 0.0, lo_open=True, unit='Hz')


def tones_from_rows(columns: Sequence[str], rows: Sequence[Sequence[float]]) -> tuple[PredictedTone, ...]:
    """PredictedTone items from a /squeal/predicted_tones table (NaN -> None).

    The table is the predictor node's /squeal/predicted_tones layout (columns by name). Used by
    the detector node on received tables and by the offline analysis on the predictor's rows, so
    that both match against the same tones.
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
        out.append(PredictedTone(frequency_hz=f, spl_db=col(row, 'spl_db'), lw_db=col(row, 'lw_db'),
                                 harmonic_of_hz=col(row, 'harmonic_of_hz')))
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
        ))
    return tuple(out)


@dataclass(frozen=True)
class MatchingConfig:
    """Tolerance of the matching.

    Attributes:
        relative_uncertainty: relative frequency uncertainty of the model, [0, 0.5).
        mounting: ``'wayside'`` (Doppler shift of the moving source) or
            ``'onboard'`` (microphone moves with the source: none).
        max_harmonic: harmonics k = 2..max_harmonic of every predicted
            fundamental are matched too (1: none).
    """

    relative_uncertainty: float = spec(0.03, 'relative frequency uncertainty of the predicted tones', '', 0.0, 0.5,
                                       hi_open=True)
    mounting: str = spec('wayside', 'microphone mounting: wayside (Doppler tolerance applies) or onboard',
                         choices=MOUNTINGS)
    max_harmonic: int = spec(3, 'harmonics 2..max_harmonic of each predicted fundamental are matched too', '',
                             1, 20)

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
        frequency_error_hz: measured minus predicted frequency, Hz.
        relative_error: frequency_error / predicted frequency.
        level_difference_db: measured level minus the predicted spl_db, dB
            (``None`` when the prediction gives no level, e.g. for a generated harmonic).
        band_hz: the tolerance band that contained the measured tone, Hz.
    """

    tone: PredictedTone
    harmonic: int
    predicted_frequency_hz: float
    frequency_error_hz: float
    relative_error: float
    level_difference_db: float | None
    band_hz: tuple[float, float]


def match_frequency(frequency_hz: float, level_db: float | None, tones: Sequence[PredictedTone],
                    speed_m_s: float, config: MatchingConfig) -> Match | None:
    """The predicted tone (or harmonic) that explains a measured tone, or ``None``.

    Args:
        frequency_hz: measured frequency, Hz.
        level_db: measured level, dB re 20 uPa (``None``: no level comparison).
        tones: the predicted tones.
        speed_m_s: train speed, m/s (0 when unknown: only the model uncertainty).
        config: the tolerance.
    """
    if not tones:
        return None
    # Called for every open track and frame: the checks are done once here, not per tone.
    v = check_real('speed_m_s', speed_m_s, 0.0, SPEED_OF_SOUND_M_S, hi_open=True, unit='m/s')
    lo_k, hi_k = _band_factors(config.relative_uncertainty,
                               v / SPEED_OF_SOUND_M_S if config.mounting == 'wayside' else 0.0)
    best: tuple[float, int, Match] | None = None
    explicit = {round(t.frequency_hz, 6) for t in tones}
    for tone in tones:
        ks = [1] if tone.harmonic_of_hz is not None else range(1, config.max_harmonic + 1)
        for k in ks:
            fp = k * tone.frequency_hz
            lo, hi = fp * lo_k, fp * hi_k
            if not lo <= frequency_hz <= hi:
                continue
            if k > 1 and round(fp, 6) in explicit:
                continue  # the prediction lists this harmonic itself, with its level
            diff = None
            if k == 1 and tone.spl_db is not None and level_db is not None:
                diff = float(level_db) - tone.spl_db
            m = Match(tone, k, fp, frequency_hz - fp, (frequency_hz - fp) / fp, diff, (lo, hi))
            key = (abs(math.log(frequency_hz / fp)), k)
            if best is None or key < best[:2]:
                best = (key[0], key[1], m)
    return None if best is None else best[2]
