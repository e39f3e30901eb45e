"""Quasi-static curving: operating point of the leading inner wheel of a bogie.

Given the curve radius R, the speed V, the vehicle and the track, this module
returns what the squeal model needs at the contact of the wheel that squeals
most often, the leading inner wheel of a bogie (review sec. 2.1, De Beer et al.
2003 Fig. 1): its angle of attack and lateral creepage, its normal load and its
lateral contact position. No ROS imports.

Formulas (all quasi-static, steady curving, SI units):

* Angle of attack of the leading axle (rigid bogie, geometric)::

      alpha = curving_factor * a / R,     a = bogie_wheelbase / 2.

  Rigid-bogie geometry: with the bogie frame at yaw psi to the track tangent
  at the bogie centre, the axle at distance a ahead of the centre has
  alpha = a / R - psi. Three positions bound it:

  - mid-chord (psi = 0, both axles equally far out, the pole of the bogie at
    its centre): alpha = a / R, curving_factor = 1;
  - leading axle at the outer flange and trailing axle at the inner flange,
    which the review (Thompson et al. 2018, sec. 2.1) describes for sharp
    curves: psi = -c / a with c the flangeway clearance, alpha = a / R + c / a
    (curving_factor 1 + c R / a^2: 1.38 at R = 100 m for the metro preset);
  - trailing axle radial (pole at the trailing axle): alpha = 2 a / R,
    curving_factor = 2.

  A soft primary yaw suspension or a steered bogie lets the axles turn
  towards radial: curving_factor < 1. The review explains that the primary
  yaw stiffness prevents radial steering and that the leading axle has the
  largest angle, but gives no formula. The presets take the mid-chord value
  1, the lower bound of the rigid bogie and the usual rule of thumb
  alpha = atan(L / 2R) for a wheelbase L: Chiello et al. 2022 (sec. 3.1) use
  alpha = 11 mrad for a metro wheel, which a 2.3 m wheelbase gives at
  R = 105 m (11.5 mrad at 100 m). Chiello does not give the radius, so this
  is a consistency check, not a fit.

* Lateral creepage of the leading inner wheel: s0 = alpha (doc/model.md
  convention; De Beer 2003 sec. 2 uses tan(alpha), which differs by
  alpha^3/3, 4e-7 at 11 mrad).

* Lateral shift of the leading wheelset towards the outer rail, a simple
  estimate: the pure-rolling shift of a coned wheelset, y = r0 l0 / (lambda R)
  (l0 half the contact spacing, lambda the equivalent conicity; Redtenbacher's
  formula, in every rail vehicle dynamics text, e.g. Wickens, Fundamentals of
  Rail Vehicle Dynamics, 2003), capped by the flangeway clearance (the
  leading axle of a bogie runs in flange contact in sharp curves, review
  sec. 2.1). It neglects the shift from cant deficiency and creep forces.

* Longitudinal creepage of the leading inner wheel, informative: with the axle
  spinning at V / r0 (longitudinal forces of both wheels in balance),
  xi = l0 / R - lambda y / r0, the part of the travelled-distance difference
  that the rolling-radius difference does not compensate; positive when the
  wheel's circumferential speed exceeds its forward speed.

* Lateral contact offset of the inner wheel: the contact point moves across
  the tread by the wheelset shift y. Positive towards the field side (away
  from the flange), the sign of De Beer 2003 (sec. 5: with s0 > 0 the leading
  inner wheel squeals for offsets on the field side). The rail head is
  assumed to keep its contact at the crown, which holds for a new wheel on a
  crowned rail and not for worn, conformal profiles; pass
  ``contact_offset_model='none'`` to use the nominal contact point.

* Cant deficiency and uncompensated lateral acceleration in the track plane
  (EN 13803; s the contact spacing, 1.5 m for standard gauge)::

      I = s V^2 / (g R) - D,     a_q = g I / s = V^2 / R - g D / s.

* Quasi-static load transfer: the vehicle mass per axle m = 2 Q0 / g needs
  the lateral force m a_q in the track plane, applied at the centre of gravity
  height h; the moment balance about the centre of the track plane,
  (Q_outer - Q_inner) s / 2 = m a_q h, with Q_inner + Q_outer = 2 Q0, gives::

      Q_inner = Q0 (1 - 2 h a_q / (g s)),   Q_outer = Q0 (1 + 2 h a_q / (g s)),

  Q0 = axle_load / 2 (the usual quasi-static formula of vehicle dynamics).
  Terms of order (D/s)^2 (1 % at D = 0.15 m) and the roll of the car body on
  its suspension (which raises the effective h) are neglected. A wheel load that
  would fall to or below zero (overturning) is clipped at zero and flagged.
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from squeal_ros.model.presets import load_source, resolve_preset
from squeal_ros.validation import ParameterError, build_rooted, check_keys, check_real, check_real_array

#: Standard gravity, m/s^2.
G_M_S2 = 9.80665
#: Standard track gauge, m (distance between the rails' gauge faces).
STANDARD_GAUGE_M = 1.435
#: Lateral distance between the nominal contact points (rolling circles) of
#: standard-gauge track, m; the reference length of cant (EN 13803).
STANDARD_CONTACT_SPACING_M = 1.5

CONTACT_OFFSET_MODELS = ('wheelset_shift', 'none')

SOURCES = (
    'angle of attack: rigid-bogie kinematics, alpha = curving_factor * (wheelbase/2) / R '
    '(mid-chord position for curving_factor = 1; review Thompson et al. 2018 sec. 2.1 for the mechanism; '
    'Chiello et al. 2022 sec. 3.1: 11 mrad for a metro wheel)',
    'lateral creepage: s0 = alpha (doc/model.md; De Beer et al. 2003 sec. 2)',
    'wheelset shift: min(r0 l0 / (lambda R), flangeway clearance) (Redtenbacher pure-rolling formula)',
    'longitudinal creepage: xi = l0/R - lambda y / r0',
    'cant deficiency and uncompensated acceleration: EN 13803, I = s V^2/(g R) - D, a_q = g I / s',
    'load transfer: Q_inner = Q0 (1 - 2 h a_q / (g s)) (quasi-static roll moment about the track plane)',
)


@dataclass(frozen=True)
class Vehicle:
    """Bogie vehicle parameters used by the quasi-static curving model.

    Attributes:
        name: preset or vehicle name.
        bogie_wheelbase_m: distance between the axles of a bogie, m.
        axle_load_n: static vertical load per axle, N (both wheels).
        wheel_radius_m: nominal rolling radius r0, m.
        centre_of_gravity_height_m: height h of the vehicle's centre of gravity
            above the rail head, m (load transfer).
        curving_factor: ratio of the actual angle of attack of the leading axle
            to the geometric mid-chord value a / R of a rigid bogie (a the
            semi-wheelbase); it stands for the primary yaw stiffness and the
            axles' lateral positions. 1 in the mid-chord position, 1 + c R / a^2
            with the axles at opposite flanges, 2 with the trailing axle
            radial, below 1 for a soft primary yaw suspension or steered axles
            (module docstring).
        equivalent_conicity: lambda, the rolling radius difference per unit
            lateral shift divided by 2, dimensionless (wheelset shift estimate).
        flangeway_clearance_m: lateral play of a centred wheelset before flange
            contact, m (half of track gauge minus wheelset flange gauge; about
            5 mm for new standard-gauge wheels and track).
        source: where the values come from.
    """

    name: str
    bogie_wheelbase_m: float
    axle_load_n: float
    wheel_radius_m: float
    centre_of_gravity_height_m: float
    curving_factor: float
    equivalent_conicity: float
    flangeway_clearance_m: float
    source: str = ''

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ParameterError('vehicle.name', self.name, 'a non-empty string')
        check_real('vehicle.bogie_wheelbase_m', self.bogie_wheelbase_m, 0.5, 5.0, unit='m')
        check_real('vehicle.axle_load_n', self.axle_load_n, 0.0, 500e3, lo_open=True, unit='N')
        check_real('vehicle.wheel_radius_m', self.wheel_radius_m, 0.1, 1.0, unit='m')
        check_real('vehicle.centre_of_gravity_height_m', self.centre_of_gravity_height_m, 0.0, 5.0,
                   lo_open=True, unit='m')
        check_real('vehicle.curving_factor', self.curving_factor, 0.0, 3.0)
        check_real('vehicle.equivalent_conicity', self.equivalent_conicity, 0.0, 1.0, lo_open=True)
        check_real('vehicle.flangeway_clearance_m', self.flangeway_clearance_m, 0.0, 0.05, unit='m')

    @property
    def semi_wheelbase_m(self) -> float:
        """a, half the bogie wheelbase, m."""
        return self.bogie_wheelbase_m / 2.0

    @property
    def static_wheel_load_n(self) -> float:
        """Q0, static vertical load per wheel, N."""
        return self.axle_load_n / 2.0


@dataclass(frozen=True)
class Track:
    """Track geometry of the curve.

    Attributes:
        gauge_m: track gauge, m (1.435 standard gauge); informative.
        contact_spacing_m: lateral distance between the nominal contact points
            of the two wheels, 2 l0, m (1.5 for standard gauge); the reference
            length of the cant.
        cant_m: cant (superelevation) D, height of the outer rail over the
            inner one, m; negative for adverse cant (curves in turnouts).
        curve_radius_m: R, m; ``math.inf`` for tangent track.
    """

    gauge_m: float = STANDARD_GAUGE_M
    contact_spacing_m: float = STANDARD_CONTACT_SPACING_M
    cant_m: float = 0.0
    curve_radius_m: float = math.inf

    def __post_init__(self) -> None:
        check_real('track.gauge_m', self.gauge_m, 0.5, 2.0, unit='m')
        check_real('track.contact_spacing_m', self.contact_spacing_m, 0.5, 2.2, unit='m')
        check_real('track.cant_m', self.cant_m, -0.2, 0.2, unit='m')
        check_real('track.curve_radius_m', self.curve_radius_m, 0.0, lo_open=True, allow_inf=True, unit='m')


@dataclass(frozen=True)
class CurvingPoint:
    """Quasi-static operating point of the leading inner wheel.

    Scalars when both radius and speed are scalars, otherwise numpy arrays of
    their broadcast shape.

    Attributes:
        radius_m: curve radius R, m (inf for tangent track).
        speed_m_s: vehicle speed V, m/s.
        angle_of_attack_rad: alpha of the leading axle, rad (> 0: the leading
            axle points towards the outer rail).
        lateral_creepage: s0 = alpha, dimensionless (doc/model.md sign).
        longitudinal_creepage: xi of the leading inner wheel, dimensionless,
            informative (module docstring).
        wheelset_shift_m: lateral shift y of the leading wheelset towards the
            outer rail, m.
        lateral_contact_offset_m: contact offset x on the inner wheel's tread
            from its nominal point, m, positive towards the field side (De Beer
            2003 sign).
        normal_load_n: quasi-static vertical load of the leading inner wheel, N
            (clipped at 0).
        outer_normal_load_n: load of the outer wheel of the same axle, N.
        static_wheel_load_n: Q0, N.
        lateral_acceleration_m_s2: uncompensated lateral acceleration a_q in
            the track plane, m/s^2 (> 0 cant deficiency, < 0 cant excess).
        cant_deficiency_m: I, m (< 0 for cant excess).
        inner_wheel_unloaded: True where Q_inner would be <= 0 (clipped).
        sources: where each formula comes from.
    """

    radius_m: float | NDArray[np.float64]
    speed_m_s: float | NDArray[np.float64]
    angle_of_attack_rad: float | NDArray[np.float64]
    lateral_creepage: float | NDArray[np.float64]
    longitudinal_creepage: float | NDArray[np.float64]
    wheelset_shift_m: float | NDArray[np.float64]
    lateral_contact_offset_m: float | NDArray[np.float64]
    normal_load_n: float | NDArray[np.float64]
    outer_normal_load_n: float | NDArray[np.float64]
    static_wheel_load_n: float
    lateral_acceleration_m_s2: float | NDArray[np.float64]
    cant_deficiency_m: float | NDArray[np.float64]
    inner_wheel_unloaded: bool | NDArray[np.bool_]
    sources: tuple[str, ...] = SOURCES

    def as_dict(self) -> dict[str, Any]:
        """Plain mapping (lists for arrays, inf as float), e.g. for JSON output."""
        out: dict[str, Any] = {}
        for f in fields(self):
            v = getattr(self, f.name)
            out[f.name] = v.tolist() if isinstance(v, np.ndarray) else (list(v) if isinstance(v, tuple) else v)
        return out


def curving_operating_point(
    radius_m: ArrayLike | None,
    speed_m_s: ArrayLike,
    vehicle: Vehicle,
    track: Track | None = None,
    *,
    contact_offset_model: str = 'wheelset_shift',
) -> CurvingPoint:
    """Angle of attack, creepages, load and contact offset of the leading inner wheel.

    Vectorised: ``radius_m`` and ``speed_m_s`` broadcast against each other.

    Args:
        radius_m: curve radius R, m, > 0, ``inf`` for tangent track; ``None``
            takes ``track.curve_radius_m``.
        speed_m_s: vehicle speed V, m/s, >= 0.
        vehicle: the bogie vehicle.
        track: gauge, contact spacing and cant (default: standard gauge, no cant,
            tangent track).
        contact_offset_model: 'wheelset_shift' (offset = wheelset shift y) or
            'none' (nominal contact point, offset 0).

    Raises:
        ParameterError: radius <= 0 or NaN, speed < 0 or NaN or inf, unknown
            contact offset model; the message names the field.
    """
    track = Track() if track is None else track
    if contact_offset_model not in CONTACT_OFFSET_MODELS:
        raise ParameterError('contact_offset_model', contact_offset_model,
                             'one of ' + ', '.join(CONTACT_OFFSET_MODELS))
    radius = check_real_array('radius_m', track.curve_radius_m if radius_m is None else radius_m,
                              0.0, lo_open=True, allow_inf=True, unit='m')
    speed = check_real_array('speed_m_s', speed_m_s, 0.0, unit='m/s')
    radius, speed = np.broadcast_arrays(radius, speed)
    curvature = 1.0 / radius  # 0 on tangent track
    s = track.contact_spacing_m
    l0 = s / 2.0
    r0 = vehicle.wheel_radius_m
    lam = vehicle.equivalent_conicity

    alpha = vehicle.curving_factor * vehicle.semi_wheelbase_m * curvature
    shift = np.minimum(r0 * l0 * curvature / lam, vehicle.flangeway_clearance_m)
    xi = l0 * curvature - lam * shift / r0
    offset = shift if contact_offset_model == 'wheelset_shift' else np.zeros_like(shift)

    a_q = speed**2 * curvature - G_M_S2 * track.cant_m / s
    deficiency = s * a_q / G_M_S2
    q0 = vehicle.static_wheel_load_n
    transfer = 2.0 * vehicle.centre_of_gravity_height_m * a_q / (G_M_S2 * s)
    q_inner_raw = q0 * (1.0 - transfer)
    q_outer = q0 * (1.0 + transfer)
    unloaded = q_inner_raw <= 0.0

    def out(x: NDArray[Any]) -> Any:
        return x.item() if x.ndim == 0 else x

    return CurvingPoint(
        radius_m=out(radius),
        speed_m_s=out(speed),
        angle_of_attack_rad=out(alpha),
        lateral_creepage=out(alpha.copy()),
        longitudinal_creepage=out(xi),
        wheelset_shift_m=out(shift),
        lateral_contact_offset_m=out(offset),
        normal_load_n=out(np.maximum(q_inner_raw, 0.0)),
        outer_normal_load_n=out(np.maximum(q_outer, 0.0)),
        static_wheel_load_n=q0,
        lateral_acceleration_m_s2=out(a_q),
        cant_deficiency_m=out(deficiency),
        inner_wheel_unloaded=out(unloaded),
    )


def balance_speed_m_s(radius_m: float, track: Track) -> float:
    """Speed at which the cant compensates the centripetal acceleration, m/s.

    V_b = sqrt(g R D / s) (a_q = 0); 0 without cant, and refused for adverse
    cant (no balance speed exists).
    """
    r = check_real('radius_m', radius_m, 0.0, lo_open=True, unit='m')
    check_real('track.cant_m', track.cant_m, 0.0, 0.2, unit='m')
    return math.sqrt(G_M_S2 * r * track.cant_m / track.contact_spacing_m)


# ----------------------------------------------------------------------------
# YAML loading

_VEHICLE_REQUIRED = ('name', 'bogie_wheelbase_m', 'axle_load_n', 'wheel_radius_m',
                     'centre_of_gravity_height_m', 'curving_factor', 'equivalent_conicity',
                     'flangeway_clearance_m')
_VEHICLE_OPTIONAL = ('source', 'description', 'preset')
_TRACK_KEYS = ('gauge_m', 'contact_spacing_m', 'cant_m', 'curve_radius_m')


def vehicle_from_dict(data: Any, fld: str = 'vehicle') -> Vehicle:
    """Build a :class:`Vehicle` from a mapping with exactly the known keys.

    A mapping ``{preset: NAME}`` loads ``config/vehicles/NAME.yaml``; other
    keys given with it override the preset's values.
    """
    data = resolve_preset(data, 'vehicles', fld)
    check_keys(fld, data, _VEHICLE_REQUIRED, _VEHICLE_OPTIONAL)
    kwargs = {k: data[k] for k in _VEHICLE_REQUIRED}
    kwargs['source'] = str(data.get('source', ''))
    return build_rooted(Vehicle, kwargs, 'vehicle', fld)


def track_from_dict(data: Any, fld: str = 'track') -> Track:
    """Build a :class:`Track` from a mapping; every key optional (standard gauge, no cant, tangent).

    ``curve_radius_m`` accepts the string ``inf`` (YAML ``.inf`` also works).
    """
    check_keys(fld, data, (), _TRACK_KEYS)
    kwargs = dict(data)
    radius = kwargs.get('curve_radius_m')
    if isinstance(radius, str) and radius.strip().lower() in ('inf', '.inf'):
        kwargs['curve_radius_m'] = math.inf
    return build_rooted(Track, kwargs, 'track', fld)


def load_vehicle(source: str | Path | Mapping[str, Any]) -> Vehicle:
    """Load a vehicle from a YAML path, a preset name (``metro_bogie``) or a mapping."""
    return load_source(source, vehicle_from_dict)
