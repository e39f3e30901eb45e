"""Site calibration: the real frequencies of a wheel type's squeal modes, learned from many trains.

A generic wheel preset misses a real wheel's mode frequencies by a few per cent,
but one wheel type at one site rings at stable frequencies. The learner takes
the source frequency of each squeal event (the glide's, or onboard the tone's:
:mod:`squeal_ros.detection.doppler`) with the predicted fundamentals of its
operating point, and keeps it as a candidate of every predicted fundamental
within :data:`MAX_OFFSET` (5 %: wider than the 2 % matching window, so that a
wheel ringing 2.5 % off the preset is learnt at all; never more, so that the
model keeps the last word). Two modes of the preset can lie within 5 % of one
real tone (metro_monobloc's (4,1) at 4051 Hz and (6,0) at 4141 Hz, with the real
(6,0) 2.5 % low at 4038 Hz), so the candidates of a mode are clustered by their
ratio r = f_source / f_predicted:

- each candidate's support is the number of candidates within
  :data:`CLUSTER_WIDTH` of its ratio; the clusters with at least half the best
  support compete, and the one nearest the site's common ratio (the median of
  every mode's best cluster: wheels of one type differ from a preset mostly by
  a common factor) wins;
- over its members, a robust centre, the median, and spread, 1.4826 x the
  median absolute deviation (the standard deviation for normal scatter); the
  consistent members lie within max(3 spread, CLUSTER_WIDTH) of the median (the set
  grown to 3 of its own spreads, the larger of the MAD's and the sample deviation,
  until it stays, so that a scatter wider than the cluster is not truncated by it). The
  estimate is their median, and the spread their sample standard deviation
  (relative): the MAD of five values underestimates the scatter too often.

A mode is calibrated (``applied``) with at least :data:`MIN_MATCHES` consistent
associations, a spread of at most :data:`MAX_SPREAD` and a median within
:data:`MAX_OFFSET` of 1. Applied to a scenario (:func:`apply_calibration`), the
mode's natural frequency is multiplied by the median ratio (the predicted line
moves onto the measured one: a tone's frequency scales with its mode's) and its
``frequency_uncertainty``, which replaces the preset's 2 %, becomes (:attr:`ModeCalibration.uncertainty`)

    u = max(t_{(1+P)/2}(n - 1) s sqrt(1 + 1/n) / a,  u_res(f)):

``t s sqrt(1 + 1/n)`` is the half-width of the prediction interval of the next
wheel's frequency at coverage P = :data:`COVERAGE` (90 %): t the Student quantile
with n - 1 degrees of freedom, s the relative spread of the n consistent ratios
(their sample standard deviation: the members are picked robustly, by 1.4826 MAD,
and for a normal scatter the interval is exact with the sample deviation). The
matching accepts a tone within a u (:data:`ACCEPTANCE`, 0.68) of the line for the
least likely rank at its default ``min_confidence`` 0.2 (``0.5 exp(-z^2/2) >= 0.2``,
z the error in units of u/2), within 0.90 u for the most likely one: dividing by a
makes the interval where every calibrated tone is matched the P prediction interval
(for the most likely tones the 97 % one). The spread already holds the error of the
n source frequencies it was learnt from; the floor u_res(f) is the error of one
estimate, so that n lucky matches cannot narrow the window below what the next
estimate resolves: ``sqrt((RESOLUTION_HZ / f)^2 + RESOLUTION_REL^2)``
(:data:`RESOLUTION_HZ`, :data:`RESOLUTION_REL`).

The file is YAML, written atomically (a temporary file in the same directory,
then ``os.replace``: a reader sees the old file or the new one, never half of one)::

    site_calibration: 1
    scenario: metro_wheel
    trains: 60
    last_update: '2026-12-16T18:00:00Z'
    modes:
      - {mode: '(4,0)', model_frequency_hz: 2009.8, measured_frequency_hz: 1959.6, ratio: 0.975,
         spread: 0.0021, matches: 12, trains: 12, applied: true, note: ''}

Units: Hz, ratios and spreads relative (-). No rclpy.
"""
from __future__ import annotations

import math
import os
import tempfile
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, replace
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from squeal_ros.validation import ParameterError, check_int, check_keys, check_real, join

__all__ = [
    'ACCEPTANCE', 'CLUSTER_WIDTH', 'COVERAGE', 'MAX_OFFSET', 'MAX_SPREAD', 'MIN_MATCHES', 'RESOLUTION_HZ', 'RESOLUTION_REL',
    'CalibrationLearner', 'ModeCalibration', 'SiteCalibration', 'apply_calibration', 'load_calibration',
    'resolution_floor', 'save_calibration',
]

#: A learnt frequency is never more than this far from the model (relative).
MAX_OFFSET = 0.05
#: Consistent associations a mode needs before it is calibrated.
MIN_MATCHES = 5
#: Largest relative spread of a calibrated mode (a wider scatter is no single wheel-type frequency).
MAX_SPREAD = 0.01
#: Share of the next wheels' tones a calibrated mode's window matches (normal wheel-to-wheel
#: scatter): the coverage of its prediction interval.
COVERAGE = 0.90
#: Half-width, in units of u, within which the matching accepts a tone of the least likely rank
#: (rank factor 1/2) at the default min_confidence 0.2: ``sqrt(2 ln(0.5 / 0.2)) / 2``.
ACCEPTANCE = math.sqrt(2.0 * math.log(0.5 / 0.2)) / 2.0
#: Floor of a calibrated window, absolute part, Hz: the 95 % error of one source frequency from
#: the shortest track that shows its glide (2 d / V, centred on its pass time) with a per-frame
#: jitter of 1 Hz, 1.5-2.0 Hz over 470-6330 Hz (bench_matching.py prints it). The detector's own
#: jitter on a pass-by 3-13 dB above rolling noise is 0.05-0.4 Hz: 1 Hz leaves room for real tones.
RESOLUTION_HZ = 2.0
#: Floor, relative part: the glide fit's bias from the sound's travel time (M^2 / 6: 0.01 % at
#: 8.33 m/s, 0.035 % at 15 m/s) and the shift of a tone against its mode when a calibration moves
#: the mode (the crossing does not follow it exactly: up to 0.08 % on metro_wheel), with a margin.
RESOLUTION_REL = 0.001
#: Half-width of a ratio cluster (relative): about the floor of the lowest in-band modes
#: (0.44 % at 470 Hz) and twice the spread a single wheel type shows.
CLUSTER_WIDTH = 0.004
#: Associations kept per mode, in the learner and in the file (the latest): a node that learns for
#: months stays bounded in memory and in the O(n^2) clustering, and resumes from its file as it was.
MAX_OBSERVATIONS = 500
_FORMAT = 1
_MAD_TO_SIGMA = 1.4826


@dataclass(frozen=True)
class ModeCalibration:
    """The learnt frequency of one mode and its evidence.

    Attributes:
        mode: mode label, e.g. '(4,0)'.
        model_frequency_hz: median predicted frequency the associations were made against, Hz.
        measured_frequency_hz: model_frequency_hz x ratio, Hz.
        ratio: median of f_source / f_predicted over the consistent associations.
        spread: relative spread of those ratios (sample standard deviation over the median).
        matches: number of consistent associations.
        trains: number of distinct trains among them.
        applied: the calibration moves the mode (enough, consistent, within 5 %).
        note: why not, when not applied.
    """

    mode: str
    model_frequency_hz: float
    measured_frequency_hz: float
    ratio: float
    spread: float
    matches: int
    trains: int
    applied: bool
    note: str = ''

    @property
    def uncertainty(self) -> float:
        """Relative frequency uncertainty of the calibrated mode (module docstring): the half-width
        of the :data:`COVERAGE` prediction interval ``t s sqrt(1 + 1/n)`` of the next wheel's ratio
        over :data:`ACCEPTANCE`, at least the resolution of one source frequency at this mode's
        measured frequency."""
        # Student's t quantile by scipy.special.stdtrit, what scipy.stats.t.ppf computes it with
        # (scipy.stats itself costs 0.4 s at start-up; scipy.special is loaded by the model anyway).
        from scipy.special import stdtrit

        n = max(self.matches, 2)
        interval = float(stdtrit(n - 1, 0.5 * (1.0 + COVERAGE))) * self.spread * math.sqrt(1.0 + 1.0 / n)
        return max(interval / ACCEPTANCE, resolution_floor(self.measured_frequency_hz))


def resolution_floor(frequency_hz: float) -> float:
    """Relative error of one source-frequency estimate at ``frequency_hz`` (Hz), 95 %:
    ``sqrt((RESOLUTION_HZ / f)^2 + RESOLUTION_REL^2)``; the floor of a calibrated window."""
    return math.hypot(RESOLUTION_HZ / frequency_hz, RESOLUTION_REL)


@dataclass(frozen=True)
class SiteCalibration:
    """Calibration of one site: per-mode frequencies and the number of trains behind them.

    ``observations`` are the associations behind it, (mode, ratio, model frequency Hz, train),
    the latest :data:`MAX_OBSERVATIONS` per mode, so that learning resumes from the file
    (:meth:`CalibrationLearner.from_calibration`: after a restart, or over a set of bags).
    """

    scenario: str
    trains: int
    last_update: str
    modes: tuple[ModeCalibration, ...] = ()
    observations: tuple[tuple[str, float, float, str], ...] = ()

    def mode(self, label: str) -> ModeCalibration | None:
        return next((m for m in self.modes if m.mode == label), None)

    def to_dict(self) -> dict[str, Any]:
        return {'site_calibration': _FORMAT, 'scenario': self.scenario, 'trains': self.trains,
                'last_update': self.last_update,
                'modes': [{'mode': m.mode, 'model_frequency_hz': round(m.model_frequency_hz, 3),
                           'measured_frequency_hz': round(m.measured_frequency_hz, 3), 'ratio': round(m.ratio, 6),
                           'spread': round(m.spread, 6), 'matches': m.matches, 'trains': m.trains,
                           'applied': m.applied, 'note': m.note} for m in self.modes],
                'observations': [[o[0], round(o[1], 7), round(o[2], 3), o[3]] for o in self.observations]}


class CalibrationLearner:
    """Collects source frequencies of squeal events and estimates each mode's real frequency.

    Args:
        scenario: name stored with the calibration.
        min_matches, max_offset, max_spread: see the module constants.
    """

    def __init__(self, scenario: str = '', min_matches: int = MIN_MATCHES, max_offset: float = MAX_OFFSET,
                 max_spread: float = MAX_SPREAD) -> None:
        self.scenario = str(scenario)
        self.min_matches = check_int('calibration.min_matches', min_matches, 1, 10000)
        self.max_offset = check_real('calibration.max_offset', max_offset, 0.0, 0.2, lo_open=True)
        self.max_spread = check_real('calibration.max_spread', max_spread, 0.0, 0.2, lo_open=True)
        self.reset()

    @classmethod
    def from_calibration(cls, calibration: SiteCalibration, **kwargs: Any) -> CalibrationLearner:
        """A learner that resumes from a calibration's observations and train count."""
        out = cls(calibration.scenario, **kwargs)
        for mode, ratio, f_model, train in calibration.observations:
            out._obs.setdefault(mode, []).append((float(ratio), float(f_model), str(train)))
            out._trains.add(str(train))
        # Trains that brought no association count too.
        out._trains |= {f'(earlier train {i})' for i in range(max(0, calibration.trains - len(out._trains)))}
        out._last = calibration.last_update
        return out

    def reset(self) -> None:
        """Forget everything learnt."""
        self._obs: dict[str, list[tuple[float, float, Any]]] = {}
        self._trains: set = set()
        self._last = ''

    def observe(self, source_frequency_hz: float, tones: Iterable[Any], train: Any = None) -> str | None:
        """Associate one event's source frequency with the nearest predicted fundamental.

        Args:
            source_frequency_hz: the event's source frequency, Hz.
            tones: the predicted tones of its operating point (objects with ``frequency_hz``,
                ``harmonic_of_hz`` or ``harmonic_of``, and ``label`` or ``mode``); harmonics are skipped.
            train: an identifier of the train (counted once).

        Returns:
            The label of the nearest fundamental within max_offset (the source frequency is a
            candidate of every one within it), or None.
        """
        f = check_real('calibration.source_frequency_hz', source_frequency_hz, 0.0, 1e5, lo_open=True, unit='Hz')
        cands = []
        for t in tones:
            if _harmonic_of(t) is not None:
                continue
            label = _label(t)
            fp = float(t.frequency_hz)
            if label and abs(math.log(f / fp)) <= math.log1p(self.max_offset):
                cands.append((abs(math.log(f / fp)), label, fp))
        if train is not None:
            self._trains.add(train)
        self._last = _now()
        if not cands:
            return None
        for _, label, fp in cands:
            obs = self._obs.setdefault(label, [])
            obs.append((f / fp, fp, train))
            del obs[:-MAX_OBSERVATIONS]
        return min(cands)[1]

    def observe_events(self, events: Iterable[Any], tones: Sequence[Any], train: Any = None) -> int:
        """Observe every squeal event with a resolved source frequency (glide or onboard); their count."""
        n = 0
        for e in events:
            get = e.get if isinstance(e, Mapping) else lambda k, _e=e: getattr(_e, k, None)
            if get('kind') != 'squeal' or get('source_method') not in ('glide', 'onboard'):
                continue
            f = get('source_frequency_hz')
            if f is not None and self.observe(f, tones, train) is not None:
                n += 1
        if train is not None:
            self._trains.add(train)
        return n

    def calibration(self) -> SiteCalibration:
        """The calibration learnt so far."""
        ratios = {label: np.array([o[0] for o in obs]) for label, obs in self._obs.items()}
        support = {label: np.sum(np.abs(r[:, None] - r[None, :]) <= CLUSTER_WIDTH, axis=1)
                   for label, r in ratios.items()}
        best = [float(r[int(np.argmax(support[label]))]) for label, r in ratios.items()]
        common = float(np.median(best)) if best else 1.0
        modes = []
        for label, obs in sorted(self._obs.items()):
            r, sup = ratios[label], support[label]
            fp = np.array([o[1] for o in obs])
            strong = sup >= 0.5 * sup.max()
            centre = float(r[strong][int(np.argmin(np.abs(r[strong] - common)))])
            near = np.abs(r - centre) <= CLUSTER_WIDTH
            med = float(np.median(r[near]))
            spread = _MAD_TO_SIGMA * float(np.median(np.abs(r[near] - med)))
            keep = np.abs(r - med) <= max(3.0 * spread, CLUSTER_WIDTH)
            for _ in range(10):
                # The cluster's width truncates a scatter wider than it: grow the consistent set to 3
                # spreads of itself until it stays (a normal scatter keeps 99.7 %); the spread is the
                # larger of the MAD's and the sample deviation, as the MAD of ten values is often half
                # the scatter and 3 of it then cuts real wheels.
                med = float(np.median(r[keep]))
                spread = max(_MAD_TO_SIGMA * float(np.median(np.abs(r[keep] - med))),
                             float(np.std(r[keep], ddof=1)) if np.sum(keep) >= 3 else 0.0)
                grown = np.abs(r - med) <= max(3.0 * spread, CLUSTER_WIDTH)
                if np.array_equal(grown, keep):
                    break
                keep = grown
            med = float(np.median(r[keep]))
            n = int(np.sum(keep))
            spread = float(np.std(r[keep], ddof=1)) / med if n >= 2 else 0.0
            trains = len({o[2] for o, k in zip(obs, keep) if k and o[2] is not None})
            note = ''
            if n < self.min_matches:
                note = f'{n} consistent matches, {self.min_matches} needed'
            elif spread > self.max_spread:
                note = f'spread {spread:.2%} above {self.max_spread:.2%}'
            elif abs(med - 1.0) > self.max_offset:
                note = f'{med - 1.0:+.2%} from the model, beyond {self.max_offset:.0%}'
            f_model = float(np.median(fp[keep]))
            modes.append(ModeCalibration(label, f_model, f_model * med, med, spread, n, trains, note == '', note))
        kept = tuple((label, o[0], o[1], '' if o[2] is None else str(o[2]))
                     for label, items in sorted(self._obs.items()) for o in items[-MAX_OBSERVATIONS:])
        return SiteCalibration(self.scenario, len(self._trains), self._last or _now(), tuple(modes), kept)

    def observe_analysis(self, result: Any, predictor: Any, train: Any = None, speed_m_s: float | None = None,
                         radius_m: float | None = None) -> int:
        """Observe the squeal events of an offline analysis (``squeal-analyze``); their count.

        Args:
            result: a :class:`squeal_ros.runtime.analysis.AnalysisResult`.
            predictor: a :class:`squeal_ros.model.prediction.SquealPredictor` of the analysis'
                scenario: each event is associated with the fundamentals predicted for the speed
                and radius in force at its middle (the model's, so that an analysis run with a
                calibrated scenario does not learn against its own correction).
            train: identifier of the recording's train (default: the result's source).
            speed_m_s, radius_m: the fixed speed (m/s) and radius (m) of a recording without
                those topics (a WAV file analysed with --speed and --radius).
        """
        train = result.source if train is None else train
        n = 0
        for e in result.events:
            if e.kind != 'squeal' or e.source_method not in ('glide', 'onboard') or e.source_frequency_hz is None:
                continue
            t = 0.5 * (e.start_s + e.end_s)
            speed, radius = _at(result.speed, t, speed_m_s), _at(result.radius, t, radius_m)
            if speed is None or radius is None:
                continue
            pred = predictor.predict_for(speed, radius)
            if self.observe(e.source_frequency_hz, pred.fundamentals, train) is not None:
                n += 1
        self._trains.add(train)
        return n


def _at(series: Sequence[tuple[float, float]], t: float, default: float | None = None) -> float | None:
    """The last value of a (time, value) series at or before t (the first if none is before)."""
    if not series:
        return default
    value = series[0][1]
    for ts, v in series:
        if ts > t:
            break
        value = v
    return float(value)


def _harmonic_of(t: Any) -> float | None:
    """The fundamental's frequency of a harmonic, None for a fundamental (None or NaN)."""
    if isinstance(t, Mapping):
        h = t.get('harmonic_of', t.get('harmonic_of_hz'))
    else:
        h = getattr(t, 'harmonic_of_hz', None)
        h = getattr(t, 'harmonic_of', None) if h is None else h
    return None if h is None or not math.isfinite(h) else float(h)


def _label(t: Any) -> str:
    if isinstance(t, Mapping):
        return str(t.get('mode') or t.get('label') or '')
    return str(getattr(t, 'label', '') or getattr(t, 'mode', '') or '')


def _now() -> str:
    return datetime.now(UTC).strftime('%Y-%m-%dT%H:%M:%SZ')


def save_calibration(calibration: SiteCalibration, path: str | Path) -> Path:
    """Write the calibration as YAML atomically (temporary file, then os.replace); the path."""
    path = Path(path)
    text = yaml.safe_dump(calibration.to_dict(), sort_keys=False)
    fd, tmp = tempfile.mkstemp(prefix=f'.{path.name}.', suffix='.tmp', dir=path.parent)
    try:
        with os.fdopen(fd, 'w', encoding='utf-8') as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


_MODE_KEYS = ('mode', 'model_frequency_hz', 'measured_frequency_hz', 'ratio', 'spread', 'matches')


def load_calibration(path: str | Path) -> SiteCalibration:
    """Read a calibration file (ParameterError naming the field on bad content)."""
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text(encoding='utf-8'))
    except OSError as exc:
        raise ParameterError('calibration', str(path), 'a readable YAML file', exc.strerror or str(exc)) from None
    except yaml.YAMLError as exc:
        raise ParameterError('calibration', str(path), 'a YAML file written by the site calibration',
                             str(exc).splitlines()[0]) from None
    check_keys('calibration', data, ('site_calibration', 'modes'), ('scenario', 'trains', 'last_update',
                                                                     'observations'))
    check_int('calibration.site_calibration', data['site_calibration'], _FORMAT, _FORMAT)
    modes_data = data['modes'] or []
    if not isinstance(modes_data, list):
        raise ParameterError('calibration.modes', type(modes_data).__name__, 'a list of modes')
    modes = []
    for i, m in enumerate(modes_data):
        f = join('calibration.modes', i)
        check_keys(f, m, _MODE_KEYS, ('trains', 'applied', 'note'))
        ratio = check_real(join(f, 'ratio'), m['ratio'], 1.0 - MAX_OFFSET - 1e-9, 1.0 + MAX_OFFSET + 1e-9)
        if not isinstance(m['mode'], str):
            raise ParameterError(join(f, 'mode'), m['mode'], 'a mode label such as "(4,0)"')
        applied = m.get('applied', False)
        if not isinstance(applied, bool):   # bool('no') is True: a hand edit would apply the mode
            raise ParameterError(join(f, 'applied'), applied, 'true or false')
        modes.append(ModeCalibration(
            m['mode'], check_real(join(f, 'model_frequency_hz'), m['model_frequency_hz'], 0.0, 1e5, lo_open=True),
            check_real(join(f, 'measured_frequency_hz'), m['measured_frequency_hz'], 0.0, 1e5, lo_open=True),
            ratio, check_real(join(f, 'spread'), m['spread'], 0.0, 0.2),
            check_int(join(f, 'matches'), m['matches'], 0, 10**9), check_int(join(f, 'trains'), m.get('trains', 0),
                                                                             0, 10**9),
            applied, str(m.get('note', '') or '')))
    obs = []
    observations = data.get('observations') or []
    if not isinstance(observations, list):
        raise ParameterError('calibration.observations', observations, 'a list of [mode, ratio, model frequency Hz, train]')
    for i, o in enumerate(observations):
        f = join('calibration.observations', i)
        if not isinstance(o, list) or len(o) != 4:
            raise ParameterError(f, o, '[mode, ratio, model frequency Hz, train]')
        obs.append((str(o[0]), check_real(join(f, 1), o[1], 1.0 - MAX_OFFSET - 1e-9, 1.0 + MAX_OFFSET + 1e-9),
                    check_real(join(f, 2), o[2], 0.0, 1e5, lo_open=True), str(o[3])))
    return SiteCalibration(str(data.get('scenario', '') or ''), check_int('calibration.trains', data.get('trains', 0),
                                                                        0, 10**9),
                           str(data.get('last_update', '') or ''), tuple(modes), tuple(obs))


def apply_calibration(scenario, calibration: SiteCalibration):
    """The scenario with every applied mode's frequency and uncertainty from the calibration.

    A mode label that the wheel does not have is ignored (another wheel type's calibration).
    """
    by_label = {m.mode: m for m in calibration.modes if m.applied}
    if not by_label:
        return scenario
    modes = []
    for mode in scenario.wheel.modes:
        cal = by_label.get(mode.label)
        if cal is None:
            modes.append(mode)
        else:
            modes.append(replace(mode, frequency_hz=mode.frequency_hz * cal.ratio,
                                 frequency_uncertainty=cal.uncertainty))
    return replace(scenario, wheel=replace(scenario.wheel, modes=tuple(modes), _arrays={}))
