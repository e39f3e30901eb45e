"""Squeal prediction: from a scenario and an operating point to tones and levels.

The chain of the frequency-domain limit-cycle model (Chiello et al. 2022):

1. curving (:mod:`.curving`): speed and curve radius give the angle of attack,
   the normal load and the lateral contact offset of the leading inner wheel;
2. stability (:mod:`.stability`): the unstable Nyquist crossings;
3. limit cycles (:mod:`.limit_cycle`): the amplitude of each cycle from the
   power balance, its forces, modal velocities and harmonics (2..5 f);
4. radiation (:mod:`.radiation`): sound power of each tone from the modal
   velocities (L_W in dB re 1 pW) and the level at the receiver (dB re 20 uPa,
   unweighted and A-weighted).

Everything here is plain data and pure functions; :class:`SquealPredictor`
adds a small cache for nodes that are asked the same question repeatedly.
"""
from __future__ import annotations

import math
from collections import OrderedDict
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from squeal_ros.acoustics import AIR_DENSITY_KG_M3, SPEED_OF_SOUND_M_S, W_REF_W
from squeal_ros.model import curving, limit_cycle
from squeal_ros.model.radiation import Receiver, WheelRadiator, load_receiver, radiation_efficiency
from squeal_ros.model.rail import load_rail
from squeal_ros.model.scenario import Scenario, friction_for
from squeal_ros.model.stability import OperatingPoint, StabilityResult, find_crossings
from squeal_ros.model.wheel import DEFAULT_FREQUENCY_UNCERTAINTY
from squeal_ros.validation import ParameterError, check_radius, check_real, check_speed
from squeal_ros.wire import PREDICTED_COLUMNS, mode_id

#: Friction-modifier law used when a scenario does not give its own (a positive
#: characteristic at 0.2, within the 0.1-0.35 of top-of-rail products).
DEFAULT_FRICTION_MODIFIER = {'law': 'friction_modifier', 'level': 0.2, 'creep_stiffness_n': 'hertz'}
#: Added wheel loss factor of the damping what-if (tuned absorbers or a resilient
#: wheel: loss factors of order 1e-3 to 1e-2, Thompson 2009 ch. 6).
DEFAULT_ADDED_LOSS_FACTOR = 0.005
#: Change of lateral contact offset of the offset what-if, m.
DEFAULT_OFFSET_CHANGE_M = 0.005

#: ln(A / a0): natural log of the ratio of a limit cycle's sliding-velocity amplitude to the
#: perturbation it grows from. The mode-competition study (bench/bench_mode_competition.py)
#: starts from a0 = 1e-3 alpha V and the cycles reach A ~ alpha V: ln 1e3.
GROWTH_LOG_RATIO = math.log(1e3)
#: A fundamental at least this fraction as likely as the most likely one is flagged dominant too
#: (a wheel squeals at one or two of its unstable modes at a time, Thompson et al. 2016 sec. 4).
DOMINANT_FRACTION = 0.5

_RAD_FAMILY = {'axial': 'axial', 'radial': 'radial', 'circumferential': 'circumferential', 'rigid': 'axial'}


@dataclass(frozen=True)
class Tone:
    """A predicted squeal tone (a fundamental or one of its harmonics).

    Attributes:
        frequency_hz: frequency, Hz.
        mode: wheel mode label ('(4,0)'); a harmonic carries its fundamental's label and order.
        order: 1 for a fundamental, k for the harmonic at k times its frequency.
        loop_gain: Re H at the Nyquist crossing (NaN for harmonics).
        growth_rate_per_s: linear growth rate, 1/s (NaN for harmonics or where not estimated).
        slip_velocity_m_s: amplitude of the lateral sliding velocity at this frequency, m/s (A for
            a fundamental); NaN where no limit cycle exists.
        contact_force_n: amplitude of the tangential contact force at this frequency, N.
        lw_db: sound power level of the wheel at this frequency, dB re 1 pW.
        spl_db: sound pressure level at the receiver, dB re 20 uPa, unweighted.
        spl_dba: the same, A-weighted (IEC 61672), dB(A) re 20 uPa.
        harmonic_of: frequency of the fundamental (Hz) for a harmonic, None for a fundamental.
        limit_cycle: 'stable cycle', or why there is none.
        rank: 1 for the fundamental most likely heard, 2 for the next, ... (see
            :func:`rank_fundamentals`); a harmonic carries its fundamental's rank.
        likelihood: probability, in [0, 1], that this fundamental is the tone the
            wheel settles on (likelihoods of one prediction's fundamentals sum to 1;
            0 without a stable cycle); a harmonic carries its fundamental's.
        dominant: the tone is among those most likely heard (rank 1, and any other
            fundamental at least half as likely); harmonics follow their fundamental.
        relative_uncertainty: relative half-width of the band in which the real
            frequency is expected: the mode's ``frequency_uncertainty`` where the
            modal data give one, else the default of the wheel model (2 %).
    """

    frequency_hz: float
    mode: str
    order: int = 1
    loop_gain: float = math.nan
    growth_rate_per_s: float = math.nan
    slip_velocity_m_s: float = math.nan
    contact_force_n: float = math.nan
    lw_db: float = math.nan
    spl_db: float = math.nan
    spl_dba: float = math.nan
    harmonic_of: float | None = None
    limit_cycle: str = ''
    rank: int = 0
    likelihood: float = math.nan
    dominant: bool = False
    relative_uncertainty: float = math.nan

    @property
    def harmonic_of_hz(self) -> float:
        """harmonic_of as a float, NaN for a fundamental (message column)."""
        return math.nan if self.harmonic_of is None else self.harmonic_of

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for key in ('frequency_hz', 'mode', 'order', 'loop_gain', 'growth_rate_per_s', 'slip_velocity_m_s',
                    'contact_force_n', 'lw_db', 'spl_db', 'spl_dba', 'harmonic_of', 'limit_cycle', 'rank',
                    'likelihood', 'dominant', 'relative_uncertainty'):
            value = getattr(self, key)
            if isinstance(value, float) and not math.isfinite(value):
                value = None
            out[key] = value
        return out


@dataclass(frozen=True)
class Prediction:
    """Tones predicted at one operating point, with what produced them.

    ``operating_point`` is None when there is no sliding to predict from
    (tangent track, standstill, unloaded wheel); ``note`` then says why.
    """

    scenario: str
    operating_point: OperatingPoint | None
    tones: tuple[Tone, ...]
    receiver: Receiver | None = None
    stability: StabilityResult | None = field(default=None, repr=False)
    cycles: tuple = field(default=(), repr=False)
    curving: Any = field(default=None, repr=False)
    friction_modifier_on: bool = False
    note: str = ''

    @property
    def fundamentals(self) -> tuple[Tone, ...]:
        return tuple(t for t in self.tones if t.harmonic_of is None)

    def rows(self, columns: Sequence[str] = PREDICTED_COLUMNS,
             calibration_ratios: Mapping[str, float] | None = None) -> NDArray[np.float64]:
        """Tones as a (n_tones, n_columns) float array, NaN where a value does not apply.

        Args:
            columns: the table's columns (attributes of :class:`Tone`, and ``mode_id``, the
                tone's mode as :func:`squeal_ros.wire.mode_id`, and ``calibration_ratio``).
            calibration_ratios: factor a site calibration applied to each mode's frequency, by
                mode label (the ``calibration_ratio`` column; 1.0 for a mode not listed).
        """
        ratios = calibration_ratios or {}
        out = np.full((len(self.tones), len(columns)), np.nan)
        for i, t in enumerate(self.tones):
            for j, c in enumerate(columns):
                if c == 'mode_id':
                    out[i, j] = mode_id(t.mode)
                    continue
                v = float(ratios.get(t.mode, 1.0)) if c == 'calibration_ratio' else getattr(t, c)
                out[i, j] = np.nan if v is None else float(v)
        return out

    def total_spl_dba(self) -> float:
        """Energetic sum of the A-weighted tone levels at the receiver, dB(A) re 20 uPa (-inf if none)."""
        levels = np.array([t.spl_dba for t in self.tones if math.isfinite(t.spl_dba)])
        if levels.size == 0:
            return -math.inf
        return float(10.0 * np.log10(np.sum(10.0 ** (levels / 10.0))))

    def to_json(self) -> dict[str, Any]:
        op = self.operating_point
        out: dict[str, Any] = {'scenario': self.scenario}
        if op is None:
            out['operating_point'] = None
        else:
            out['operating_point'] = {
                'speed_m_s': op.speed_m_s,
                'creepage': op.creepage,
                'normal_load_n': op.normal_load_n,
                'lateral_offset_m': op.lateral_offset_m,
            }
            if self.stability is not None:
                out['operating_point']['friction_mu'] = self.stability.friction.mu
                out['operating_point']['friction_slope_dmu_ds'] = self.stability.friction.mu_s
        if self.curving is not None:
            out['operating_point'] = dict(out['operating_point'] or {}, curve_radius_m=_finite_or_none(
                self.curving.radius_m), cant_deficiency_m=self.curving.cant_deficiency_m)
        out['friction_modifier_on'] = self.friction_modifier_on
        if self.receiver is not None:
            out['receiver'] = {'name': self.receiver.name, 'distance_m': self.receiver.distance_m,
                               'ground': self.receiver.ground}
        out['level_reference'] = {'lw_db': 'dB re 1 pW', 'spl_db': 'dB re 20 uPa',
                                  'spl_dba': 'dB(A) re 20 uPa (IEC 61672 A-weighting)'}
        if self.note:
            out['note'] = self.note
        out['tones'] = [t.to_json() for t in self.tones]
        return out


def _finite_or_none(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def radiator_of(scenario: Scenario) -> WheelRadiator:
    """The wheel's radiating geometry (its ``radiation`` block, or a disk of its radius)."""
    g = scenario.wheel.geometry
    if g is not None:
        return WheelRadiator.from_geometry(g)
    # A steel wheel's web and tyre: about 60 % of a full steel disk 25 mm thick.
    a = scenario.wheel.diameter_m / 2.0
    return WheelRadiator.disk(a, 0.6 * 7850.0 * math.pi * a * a * 0.025)


def _sound(scenario: Scenario, radiator: WheelRadiator, frequency_hz: NDArray,
           modal_velocities: NDArray[np.complex128]) -> NDArray[np.float64]:
    """Sound power, W, of the wheel's modal responses, modes summed in power (no cross terms).

    Args:
        frequency_hz: frequencies of the responses, shape (T,).
        modal_velocities: complex modal velocity amplitudes, shape (T, K).
    """
    f = np.asarray(frequency_hz, float)
    q = np.asarray(modal_velocities)
    v2 = np.abs(q) ** 2 / (2.0 * radiator.mass_kg)   # <v^2> = |q_dot|^2 / (2 M)
    power = np.zeros(f.shape)
    modes = scenario.wheel.modes
    for family in set(_RAD_FAMILY[m.family] for m in modes):
        idx = [k for k, m in enumerate(modes) if _RAD_FAMILY[m.family] == family]
        n = np.array([modes[k].nodal_diameters for k in idx], float)
        sigma = radiation_efficiency(f[:, None], n[None, :], radiator.radius_m, family, SPEED_OF_SOUND_M_S,
                                     radiator.tyre_width_m)
        power += AIR_DENSITY_KG_M3 * SPEED_OF_SOUND_M_S * radiator.area_m2(family) * np.sum(sigma * v2[:, idx], axis=1)
    return power


def predict(
    scenario: Scenario,
    op: OperatingPoint | None = None,
    receiver: Receiver | str | None = None,
    friction=None,
    harmonics: bool = True,
) -> Prediction:
    """Predict the squeal tones of ``scenario`` at ``op`` (default: the scenario's own point).

    Args:
        scenario: the validated scenario.
        op: operating point; None uses the scenario's.
        receiver: microphone position (preset name or Receiver); default the
            scenario's receiver, else the 7.5 m wayside position.
        friction: friction law to use instead of the scenario's (e.g. a friction modifier).
        harmonics: also report the harmonics 2..5 of every cycle.

    Returns:
        A :class:`Prediction` whose tones (fundamentals with their harmonics)
        are sorted by frequency.
    """
    op = op or scenario.operating_point
    rec = _receiver(scenario, receiver)
    law = friction if friction is not None else scenario.friction
    system = scenario.system(op)
    result = find_crossings(system, law, op, scenario.analysis.f_min_hz, scenario.analysis.f_max_hz)
    unstable = result.unstable
    cycles = limit_cycle.solve_all(system, law, op, result) if unstable else ()
    radiator = radiator_of(scenario)
    # Every response (fundamentals and harmonics) radiated in one vectorised pass.
    entries: list[tuple[Any, Any, Any]] = []  # (crossing, cycle, harmonic or None)
    for c, cyc in zip(unstable, cycles):
        if cyc.exists:
            entries.append((c, cyc, None))
            if harmonics:
                entries += [(c, cyc, h) for h in cyc.harmonics if h.frequency_hz <= 2 * scenario.analysis.f_max_hz]
    if entries:
        freq = np.array([(h or cyc).frequency_hz for c, cyc, h in entries])
        q = np.stack([(h or cyc).modal_velocities for c, cyc, h in entries])
        power = _sound(scenario, radiator, freq, q)
        with np.errstate(divide='ignore'):
            lw = 10.0 * np.log10(power / W_REF_W)
        spl = rec.spl_db(lw)
        spla = rec.spl_dba(lw, freq)
    tones: list[Tone] = []
    for c, cyc in zip(unstable, cycles):
        if not cyc.exists:
            tones.append(Tone(c.frequency_hz, c.mode, 1, c.loop_gain, c.growth_rate_per_s, limit_cycle=cyc.reason))
    for i, (c, cyc, h) in enumerate(entries):
        if h is None:
            tones.append(Tone(cyc.frequency_hz, c.mode, 1, c.loop_gain, c.growth_rate_per_s, cyc.slip_velocity_m_s,
                              abs(cyc.tangential_force_n), float(lw[i]), float(spl[i]), float(spla[i]), None,
                              'stable cycle'))
        else:
            tones.append(Tone(h.frequency_hz, c.mode, h.order, slip_velocity_m_s=abs(h.slip_velocity_m_s),
                              contact_force_n=abs(h.force_t_n), lw_db=float(lw[i]), spl_db=float(spl[i]),
                              spl_dba=float(spla[i]), harmonic_of=cyc.frequency_hz,
                              limit_cycle='harmonic of a stable cycle'))
    tones = rank_fundamentals(tones, _uncertainties(scenario, unstable))
    tones.sort(key=lambda t: (t.frequency_hz, t.order))
    return Prediction(scenario=scenario.name, operating_point=op, tones=tuple(tones), receiver=rec,
                      stability=result, cycles=tuple(cycles), friction_modifier_on=friction is not None)


def _uncertainties(scenario: Scenario, crossings) -> dict[float, float]:
    """Relative frequency uncertainty of each crossing's tone, by crossing frequency."""
    out = {}
    modes = scenario.wheel.modes
    for c in crossings:
        u = modes[c.mode_index].frequency_uncertainty if 0 <= c.mode_index < len(modes) else None
        out[c.frequency_hz] = DEFAULT_FREQUENCY_UNCERTAINTY if u is None else u
    return out


def rank_fundamentals(tones: Sequence[Tone], uncertainty: dict[float, float] | None = None) -> list[Tone]:
    """The tones with rank, likelihood, dominant flag and relative uncertainty set.

    Mode competition (bench/bench_mode_competition.py, README "Which tone is heard"):
    started from a small perturbation, the multi-mode time-domain solution settles on the
    unstable tone whose amplitude grows fastest; the loop gain Re H and the radiated level
    do not tell the winner. A tone of growth rate sigma_i reaches its cycle amplitude A
    after ln(A / a0) / sigma_i; when the fastest one gets there, tone i lags it by
    D_i = (1 - sigma_i / sigma_max) ln(A / a0) in log amplitude, and a perturbation whose
    projections on the modes differ by about a factor e lets i win with a weight e^-D_i:

        likelihood_i = e^-D_i / sum_j e^-D_j,   ln(A / a0) = :data:`GROWTH_LOG_RATIO`.

    Where a growth rate is not estimated (strongly coupled modes), the loop-gain margin
    ln Re H stands for sigma for every tone of the prediction: in the study the larger Re H
    won where sigma was unknown (the review's two-mode wheel). Tones without a stable cycle
    get likelihood 0 and rank after the others. Ties in likelihood go to the louder tone
    (spl_dba). Harmonics carry their fundamental's rank, likelihood, flag and uncertainty.

    Args:
        tones: the prediction's tones (fundamentals and harmonics).
        uncertainty: relative frequency uncertainty per fundamental frequency (Hz -> -);
            missing entries take :data:`squeal_ros.model.wheel.DEFAULT_FREQUENCY_UNCERTAINTY`.
    """
    uncertainty = uncertainty or {}
    funds = [t for t in tones if t.harmonic_of is None]
    cycle = [t for t in funds if t.limit_cycle == 'stable cycle']
    weights = {id(t): 0.0 for t in funds}
    if cycle:
        sigma = np.array([t.growth_rate_per_s for t in cycle])
        if not np.all(np.isfinite(sigma) & (sigma > 0.0)):
            sigma = np.log(np.maximum([t.loop_gain for t in cycle], 1.0 + 1e-12))
        lag = (1.0 - sigma / np.max(sigma)) * GROWTH_LOG_RATIO
        w = np.exp(-lag)
        w /= w.sum()
        weights.update({id(t): float(x) for t, x in zip(cycle, w)})
    order = sorted(funds, key=lambda t: (-weights[id(t)], -(t.spl_dba if math.isfinite(t.spl_dba) else -1e9)))
    top = weights[id(order[0])] if order else 0.0
    info = {}
    for r, t in enumerate(order, start=1):
        p = weights[id(t)]
        info[t.frequency_hz] = (r, p, bool(p > 0.0 and (r == 1 or p >= DOMINANT_FRACTION * top)),
                                uncertainty.get(t.frequency_hz, DEFAULT_FREQUENCY_UNCERTAINTY))
    out = []
    for t in tones:
        key = t.frequency_hz if t.harmonic_of is None else t.harmonic_of
        r, p, d, u = info.get(key, (0, math.nan, False, uncertainty.get(key, DEFAULT_FREQUENCY_UNCERTAINTY)))
        out.append(replace(t, rank=r, likelihood=p, dominant=d, relative_uncertainty=u))
    return out


def _receiver(scenario: Scenario, receiver: Receiver | str | None) -> Receiver:
    if isinstance(receiver, Receiver):
        return receiver
    if receiver is not None:
        return load_receiver(receiver)
    if scenario.receiver is not None:
        return scenario.receiver
    return load_receiver('wayside')


def friction_modifier_law(scenario: Scenario, normal_load_n: float):
    """The scenario's friction-modifier law (``mitigation.friction_modifier``) at a load."""
    spec = scenario.mitigation.get('friction_modifier', DEFAULT_FRICTION_MODIFIER)
    return friction_for(spec, scenario.contact, normal_load_n, 'mitigation.friction_modifier')


# ----------------------------------------------------------------------------
# Operating points from train speed and curve radius

def operating_point_for(scenario: Scenario, speed_m_s: float, radius_m: float):
    """(OperatingPoint or None, CurvingPoint, note) for a speed and a curve radius.

    Uses the scenario's vehicle and track (defaults: ``metro_bogie`` on plain
    track). None with a note when nothing can squeal: standstill, tangent
    track (no lateral creepage), an unloaded inner wheel.
    """
    v = check_speed(speed_m_s)
    r = check_real('radius_m', radius_m, 0.0, lo_open=True, allow_inf=True, unit='m')
    vehicle = scenario.vehicle or curving.load_vehicle('metro_bogie')
    track = scenario.track or curving.Track()
    cp = curving.curving_operating_point(r, v, vehicle, track)
    if cp.lateral_creepage <= 0.0:
        return None, cp, 'tangent track: no lateral creepage, no squeal'
    if v <= 0.0:
        return None, cp, 'train at standstill: no sliding, no squeal'
    if cp.inner_wheel_unloaded:
        return None, cp, 'inner wheel unloaded (overturning speed): no contact'
    if cp.lateral_creepage > 0.5:
        raise ParameterError('radius_m', radius_m, 'a radius giving a creepage <= 0.5', 'curve too sharp')
    op = OperatingPoint(v, float(cp.lateral_creepage), float(cp.normal_load_n), float(
        np.clip(cp.lateral_contact_offset_m, -0.1, 0.1)))
    return op, cp, ''


class SquealPredictor:
    """Predictions for the speed and curve radius a train reports, cached.

    Args:
        scenario: the wheel, track, contact and friction description.
        receiver: microphone position (preset name or Receiver); default the scenario's.
        cache_size: number of (speed, radius, friction-modifier) results kept.
        speed_resolution_m_s, radius_resolution: inputs are rounded to these
            (absolute m/s, relative for the radius) before the cache look-up,
            so that sensor noise does not defeat the cache.
    """

    def __init__(self, scenario: Scenario, receiver: Receiver | str | None = None, cache_size: int = 64,
                 speed_resolution_m_s: float = 0.05, radius_resolution: float = 0.002) -> None:
        self.scenario = scenario
        self.receiver = _receiver(scenario, receiver)
        self._cache: OrderedDict = OrderedDict()
        self._size = cache_size
        self._dv = speed_resolution_m_s
        self._dr = radius_resolution
        self.evaluations = 0

    def _key(self, speed: float, radius: float, fm: bool) -> tuple:
        v = round(speed / self._dv) * self._dv if self._dv > 0 else speed
        if math.isinf(radius):
            r = math.inf
        else:
            r = math.exp(round(math.log(radius) / self._dr) * self._dr) if self._dr > 0 else radius
        return (round(v, 9), r, bool(fm))

    def predict_for(self, speed_m_s: float, radius_m: float, friction_modifier_on: bool = False) -> Prediction:
        """Tones for a train at ``speed_m_s`` (m/s) in a curve of ``radius_m`` (m, inf: tangent).

        Raises ParameterError for NaN, negative or absurd speed (> MAX_SPEED_M_S, 150 m/s) and radius <= 0.
        """
        check_speed(speed_m_s)
        check_radius(radius_m)
        key = self._key(float(speed_m_s), float(radius_m), friction_modifier_on)
        hit = self._cache.get(key)
        if hit is not None:
            self._cache.move_to_end(key)
            return hit
        pred = self.compute(key[0], key[1], key[2])
        self._cache[key] = pred
        if len(self._cache) > self._size:
            self._cache.popitem(last=False)
        return pred

    def compute(self, speed_m_s: float, radius_m: float, friction_modifier_on: bool = False) -> Prediction:
        """The prediction at exactly this point, uncached (the caller caches: see the runtime's PredictorCore)."""
        check_speed(speed_m_s)
        check_radius(radius_m)
        speed, radius, fm = float(speed_m_s), float(radius_m), bool(friction_modifier_on)
        self.evaluations += 1
        op, cp, note = operating_point_for(self.scenario, speed, radius)
        if op is None:
            return Prediction(self.scenario.name, None, (), self.receiver, curving=cp, friction_modifier_on=fm,
                              note=note)
        law = friction_modifier_law(self.scenario, op.normal_load_n) if fm else None
        pred = predict(self.scenario, op, self.receiver, friction=law)
        return replace(pred, curving=cp, friction_modifier_on=fm)


# ----------------------------------------------------------------------------
# Mitigation what-if

@dataclass(frozen=True)
class WhatIf:
    """A mitigation variant and the change it makes to every baseline tone.

    ``changes_db`` maps each baseline fundamental (by mode label) to the
    change of its A-weighted level at the receiver, dB; -inf where the
    variant removes the tone. ``total_change_db``: change of the energetic
    sum of all tones (harmonics included).
    """

    name: str
    description: str
    prediction: Prediction
    changes_db: dict[str, float]
    total_change_db: float


def what_if(scenario: Scenario, op: OperatingPoint | None = None,
            receiver: Receiver | str | None = None) -> tuple[Prediction, tuple[WhatIf, ...]]:
    """Baseline and mitigation variants (control-measures paper, its Table of measures).

    Variants: top-of-rail friction modifier (the scenario's ``mitigation.friction_modifier``
    law), added wheel damping (``mitigation.added_loss_factor``, default 0.005), a
    softer, highly damped rail support (``mitigation.track``, default the
    ``embedded`` preset) and a changed lateral contact offset
    (``mitigation.offset_change_m``, default +5 mm).
    """
    op = op or scenario.operating_point
    base = predict(scenario, op, receiver)
    mit = scenario.mitigation
    eta = mit.get('added_loss_factor', DEFAULT_ADDED_LOSS_FACTOR)
    dx = mit.get('offset_change_m', DEFAULT_OFFSET_CHANGE_M)
    track = mit.get('track', 'embedded')
    variants = [
        ('friction_modifier', 'top-of-rail friction modifier (positive friction characteristic)',
         lambda: predict(scenario, op, receiver, friction=friction_modifier_law(scenario, op.normal_load_n))),
        ('wheel_damping', f'added wheel loss factor {eta:g} (dampers, resilient wheel)',
         lambda: predict(replace(scenario, wheel=scenario.wheel.with_added_damping(eta)), op, receiver)),
        ('embedded_track', f'softer, highly damped rail support ({track})',
         lambda: predict(replace(scenario, rail=load_rail({'preset': track} if isinstance(track, str) else track)),
                         op, receiver)),
        ('contact_offset', f'lateral contact offset changed by {dx * 1e3:+.1f} mm',
         lambda: predict(scenario, replace(op, lateral_offset_m=float(np.clip(op.lateral_offset_m + dx, -0.1, 0.1))),
                         receiver)),
    ]
    out = []
    base_levels = {t.mode: t.spl_dba for t in base.fundamentals if math.isfinite(t.spl_dba)}
    base_total = base.total_spl_dba()
    for name, desc, run in variants:
        pred = run()
        new = {t.mode: t.spl_dba for t in pred.fundamentals if math.isfinite(t.spl_dba)}
        changes = {m: (new[m] - lvl) if m in new else -math.inf for m, lvl in base_levels.items()}
        total = pred.total_spl_dba()
        change_total = (total - base_total) if math.isfinite(base_total) and math.isfinite(total) else (
            -math.inf if math.isfinite(base_total) else 0.0)
        out.append(WhatIf(name, desc, pred, changes, change_total))
    return base, tuple(out)
