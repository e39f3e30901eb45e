"""Scenario files: one wheel on one track in one contact condition.

A scenario (YAML, ``config/scenarios/*.yaml``) names everything the squeal
model needs::

    name: metro_curve
    description: free text
    wheel: {preset: metro_monobloc}        # or a full wheel mapping
    rail: {preset: rodel_metro}            # or a full rail mapping
    contact:
      contact_angle_rad: 0.0               # 0 on the tread
      wheel_rolling_radius_m: 0.43
      wheel_transverse_radius_m: .inf      # conical tread
      rail_transverse_radius_m: 0.3        # rail head crown radius
      normal_stiffness: hertz              # hertz | rigid | value in N/m
      tangential_stiffness: mindlin        # mindlin | rigid | value in N/m
      youngs_modulus_pa: 2.1e11
      poisson_ratio: 0.28
    friction: {law: she, mu_static: 0.3, creep_stiffness_n: hertz, ...}
    operating_point:
      speed_m_s: 8.33
      creepage: 0.011                      # = angle of attack, rad
      normal_load_n: 51000
      lateral_offset_m: 0.0
    analysis: {f_min_hz: 20, f_max_hz: 10000}

Every field is checked when the file is loaded: a bad value raises
:class:`~squeal_ros.validation.ParameterError` naming the field
(``operating_point.speed_m_s``), the value and the allowed range; unknown
keys are refused so that a typo never falls back silently to a default.
``creep_stiffness_n: hertz`` in a Shen-Hedrick-Elkins-type law takes
G a b C22 from the Hertz ellipse at the operating load (Kalker's C22).
"""
from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from squeal_ros.model import contact, presets
from squeal_ros.model import friction as friction_laws
from squeal_ros.model.mobility import ContactSystem
from squeal_ros.model.rail import Rail, load_rail
from squeal_ros.model.stability import OperatingPoint
from squeal_ros.model.wheel import ModalWheel, wheel_from_dict
from squeal_ros.validation import MAX_SPEED_M_S, ParameterError, check_choice, check_keys, check_real, join

_TOP_REQUIRED = ('name', 'wheel', 'rail', 'contact', 'friction', 'operating_point')
_TOP_OPTIONAL = ('description', 'analysis', 'vehicle', 'track', 'receiver', 'mitigation')
_MITIGATION_KEYS = ('friction_modifier', 'added_loss_factor', 'track', 'offset_change_m')
_CONTACT_KEYS = ('contact_angle_rad', 'wheel_rolling_radius_m', 'wheel_transverse_radius_m',
                 'rail_transverse_radius_m', 'normal_stiffness', 'tangential_stiffness',
                 'youngs_modulus_pa', 'poisson_ratio')
_OP_KEYS = ('speed_m_s', 'creepage', 'normal_load_n')
_HERTZ_CREEP_LAWS = ('she', 'review', 'friction_modifier')


@dataclass(frozen=True)
class ContactGeometry:
    """Contact geometry and springs.

    Attributes:
        contact_angle_rad: inclination of the contact plane, rad.
        wheel_rolling_radius_m: wheel rolling radius, m.
        wheel_transverse_radius_m: transverse profile radius of the tread
            (inf: conical), m.
        rail_transverse_radius_m: rail head transverse radius, m.
        normal_stiffness: 'hertz', 'rigid' or a stiffness in N/m.
        tangential_stiffness: 'mindlin', 'rigid' or a stiffness in N/m.
        material: elastic constants of wheel and rail steel.
    """

    contact_angle_rad: float = 0.0
    wheel_rolling_radius_m: float = 0.43
    wheel_transverse_radius_m: float = math.inf
    rail_transverse_radius_m: float = 0.3
    normal_stiffness: str | float = 'hertz'
    tangential_stiffness: str | float = 'mindlin'
    material: contact.ElasticMaterial = contact.STEEL

    def hertz(self, normal_load_n: float) -> contact.HertzContact:
        """Hertz ellipse at ``normal_load_n``, N."""
        return contact.hertz_contact(normal_load_n, self.wheel_rolling_radius_m, self.rail_transverse_radius_m,
                                     self.wheel_transverse_radius_m, material=self.material)

    def stiffnesses(self, normal_load_n: float) -> tuple[float, float]:
        """(k_H, k_M) in N/m at ``normal_load_n`` (inf for a rigid spring)."""
        hz = None
        if self.normal_stiffness == 'hertz' or self.tangential_stiffness == 'mindlin':
            hz = self.hertz(normal_load_n)
        kn: Any = self.normal_stiffness
        if kn == 'hertz':
            kn = hz.normal_stiffness_n_m if hz else 0.0
        elif kn == 'rigid':
            kn = math.inf
        kt: Any = self.tangential_stiffness
        if kt == 'rigid':
            kt = math.inf
        elif kt == 'mindlin':
            assert hz is not None
            kt = contact.tangential_contact_stiffness(hz, self.material, 'lateral')
        return float(kn), float(kt)


@dataclass(frozen=True)
class AnalysisBand:
    """Frequency band of the stability analysis, Hz."""

    f_min_hz: float = 20.0
    f_max_hz: float = 10000.0


@dataclass(frozen=True)
class Scenario:
    """A complete, validated squeal scenario.

    ``raw`` keeps the parsed mapping so that what-if variants and the node
    parameters can be derived from the same file.
    """

    name: str
    description: str
    wheel: ModalWheel
    rail: Rail
    contact: ContactGeometry
    friction: Any
    operating_point: OperatingPoint
    analysis: AnalysisBand
    raw: Mapping[str, Any] = field(default_factory=dict, compare=False, repr=False)
    path: Path | None = None
    vehicle: Any = None        # curving.Vehicle, for predictions from speed and curve radius
    track: Any = None          # curving.Track (cant, gauge)
    receiver: Any = None       # radiation.Receiver, where levels are predicted
    mitigation: Mapping[str, Any] = field(default_factory=dict, compare=False)

    def system(self, op: OperatingPoint | None = None) -> ContactSystem:
        """The wheel/rail/contact system at ``op`` (contact springs depend on the load)."""
        op = op or self.operating_point
        kn, kt = self.contact.stiffnesses(op.normal_load_n)
        return ContactSystem(self.wheel, self.rail, self.contact.contact_angle_rad, op.lateral_offset_m, kn, kt)

    def with_operating_point(self, **changes: float) -> Scenario:
        """The same scenario at another operating point (fields of OperatingPoint)."""
        return replace(self, operating_point=replace(self.operating_point, **changes))


def _stiffness(fld: str, value: Any, auto: str) -> str | float:
    if value in (auto, 'rigid'):
        return value
    if isinstance(value, str):
        raise ParameterError(fld, value, f"'{auto}', 'rigid' or a stiffness > 0 in N/m")
    return check_real(fld, value, 0.0, lo_open=True, unit='N/m')


def _contact_from_dict(data: Any, fld: str = 'contact') -> ContactGeometry:
    check_keys(fld, data, (), _CONTACT_KEYS)
    d = ContactGeometry()
    material = contact.ElasticMaterial(
        check_real(join(fld, 'youngs_modulus_pa'), data.get('youngs_modulus_pa', d.material.youngs_modulus_pa),
                   1e9, 1e12, unit='Pa'),
        check_real(join(fld, 'poisson_ratio'), data.get('poisson_ratio', d.material.poisson_ratio), 0.0, 0.5,
                   hi_open=True))

    def radius(key: str, default: float) -> float:
        v = check_real(join(fld, key), data.get(key, default), allow_inf=True, unit='m')
        if v == 0.0:
            raise ParameterError(join(fld, key), v, 'a non-zero radius in m (inf for a straight profile)')
        return v

    return ContactGeometry(
        contact_angle_rad=check_real(join(fld, 'contact_angle_rad'), data.get('contact_angle_rad', 0.0),
                                     -math.pi / 2, math.pi / 2, unit='rad'),
        wheel_rolling_radius_m=check_real(join(fld, 'wheel_rolling_radius_m'),
                                          data.get('wheel_rolling_radius_m', d.wheel_rolling_radius_m),
                                          0.05, 2.0, unit='m'),
        wheel_transverse_radius_m=radius('wheel_transverse_radius_m', d.wheel_transverse_radius_m),
        rail_transverse_radius_m=radius('rail_transverse_radius_m', d.rail_transverse_radius_m),
        normal_stiffness=_stiffness(join(fld, 'normal_stiffness'), data.get('normal_stiffness', 'hertz'), 'hertz'),
        tangential_stiffness=_stiffness(join(fld, 'tangential_stiffness'),
                                        data.get('tangential_stiffness', 'mindlin'), 'mindlin'),
        material=material,
    )


def _operating_point_from_dict(data: Any, fld: str = 'operating_point') -> OperatingPoint:
    check_keys(fld, data, _OP_KEYS, ('lateral_offset_m',))
    return OperatingPoint(
        speed_m_s=check_real(join(fld, 'speed_m_s'), data['speed_m_s'], 0.0, MAX_SPEED_M_S, lo_open=True, unit='m/s'),
        creepage=check_real(join(fld, 'creepage'), data['creepage'], 0.0, 0.5, lo_open=True),
        normal_load_n=check_real(join(fld, 'normal_load_n'), data['normal_load_n'], 0.0, 1e6, lo_open=True,
                                 unit='N'),
        lateral_offset_m=check_real(join(fld, 'lateral_offset_m'), data.get('lateral_offset_m', 0.0), -0.1, 0.1,
                                    unit='m'),
    )


def friction_for(data: Any, geometry: ContactGeometry, normal_load_n: float, fld: str = 'friction'):
    """Friction law of a scenario; ``creep_stiffness_n: hertz`` takes G a b C22 at the load."""
    if isinstance(data, Mapping) and data.get('creep_stiffness_n') == 'hertz':
        law = check_choice(join(fld, 'law'), data.get('law'), friction_laws.FRICTION_LAWS)
        if law not in _HERTZ_CREEP_LAWS:
            raise ParameterError(join(fld, 'creep_stiffness_n'), 'hertz',
                                 'a stiffness in N; "hertz" only with law ' + ' or '.join(_HERTZ_CREEP_LAWS))
        if 'reference_load_n' in data:
            raise ParameterError(join(fld, 'reference_load_n'), data['reference_load_n'],
                                 'no value when creep_stiffness_n is hertz (the operating load is the reference)')
        hz = geometry.hertz(normal_load_n)
        data = dict(data, creep_stiffness_n=contact.creep_stiffness_n(hz, geometry.material, 'lateral'),
                    reference_load_n=normal_load_n)
    return friction_laws.friction_from_dict(data, fld)


def _part(value: Any, fld: str, scenario_path: Path | None) -> Any:
    """A wheel or rail given as a string: a YAML file (relative to the scenario) or a preset name."""
    if not isinstance(value, str):
        return value
    candidates = [Path(value)]
    if scenario_path is not None and not Path(value).is_absolute():
        candidates.insert(0, scenario_path.parent / value)
    for candidate in candidates:
        if candidate.suffix in ('.yaml', '.yml') and candidate.is_file():
            return presets.read_yaml(candidate, fld)
    if value.endswith(('.yaml', '.yml')):
        raise ParameterError(fld, value, 'an existing YAML file (relative to the scenario file) or a preset name')
    return {'preset': value}


def scenario_from_dict(data: Any, path: Path | None = None) -> Scenario:
    """Build and validate a :class:`Scenario` from a parsed YAML mapping."""
    check_keys('', data, _TOP_REQUIRED, _TOP_OPTIONAL)
    name = data['name']
    if not isinstance(name, str) or not name:
        raise ParameterError('name', name, 'a non-empty string')
    wheel = wheel_from_dict(_part(data['wheel'], 'wheel', path), 'wheel')
    rail = load_rail(_part(data['rail'], 'rail', path), 'rail')
    geometry = _contact_from_dict(data['contact'])
    op = _operating_point_from_dict(data['operating_point'])
    fr = friction_for(data['friction'], geometry, op.normal_load_n)
    band = data.get('analysis', {})
    check_keys('analysis', band, (), ('f_min_hz', 'f_max_hz'))
    f_min = check_real('analysis.f_min_hz', band.get('f_min_hz', 20.0), 1.0, 1e4, unit='Hz')
    f_max = check_real('analysis.f_max_hz', band.get('f_max_hz', 10000.0), f_min, 5e4, lo_open=True, unit='Hz')
    from squeal_ros.model import curving, radiation  # noqa: PLC0415 (curving and radiation import this module's helpers)
    vehicle = curving.vehicle_from_dict(_part(data['vehicle'], 'vehicle', path), 'vehicle') \
        if 'vehicle' in data else None
    track = curving.track_from_dict(data['track'], 'track') if 'track' in data else None
    receiver = radiation.receiver_from_dict(_part(data['receiver'], 'receiver', path), 'receiver') \
        if 'receiver' in data else None
    mitigation = _mitigation(data.get('mitigation', {}), geometry, op.normal_load_n)
    return Scenario(name=name, description=str(data.get('description', '')), wheel=wheel, rail=rail,
                    contact=geometry, friction=fr, operating_point=op, analysis=AnalysisBand(f_min, f_max),
                    raw=data, path=path, vehicle=vehicle, track=track, receiver=receiver, mitigation=mitigation)


def _mitigation(data: Any, geometry: ContactGeometry, normal_load_n: float) -> Mapping[str, Any]:
    """Check the ``mitigation`` block (what-if variants); the laws are built when used."""
    check_keys('mitigation', data, (), _MITIGATION_KEYS)
    out = dict(data)
    if 'friction_modifier' in data:
        friction_for(data['friction_modifier'], geometry, normal_load_n, 'mitigation.friction_modifier')
    if 'added_loss_factor' in data:
        out['added_loss_factor'] = check_real('mitigation.added_loss_factor', data['added_loss_factor'], 0.0, 0.5)
    if 'offset_change_m' in data:
        out['offset_change_m'] = check_real('mitigation.offset_change_m', data['offset_change_m'], -0.05, 0.05,
                                            unit='m')
    if 'track' in data:
        load_rail(_part(data['track'], 'mitigation.track', None), 'mitigation.track')
    return out


def load_scenario(source: str | Path | Mapping[str, Any]) -> Scenario:
    """Load a scenario from a YAML path, a preset name (``config/scenarios``) or a mapping."""
    if isinstance(source, Mapping):
        return scenario_from_dict(source)
    if not isinstance(source, (str, os.PathLike)):   # a YAML key holding a number or a list
        raise ParameterError('scenario', source, 'a preset name, a YAML file or a mapping')
    path = Path(source)
    if not path.exists():
        if path.suffix == '' and path.name == str(source):
            path = presets.find('scenarios', str(source), 'scenario')
        else:
            raise ParameterError('scenario', str(source), 'an existing YAML file or a preset name')
    if path.is_dir():
        raise ParameterError('scenario', str(source), 'a YAML file or a preset name (this is a folder)')
    return scenario_from_dict(presets.read_yaml(path, 'scenario'), path)
