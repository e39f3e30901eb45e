"""Deterministic synthetic recordings of squealing trains, from the project's own model.

A *site file* (YAML, ``config/synth/*.yaml``) describes a wayside microphone at
a curve, or an onboard run, and a sequence of events (trains, flanging, a
level-crossing bell). :func:`synthesise` turns it into time series (audio in
Pa, train speed, curve radius, IMU yaw rate) and a ground truth, with
everything seeded so that the same file always gives the same samples.

Squeal tones come from :class:`squeal_ros.model.prediction.SquealPredictor`:
for each train the fundamental of largest growth rate (the one that wins in
the limit-cycle competition, Heckl; De Beer 2003 sec. 4) and, optionally, the
next one, each with its harmonics, at the levels the model predicts at the
receiver. Wayside recordings add the Doppler shift and 1/r spreading of the
pass-by (exact retarded time, :func:`squeal_ros.detection.synthetic.doppler_passby`),
rolling noise whose level follows 30 lg V (Thompson 2009 ch. 2) with the
pass-by envelope of a finite train, and background noise. No ROS imports.
"""
from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from squeal_ros.detection import synthetic
from squeal_ros.model import presets
from squeal_ros.model.prediction import Prediction, SquealPredictor
from squeal_ros.model.scenario import load_scenario
from squeal_ros.validation import ParameterError, check_choice, check_int, check_keys, check_real, check_sample_rate, join

EVENT_KINDS = ('train', 'flanging', 'bell')
#: Rolling noise at 7.5 m of a train at 10 m/s, dB re 20 uPa (unweighted): metro vehicles at
#: 36 km/h measure about 70-75 dB(A) at 7.5 m (Thompson 2009 ch. 2); 30 lg(V/10) above and below.
ROLLING_LEVEL_10MPS_DB = 72.0
#: Half-length of the curve section in which a passing wheel squeals, m: the wayside microphone
#: hears the squeal from 40 m before to 40 m after the closest approach.
SQUEAL_HALF_LENGTH_M = 40.0


@dataclass(frozen=True)
class TruthEvent:
    """Ground truth of one event of a synthetic recording.

    Attributes:
        kind: 'squeal_train' (a train that squeals), 'quiet_train' (no squeal, e.g.
            friction modifier applied, or stable operating point), 'flanging', 'bell'.
        index: event number in the site file.
        start_s, end_s: when the event is audible, s from the recording start.
        speed_m_s: train speed (trains), m/s.
        friction_modifier: the modifier was on the rail.
        frequencies_hz: emitted squeal fundamentals (trains) or bell partials, Hz.
        levels_db: their levels at the closest approach, dB re 20 uPa.
        harmonics_hz: emitted harmonics of the squeal, Hz.
        modes: wheel mode labels of the squeal tones.
        closest_time_s: time of closest approach of the squealing wheel (wayside), s.
    """

    kind: str
    index: int
    start_s: float
    end_s: float
    speed_m_s: float = 0.0
    friction_modifier: bool = False
    frequencies_hz: tuple[float, ...] = ()
    levels_db: tuple[float, ...] = ()
    harmonics_hz: tuple[float, ...] = ()
    modes: tuple[str, ...] = ()
    closest_time_s: float | None = None

    def to_json(self) -> dict[str, Any]:
        return {'kind': self.kind, 'index': self.index, 'start_s': self.start_s, 'end_s': self.end_s,
                'speed_m_s': self.speed_m_s, 'friction_modifier': self.friction_modifier,
                'frequencies_hz': list(self.frequencies_hz), 'levels_db': list(self.levels_db),
                'harmonics_hz': list(self.harmonics_hz), 'modes': list(self.modes),
                'closest_time_s': self.closest_time_s}


@dataclass(frozen=True)
class Recording:
    """A synthetic recording: signals at their own rates, and the ground truth.

    Attributes:
        name: site name.
        mounting: 'wayside' or 'onboard'.
        sample_rate_hz: audio sample rate, Hz.
        audio_pa: microphone pressure, Pa.
        block_s: duration of one audio message, s.
        signal_rate_hz: rate of the speed, radius and IMU samples, Hz.
        speed_m_s, radius_m, yaw_rate_rad_s: train speed (m/s), curve radius (m, inf on tangent
            track) and yaw rate of the car body (rad/s) at the signal rate.
        truth: ground-truth events.
        scenario: scenario name used for the predictions.
        seed: the seed.
    """

    name: str
    mounting: str
    sample_rate_hz: float
    audio_pa: NDArray[np.float64]
    block_s: float
    signal_rate_hz: float
    speed_m_s: NDArray[np.float64]
    radius_m: NDArray[np.float64]
    yaw_rate_rad_s: NDArray[np.float64]
    truth: tuple[TruthEvent, ...]
    scenario: str
    seed: int
    site: Mapping[str, Any] = field(default_factory=dict, repr=False)

    @property
    def duration_s(self) -> float:
        return self.audio_pa.size / self.sample_rate_hz

    def truth_json(self) -> dict[str, Any]:
        return {'site': self.name, 'mounting': self.mounting, 'scenario': self.scenario, 'seed': self.seed,
                'sample_rate_hz': self.sample_rate_hz, 'duration_s': self.duration_s,
                'events': [e.to_json() for e in self.truth]}


_SITE_REQUIRED = ('name', 'mounting', 'scenario', 'duration_s', 'events')
_SITE_OPTIONAL = ('description', 'sample_rate_hz', 'block_s', 'signal_rate_hz', 'seed', 'radius_m',
                  'microphone_distance_m', 'background_level_db', 'squeal_tones', 'profile')
_EVENT_KEYS = {
    'train': (('kind', 'time_s', 'speed_m_s'), ('friction_modifier', 'length_m', 'note')),
    'flanging': (('kind', 'time_s', 'duration_s', 'level_db'), ('note',)),
    'bell': (('kind', 'time_s', 'duration_s', 'level_db'), ('note',)),
}


def load_site(source: str | Path | Mapping[str, Any]) -> Mapping[str, Any]:
    """Read and check a site file (path or mapping); see ``config/synth/``."""
    if isinstance(source, Mapping):
        data = source
    else:
        path = Path(source)
        if not path.is_file():
            path = presets.find('synth', str(source), 'site')
        data = presets.read_yaml(path, 'site')
    check_keys('site', data, _SITE_REQUIRED, _SITE_OPTIONAL)
    check_choice('site.mounting', data['mounting'], ('wayside', 'onboard'))
    check_real('site.duration_s', data['duration_s'], 1.0, 3600.0, unit='s')
    check_sample_rate(data.get('sample_rate_hz', 24000.0), 'site.sample_rate_hz')
    if not isinstance(data['scenario'], (str, Mapping)):
        raise ParameterError('site.scenario', data['scenario'], 'a scenario preset name, a YAML file or a mapping')
    events = data['events']
    if not isinstance(events, Sequence) or isinstance(events, str):
        raise ParameterError('site.events', events, 'a list of events')
    for i, ev in enumerate(events):
        fld = join('site.events', i)
        kind = check_choice(join(fld, 'kind'), ev.get('kind') if isinstance(ev, Mapping) else None, EVENT_KINDS)
        check_keys(fld, ev, *_EVENT_KEYS[kind])
        check_real(join(fld, 'time_s'), ev['time_s'], 0.0, float(data['duration_s']), unit='s')
        if kind == 'train':
            check_real(join(fld, 'speed_m_s'), ev['speed_m_s'], 0.5, 40.0, unit='m/s')
    return data


def _train_tones(pred: Prediction, n_tones: int) -> list[tuple[Any, list[Any]]]:
    """The fundamentals that win (largest growth rate) and their harmonics."""
    fund = [t for t in pred.fundamentals if math.isfinite(t.spl_db)]
    fund.sort(key=lambda t: -(t.growth_rate_per_s if math.isfinite(t.growth_rate_per_s) else t.loop_gain))
    out = []
    for f in fund[:n_tones]:
        harmonics = [t for t in pred.tones if t.harmonic_of == f.frequency_hz and math.isfinite(t.spl_db)]
        out.append((f, harmonics))
    return out


def _rolling_envelope(t: NDArray, closest_time_s: float, speed: float, length_m: float, distance_m: float) -> NDArray:
    """Mean-square envelope of a line source of length L passing at distance d (normalised to 1 at the centre).

    Incoherent line source: p^2 ~ (atan((x + L/2)/d) - atan((x - L/2)/d)) / d, x the
    position of the train's centre relative to the microphone (Thompson 2009 ch. 2).
    """
    x = speed * (t - closest_time_s)
    half = length_m / 2.0
    e = np.arctan((x + half) / distance_m) - np.arctan((x - half) / distance_m)
    return e / (2.0 * np.arctan(half / distance_m))


def synthesise(site_source: str | Path | Mapping[str, Any]) -> Recording:
    """Synthesise the recording of a site file (deterministic for a given seed)."""
    site = load_site(site_source)
    seed = check_int('site.seed', site.get('seed', 2026), 0)
    rng = np.random.default_rng(seed)
    fs = float(site.get('sample_rate_hz', 24000.0))
    duration = float(site['duration_s'])
    n = int(round(duration * fs))
    t = np.arange(n) / fs
    scenario = load_scenario(site['scenario'])
    mounting = site['mounting']
    receiver = 'wayside' if mounting == 'wayside' else 'onboard'
    predictor = SquealPredictor(scenario, receiver=receiver, speed_resolution_m_s=0.0, radius_resolution=0.0)
    n_tones = check_int('site.squeal_tones', site.get('squeal_tones', 1), 1, 3)
    sig_rate = check_real('site.signal_rate_hz', site.get('signal_rate_hz', 20.0), 1.0, 200.0, unit='Hz')
    n_sig = int(round(duration * sig_rate))
    t_sig = np.arange(n_sig) / sig_rate
    background = check_real('site.background_level_db', site.get('background_level_db', 45.0), 0.0, 100.0)
    audio = synthetic.rolling_noise(duration, fs, background, rng, corner_hz=800.0)
    truth: list[TruthEvent] = []
    if mounting == 'wayside':
        audio, speed, radius, yaw = _wayside(site, scenario, predictor, n_tones, fs, t, t_sig, audio, rng, truth)
    else:
        audio, speed, radius, yaw = _onboard(site, predictor, n_tones, fs, t, t_sig, audio, rng, truth)
    for i, ev in enumerate(site['events']):
        if ev['kind'] in ('flanging', 'bell'):
            t0, dur, lvl = float(ev['time_s']), float(ev['duration_s']), float(ev['level_db'])
            if ev['kind'] == 'flanging':
                audio += synthetic.flanging_noise(duration, fs, lvl, rng, start_s=t0, end_s=t0 + dur)
                truth.append(TruthEvent('flanging', i, t0, t0 + dur, levels_db=(lvl,)))
            else:
                audio += synthetic.warning_bell(duration, fs, lvl, start_s=t0, end_s=t0 + dur)
                partials = (1520.0, 2470.0, 3190.0, 4060.0)
                truth.append(TruthEvent('bell', i, t0, t0 + dur, frequencies_hz=partials, levels_db=(lvl,)))
    truth.sort(key=lambda e: e.start_s)
    return Recording(name=site['name'], mounting=mounting, sample_rate_hz=fs, audio_pa=audio,
                     block_s=check_real('site.block_s', site.get('block_s', 0.1), 0.005, 2.0, unit='s'),
                     signal_rate_hz=sig_rate, speed_m_s=speed, radius_m=radius, yaw_rate_rad_s=yaw,
                     truth=tuple(truth), scenario=scenario.name, seed=seed, site=site)


def _wayside(site, scenario, predictor, n_tones, fs, t, t_sig, audio, rng, truth):
    duration = t[-1] + 1.0 / fs
    radius = check_real('site.radius_m', site.get('radius_m', 150.0), 10.0, 1e5, unit='m')
    d = check_real('site.microphone_distance_m', site.get('microphone_distance_m', 7.5), 1.0, 100.0, unit='m')
    speed_sig = np.zeros(t_sig.size)
    for i, ev in enumerate(site['events']):
        if ev['kind'] != 'train':
            continue
        t0, v = float(ev['time_s']), float(ev['speed_m_s'])
        length = float(ev.get('length_m', 36.0))
        fm = bool(ev.get('friction_modifier', False))
        # The wayside site sees the train's speed while it is within +-(L/2 + 3 d).
        span = (length / 2.0 + 3.0 * d) / v
        speed_sig[(t_sig >= t0 - span) & (t_sig <= t0 + span)] = v
        level = ROLLING_LEVEL_10MPS_DB + 30.0 * math.log10(v / 10.0)
        noise = synthetic.rolling_noise(duration, fs, level, rng)
        audio += noise * np.sqrt(_rolling_envelope(t, t0, v, length, d))
        pred = predictor.predict_for(v, radius, fm)
        # The leading inner wheel of the first bogie squeals: it passes the microphone
        # a quarter of a car length before the train's centre.
        t_wheel = t0 - 0.4 * length / v
        chosen = _train_tones(pred, n_tones)
        # The wheel squeals while it runs through the curve: within +-SQUEAL_HALF_LENGTH_M of the
        # microphone (raised-cosine on and off over 0.3 s, in received time).
        half = SQUEAL_HALF_LENGTH_M / v
        on = (t >= t_wheel - half - 0.15) & (t <= t_wheel + half + 0.15)
        gate = np.clip((half + 0.15 - np.abs(t - t_wheel)) / 0.3, 0.0, 1.0)
        gate = 0.5 - 0.5 * np.cos(np.pi * gate)
        freqs, levels, harm, modes = [], [], [], []
        for f, harmonics in chosen:
            rel = [h.spl_db - f.spl_db for h in sorted(harmonics, key=lambda h: h.order)]
            audio[on] += gate[on] * synthetic.doppler_passby(duration, fs, f.frequency_hz, f.spl_db, v, d, t_wheel,
                                                             harmonic_levels_db=rel)[on]
            freqs.append(f.frequency_hz)
            levels.append(f.spl_db)
            modes.append(f.mode)
            harm += [h.frequency_hz for h in harmonics if h.frequency_hz < fs / 2]
        if chosen:
            truth.append(TruthEvent('squeal_train', i, t_wheel - half, t_wheel + half, v, fm, tuple(freqs),
                                    tuple(levels), tuple(harm), tuple(modes), t_wheel))
        else:
            truth.append(TruthEvent('quiet_train', i, t0 - span, t0 + span, v, fm))
    radius_sig = np.full(t_sig.size, radius)
    return audio, speed_sig, radius_sig, speed_sig / radius


def _profile(site) -> tuple[NDArray, NDArray, NDArray]:
    """(times, speeds, curvatures) breakpoints of an onboard run, linear between them."""
    prof = site.get('profile')
    if not isinstance(prof, Sequence) or len(prof) < 2:
        raise ParameterError('site.profile', prof, 'a list of at least two {time_s, speed_m_s, radius_m} points')
    ts, vs, ks = [], [], []
    for i, p in enumerate(prof):
        fld = join('site.profile', i)
        check_keys(fld, p, ('time_s', 'speed_m_s', 'radius_m'), ())
        ts.append(check_real(join(fld, 'time_s'), p['time_s'], 0.0, unit='s'))
        vs.append(check_real(join(fld, 'speed_m_s'), p['speed_m_s'], 0.0, 40.0, unit='m/s'))
        r = check_real(join(fld, 'radius_m'), p['radius_m'], 10.0, lo_open=True, allow_inf=True, unit='m')
        ks.append(0.0 if math.isinf(r) else 1.0 / r)
    if any(b <= a for a, b in zip(ts, ts[1:])):
        raise ParameterError('site.profile', ts, 'strictly increasing time_s')
    return np.array(ts), np.array(vs), np.array(ks)


def _onboard(site, predictor, n_tones, fs, t, t_sig, audio, rng, truth):
    duration = t[-1] + 1.0 / fs
    ts, vs, ks = _profile(site)
    speed_sig = np.interp(t_sig, ts, vs)
    curv_sig = np.interp(t_sig, ts, ks)  # clothoid transitions: curvature linear in distance ~ time
    with np.errstate(divide='ignore'):
        radius_sig = np.where(curv_sig > 0, 1.0 / np.maximum(curv_sig, 1e-12), np.inf)
    yaw = speed_sig * curv_sig
    v_audio = np.interp(t, ts, vs)
    level = ROLLING_LEVEL_10MPS_DB + 20.0 + 30.0 * np.log10(np.maximum(v_audio, 0.5) / 10.0)  # 0.3 m from the wheel
    noise = synthetic.rolling_noise(duration, fs, 0.0, rng)  # 0 dB re 20 uPa: scaled to the level below
    audio += noise * 10.0 ** (level / 20.0)
    # Squeal tone by tone: the prediction on a 0.5 s grid; the onboard microphone moves with
    # the wheel (no Doppler). Phase is integrated so that tones are continuous.
    grid = np.arange(0.0, duration, 0.5)
    preds = [predictor.predict_for(float(np.interp(g, ts, vs)), float(1.0 / np.interp(g, ts, ks))
                                   if np.interp(g, ts, ks) > 0 else math.inf) for g in grid]
    active = np.array([bool(p.fundamentals) for p in preds])
    squeal_sets = [_train_tones(p, n_tones) for p in preds]
    ref = next((s for s in squeal_sets if s), [])
    for k, (f_ref, harm_ref) in enumerate(ref):
        mode = f_ref.mode
        freq_g = np.array([next((f.frequency_hz for f, _ in s if f.mode == mode), np.nan) for s in squeal_sets])
        lvl_g = np.array([next((f.spl_db for f, _ in s if f.mode == mode), -np.inf) for s in squeal_sets])
        on = np.isfinite(freq_g)
        if not on.any():
            continue
        f_fill = np.where(on, freq_g, np.nanmean(freq_g))
        amp_g = np.where(on, 10.0 ** (np.where(on, lvl_g, 0.0) / 20.0) * synthetic.amplitude_from_level(0.0), 0.0)
        f_t = np.interp(t, grid, f_fill)
        a_t = np.interp(t, grid, amp_g)
        phase = 2.0 * np.pi * np.cumsum(f_t) / fs
        audio += a_t * np.sin(phase)
        for h in harm_ref:
            if h.order * f_ref.frequency_hz < fs / 2:
                rel = 10.0 ** ((h.spl_db - f_ref.spl_db) / 20.0)
                audio += rel * a_t * np.sin(h.order * phase)
        starts = np.flatnonzero(np.diff(np.concatenate([[0], on.astype(int), [0]])) == 1)
        ends = np.flatnonzero(np.diff(np.concatenate([[0], on.astype(int), [0]])) == -1)
        for s, e in zip(starts, ends):
            truth.append(TruthEvent('squeal_train', k, float(grid[s]), float(min(grid[e - 1] + 0.5, duration)),
                                    float(np.mean(np.interp(grid[s:e], ts, vs))), False,
                                    (float(np.nanmean(freq_g[s:e])),), (float(np.max(lvl_g[s:e])),),
                                    tuple(h.frequency_hz for h in harm_ref if h.frequency_hz < fs / 2), (mode,)))
    if not active.any():
        truth.append(TruthEvent('quiet_train', 0, 0.0, duration, float(np.mean(vs))))
    return audio, speed_sig, radius_sig, yaw
