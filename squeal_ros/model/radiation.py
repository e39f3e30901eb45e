"""Sound radiation of a squealing wheel mode and the level at a receiver.

Sound power of a wheel mode (doc/model.md "Radiation"; Chiello et al. 2022
sec. 2.6, after Thompson, Railway Noise and Vibration, 2009, ch. 5)::

    W = rho0 c0 S sigma(f) <v^2>

with S the radiating area, <v^2> the space- and time-averaged mean-square
normal velocity of that area and sigma the radiation efficiency. Level at a
receiver at distance r over reflecting ground, incoherent point source::

    L_p = L_W - 10 lg(2 pi r^2)   (dB re 20 uPa from dB re 1 pW, r in m).

No ROS imports.

Radiation efficiency model
--------------------------
Thompson and Jones (2000, "A study of sound radiation from railway wheels",
J. Sound Vib.) fitted simple formulae to boundary-element results for
wheels, which TWINS uses; their text was not available here, so this module
builds an analytic model with the same structure and states it:

* Axial modes (web faces, both sides) with n nodal diameters: a thin rigid
  disk of radius a in free space (unbaffled, both faces radiating) whose
  axial velocity is V (r/a)^n cos(n theta). At low ka the pressure jump
  across the disk follows from the incompressible (Laplace) solution: the
  potential jump is beta_n V a (r/a)^n sqrt(1 - r^2/a^2) cos(n theta) with
  beta_n = 2 n! / (sqrt(pi) Gamma(n + 3/2)) (Weber-Schafheitlin integral;
  n = 0 and n = 1 reproduce the classical added mass 8/3 rho a^3 and added
  rotary inertia 16/45 rho a^5 of a disk; Lamb, Hydrodynamics, 1932; Newman,
  Marine Hydrodynamics, 1977, ch. 4). The far
  field of that dipole layer is a multipole of order n + 1, and::

      sigma_n -> C_n (ka)^(2n+4),
      C_n = (n+1) (n!)^3 sqrt(pi) / (2^(2n+5) Gamma(n+3/2)^2 Gamma(n+5/2)^3),

  C_0 = 8 / (27 pi^2) = 0.0300 (the dipole of an oscillating disk),
  C_1 = 4.27e-4, C_2 = 4.78e-6. The log-log slope is 10 (2n+4) dB/decade.

* Radial (and circumferential) modes (tyre running surface, width b): a
  compact ring of monopoles of radius a with radial velocity V cos(n theta),
  no scattering by the wheel body::

      sigma_n -> C'_n (ka)^(2n+2),   C'_n = (b/a) / (2 (2n+1)!),

  the pulsating ring for n = 0 (monopole, (ka)^2 b / (2a)). Circumferential
  modes radiate only through the radial component of their tyre motion; the
  caller passes that normal velocity and the radial efficiency is used.

* Above the low-frequency range every efficiency tends to 1. The transition
  is the engineering interpolation::

      sigma = x / (1 + x),   x = C (ka)^p = (ka / ka_c)^p,   ka_c = C^(-1/p),

  exact at low ka, 1 - 1/x at high ka (ka_c = 2.40, 3.64, 4.62, 5.51, 6.36
  for axial n = 0..4: the steep fall below ka ~ n + 2 that doc/model.md and
  Thompson 2009 describe). It omits the overshoot above 1 near ka_c, the
  wheel's hub and tyre geometry and the mode's radial shape; expect a few dB
  of error near ka_c, less above. Because p grows with n, x/(1+x) ranks
  n + 1 above n at high ka, but only where both efficiencies exceed 0.99.

Space-averaged velocity from a modal response
---------------------------------------------
For mass-normalised modes (phi in 1/sqrt(kg), sum rho |phi|^2 dV = 1), the
mass-weighted mean of |phi|^2 over the part of mass M that moves (web and
tyre; the hub and axle at rest) is 1/M. A mode vibrating with modal-coordinate
velocity of complex amplitude q_dot (m sqrt(kg)/s) has surface velocity
q_dot phi(x) e^{i omega t}, whose time- and space-averaged square is::

    <v^2> = |q_dot|^2 / (2 M).

Assumptions: the surface density is uniform over the radiating surface (so
the space average equals the mass average), and the motion of that surface is
along its normal (axial modes: the web faces' axial velocity; radial modes:
the tyre running surface's radial velocity). Pass an rms value with
``amplitude='rms'`` to drop the factor 1/2.
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from squeal_ros.acoustics import AIR_DENSITY_KG_M3, SPEED_OF_SOUND_M_S, a_weighting_db, power_level_db
from squeal_ros.model.presets import load_source, resolve_preset
from squeal_ros.validation import ParameterError, build_rooted, check_choice, check_keys, check_real, check_real_array

#: Mode families with a radiation model. 'circumferential' uses the radial
#: model with the radial (normal) velocity of the tyre.
FAMILIES = ('axial', 'radial', 'circumferential')
#: Width of the tyre running surface of a standard wheel, m (135 mm rim
#: width of EN 13715 / UIC 510-2 wheels).
DEFAULT_TYRE_WIDTH_M = 0.135
#: Fraction of the disk area pi a^2 (per face) taken by the web and tyre
#: sides; the hub and axle take the rest.
DEFAULT_WEB_FRACTION = 0.9
GROUNDS = ('reflecting', 'free')
AMPLITUDES = ('peak', 'rms')


def _log_axial_coefficient(n: NDArray[np.float64]) -> NDArray[np.float64]:
    """ln C_n of the unbaffled disk, sigma -> C_n (ka)^(2n+4) (module docstring)."""
    from scipy.special import gammaln  # where used: scipy.special costs ~0.3 s at start-up

    return (np.log(n + 1.0) + 3.0 * gammaln(n + 1.0) + 0.5 * math.log(math.pi)
            - (2.0 * n + 5.0) * math.log(2.0) - 2.0 * gammaln(n + 1.5) - 3.0 * gammaln(n + 2.5))


def _log_radial_coefficient(n: NDArray[np.float64], width_ratio: float) -> NDArray[np.float64]:
    """ln C'_n of the ring of monopoles, sigma -> C'_n (ka)^(2n+2)."""
    from scipy.special import gammaln  # where used: scipy.special costs ~0.3 s at start-up

    return math.log(width_ratio / 2.0) - gammaln(2.0 * n + 2.0)


def _check_family(family: str) -> str:
    return check_choice('family', family, FAMILIES)


def _check_nodal_diameters(nodal_diameters: ArrayLike) -> NDArray[np.float64]:
    n = check_real_array('nodal_diameters', nodal_diameters, 0.0, 100.0)
    if np.any(n != np.round(n)):
        idx = int(np.flatnonzero(n != np.round(n))[0])
        raise ParameterError('nodal_diameters', float(n.flat[idx]), 'an integer in [0, 100]')
    return n


def low_frequency_exponent(nodal_diameters: ArrayLike, family: str = 'axial') -> NDArray[np.float64]:
    """Exponent p of the low-frequency asymptote sigma ~ C (ka)^p: 2n+4 axial, 2n+2 radial."""
    n = _check_nodal_diameters(nodal_diameters)
    return 2.0 * n + (4.0 if _check_family(family) == 'axial' else 2.0)


def low_frequency_coefficient(
    nodal_diameters: ArrayLike,
    family: str = 'axial',
    width_ratio: float | None = None,
) -> NDArray[np.float64]:
    """C of the low-frequency asymptote sigma ~ C (ka)^p (module docstring).

    Args:
        nodal_diameters: n >= 0 (integers, any shape).
        family: 'axial', 'radial' or 'circumferential'.
        width_ratio: tyre width over wheel radius, b / a (required for the
            radial families, ignored for axial).
    """
    n = _check_nodal_diameters(nodal_diameters)
    if _check_family(family) == 'axial':
        return np.exp(_log_axial_coefficient(n))
    if width_ratio is None:
        raise ParameterError('width_ratio', None, 'b / a in (0, 10] for the radial families')
    b_a = check_real('width_ratio', width_ratio, 0.0, 10.0, lo_open=True)
    return np.exp(_log_radial_coefficient(n, b_a))


def transition_ka(
    nodal_diameters: ArrayLike,
    family: str = 'axial',
    width_ratio: float | None = None,
) -> NDArray[np.float64]:
    """ka_c = C^(-1/p), where the model's efficiency is 1/2."""
    c = low_frequency_coefficient(nodal_diameters, family, width_ratio)
    return c ** (-1.0 / low_frequency_exponent(nodal_diameters, family))


def radiation_efficiency(
    frequency_hz: ArrayLike,
    nodal_diameters: ArrayLike,
    radius_m: float,
    family: str = 'axial',
    c0: float = SPEED_OF_SOUND_M_S,
    tyre_width_m: float = DEFAULT_TYRE_WIDTH_M,
) -> NDArray[np.float64]:
    """Radiation efficiency sigma of a wheel mode with n nodal diameters.

    sigma = x / (1 + x), x = C (ka)^p, k = 2 pi f / c0 (module docstring for
    C, p and the assumptions). Vectorised: frequency and nodal diameters
    broadcast.

    Args:
        frequency_hz: f >= 0, Hz.
        nodal_diameters: n >= 0.
        radius_m: wheel radius a, m.
        family: 'axial' (web), 'radial' or 'circumferential' (tyre running surface).
        c0: speed of sound, m/s.
        tyre_width_m: running-surface width b, m (radial families).

    Returns:
        sigma in [0, 1), dimensionless.
    """
    f = check_real_array('frequency_hz', frequency_hz, 0.0, unit='Hz')
    n = _check_nodal_diameters(nodal_diameters)
    a = check_real('radius_m', radius_m, 0.0, 5.0, lo_open=True, unit='m')
    c = check_real('c0', c0, 0.0, lo_open=True, unit='m/s')
    fam = _check_family(family)
    if fam == 'axial':
        log_c, p = _log_axial_coefficient(n), 2.0 * n + 4.0
    else:
        b = check_real('tyre_width_m', tyre_width_m, 0.0, 1.0, lo_open=True, unit='m')
        log_c, p = _log_radial_coefficient(n, b / a), 2.0 * n + 2.0
    ka = 2.0 * np.pi * f * a / c
    with np.errstate(divide='ignore'):
        log_x = log_c + p * np.log(ka)
    from scipy.special import expit  # where used: scipy.special costs ~0.3 s at start-up

    return expit(log_x)


@dataclass(frozen=True)
class WheelRadiator:
    """Radiating geometry and vibrating mass of a wheel.

    Attributes:
        radius_m: wheel radius a, m.
        radiating_area_m2: area radiating the axial modes, both web faces and
            the tyre's sides, m^2 (about 0.9 * 2 pi a^2).
        mass_kg: mass M of the part that takes part in the modes (web and
            tyre, hub excluded), kg; <v^2> = |q_dot|^2 / (2 M).
        tyre_width_m: width b of the tyre running surface, m; radial modes
            radiate from its area 2 pi a b.
    """

    radius_m: float
    radiating_area_m2: float
    mass_kg: float
    tyre_width_m: float = DEFAULT_TYRE_WIDTH_M

    def __post_init__(self) -> None:
        check_real('radiator.radius_m', self.radius_m, 0.0, 5.0, lo_open=True, unit='m')
        check_real('radiator.radiating_area_m2', self.radiating_area_m2, 0.0, 100.0, lo_open=True, unit='m^2')
        check_real('radiator.mass_kg', self.mass_kg, 0.0, 1e5, lo_open=True, unit='kg')
        check_real('radiator.tyre_width_m', self.tyre_width_m, 0.0, 1.0, lo_open=True, unit='m')

    @classmethod
    def disk(cls, radius_m: float, mass_kg: float, tyre_width_m: float = DEFAULT_TYRE_WIDTH_M,
             web_fraction: float = DEFAULT_WEB_FRACTION) -> WheelRadiator:
        """Radiator with S = web_fraction * 2 pi a^2 (both faces, hub excluded)."""
        frac = check_real('radiator.web_fraction', web_fraction, 0.0, 1.0, lo_open=True)
        a = check_real('radiator.radius_m', radius_m, 0.0, 5.0, lo_open=True, unit='m')
        return cls(a, frac * 2.0 * math.pi * a * a, mass_kg, tyre_width_m)

    @classmethod
    def from_geometry(cls, geometry: Any, tyre_width_m: float = DEFAULT_TYRE_WIDTH_M) -> WheelRadiator:
        """From an object with ``radius_m``, ``radiating_area_m2`` and ``modal_mass_kg``.

        That is :class:`squeal_ros.model.wheel.WheelRadiatingGeometry`, the
        ``radiation`` block of a wheel preset.
        """
        return cls(geometry.radius_m, geometry.radiating_area_m2, geometry.modal_mass_kg, tyre_width_m)

    @property
    def running_surface_area_m2(self) -> float:
        """2 pi a b, m^2: the radiating area of radial modes."""
        return 2.0 * math.pi * self.radius_m * self.tyre_width_m

    def area_m2(self, family: str) -> float:
        """Radiating area of a mode family, m^2."""
        return self.radiating_area_m2 if _check_family(family) == 'axial' else self.running_surface_area_m2


def space_averaged_mean_square_velocity(
    modal_velocity_amplitude: ArrayLike,
    mass_kg: float,
    amplitude: str = 'peak',
) -> NDArray[np.float64]:
    """<v^2> = |q_dot|^2 / (2 M), m^2/s^2 (module docstring for the assumptions).

    Args:
        modal_velocity_amplitude: q_dot, complex amplitude of the modal
            coordinate's velocity of a mass-normalised mode, m sqrt(kg)/s.
        mass_kg: M, mass of the vibrating, radiating part, kg.
        amplitude: 'peak' (complex amplitude, default) or 'rms' (then
            <v^2> = q_rms^2 / M).
    """
    m = check_real('mass_kg', mass_kg, 0.0, lo_open=True, unit='kg')
    kind = check_choice('amplitude', amplitude, AMPLITUDES)
    q = np.asarray(modal_velocity_amplitude)
    if not np.all(np.isfinite(q)):
        idx = int(np.flatnonzero(~np.isfinite(q))[0]) if q.ndim else 0
        raise ParameterError('modal_velocity_amplitude', q.flat[idx].item(), 'finite complex amplitudes')
    sq = np.abs(q) ** 2
    return sq / (2.0 * m) if kind == 'peak' else sq / m


def sound_power_w(
    mean_square_velocity_m2_s2: ArrayLike,
    area_m2: ArrayLike,
    sigma: ArrayLike,
    rho0: float = AIR_DENSITY_KG_M3,
    c0: float = SPEED_OF_SOUND_M_S,
) -> NDArray[np.float64]:
    """W = rho0 c0 S sigma <v^2>, W (doc/model.md; Thompson 2009 ch. 5)."""
    v2 = check_real_array('mean_square_velocity_m2_s2', mean_square_velocity_m2_s2, 0.0, unit='m^2/s^2')
    s = check_real_array('area_m2', area_m2, 0.0, unit='m^2')
    sg = check_real_array('sigma', sigma, 0.0, 2.0)
    r = check_real('rho0', rho0, 0.0, lo_open=True, unit='kg/m^3')
    c = check_real('c0', c0, 0.0, lo_open=True, unit='m/s')
    return r * c * s * sg * v2


#: L_W in dB re 1 pW of a power in W: the shared definition of
#: :func:`squeal_ros.acoustics.power_level_db` (-inf for a silent source).
sound_power_level_db = power_level_db


@dataclass(frozen=True)
class ModeSound:
    """Radiated sound of one wheel mode (arrays broadcast like the inputs).

    Attributes:
        sigma: radiation efficiency, dimensionless.
        mean_square_velocity_m2_s2: <v^2> of the radiating surface, m^2/s^2.
        area_m2: radiating area S, m^2.
        power_w: W = rho0 c0 S sigma <v^2>, W.
    """

    sigma: NDArray[np.float64]
    mean_square_velocity_m2_s2: NDArray[np.float64]
    area_m2: float
    power_w: NDArray[np.float64]

    @property
    def level_db(self) -> NDArray[np.float64]:
        """Sound power level L_W, dB re 1 pW."""
        return power_level_db(self.power_w)


def mode_sound(
    frequency_hz: ArrayLike,
    modal_velocity_amplitude: ArrayLike,
    nodal_diameters: ArrayLike,
    radiator: WheelRadiator,
    family: str = 'axial',
    rho0: float = AIR_DENSITY_KG_M3,
    c0: float = SPEED_OF_SOUND_M_S,
) -> ModeSound:
    """Sound power of a wheel mode vibrating at ``frequency_hz``.

    Chains :func:`space_averaged_mean_square_velocity` (peak amplitude q_dot
    of the modal coordinate's velocity, m sqrt(kg)/s),
    :func:`radiation_efficiency` and :func:`sound_power_w`, with the family's
    area (web faces for axial modes, tyre running surface otherwise).
    """
    v2 = space_averaged_mean_square_velocity(modal_velocity_amplitude, radiator.mass_kg)
    sigma = radiation_efficiency(frequency_hz, nodal_diameters, radiator.radius_m, family, c0,
                                 radiator.tyre_width_m)
    area = radiator.area_m2(family)
    return ModeSound(sigma, v2, area, sound_power_w(v2, area, sigma, rho0, c0))


def _spreading_db(distance_m: ArrayLike, ground: str) -> NDArray[np.float64]:
    r = check_real_array('distance_m', distance_m, 0.0, 1e5, lo_open=True, unit='m')
    solid_angle = 2.0 * np.pi if check_choice('ground', ground, GROUNDS) == 'reflecting' else 4.0 * np.pi
    return 10.0 * np.log10(solid_angle * r * r)


def spl_at_receiver(lw_db: ArrayLike, distance_m: ArrayLike, ground: str = 'reflecting') -> NDArray[np.float64]:
    """Sound pressure level at distance r, dB re 20 uPa, unweighted.

    L_p = L_W - 10 lg(2 pi r^2) over reflecting ground (hemispherical
    spreading of an incoherent point source, doc/model.md), or
    L_W - 10 lg(4 pi r^2) in free field; r in m, L_W in dB re 1 pW. Uses the
    usual identification of the intensity level with L_p (rho0 c0 = 400
    rayl; 0.1 dB at 20 degC). No air absorption (below 0.1 dB at 7.5 m and
    5 kHz).
    """
    lw = np.asarray(lw_db, dtype=float)
    if np.any(np.isnan(lw)):
        raise ParameterError('lw_db', float(lw[np.isnan(lw)].flat[0]), 'levels in dB re 1 pW (not NaN)')
    return lw - _spreading_db(distance_m, ground)


def spl_at_receiver_dba(
    lw_db: ArrayLike,
    frequency_hz: ArrayLike,
    distance_m: ArrayLike,
    ground: str = 'reflecting',
) -> NDArray[np.float64]:
    """A-weighted sound pressure level of a tone, dB(A) re 20 uPa (IEC 61672-1 weighting)."""
    f = check_real_array('frequency_hz', frequency_hz, 0.0, lo_open=True, unit='Hz')
    return spl_at_receiver(lw_db, distance_m, ground) + a_weighting_db(f)


def total_level_db(levels_db: ArrayLike, axis: int | None = None) -> NDArray[np.float64]:
    """Energetic sum of levels, 10 lg(sum 10^(L/10)), same reference as the input.

    For tones of different frequencies (incoherent). -inf entries (silent
    tones) are allowed; an empty set gives -inf.
    """
    lv = np.asarray(levels_db, dtype=float)
    if np.any(np.isnan(lv)):
        raise ParameterError('levels_db', float('nan'), 'levels in dB (not NaN)')
    if lv.size == 0:
        return np.asarray(-np.inf)
    top = np.max(lv, axis=axis, keepdims=True)
    safe_top = np.where(np.isfinite(top), top, 0.0)
    with np.errstate(divide='ignore'):
        total = safe_top + 10.0 * np.log10(np.sum(10.0 ** ((lv - safe_top) / 10.0), axis=axis, keepdims=True))
    return np.squeeze(total, axis=axis) if axis is not None else total.reshape(())


@dataclass(frozen=True)
class Receiver:
    """A microphone position.

    Attributes:
        name: preset name.
        distance_m: source-receiver distance r, m.
        height_m: height above the rail head, m (informative: the spreading
            law uses the distance only); None when not given.
        ground: 'reflecting' (hemispherical spreading) or 'free'.
        source: where the position comes from.
    """

    name: str
    distance_m: float
    height_m: float | None = None
    ground: str = 'reflecting'
    source: str = ''

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ParameterError('receiver.name', self.name, 'a non-empty string')
        check_real('receiver.distance_m', self.distance_m, 0.0, 1e5, lo_open=True, unit='m')
        if self.height_m is not None:
            check_real('receiver.height_m', self.height_m, 0.0, 100.0, unit='m')
        check_choice('receiver.ground', self.ground, GROUNDS)

    def spl_db(self, lw_db: ArrayLike) -> NDArray[np.float64]:
        """Unweighted L_p at this receiver, dB re 20 uPa, from L_W in dB re 1 pW."""
        return spl_at_receiver(lw_db, self.distance_m, self.ground)

    def spl_dba(self, lw_db: ArrayLike, frequency_hz: ArrayLike) -> NDArray[np.float64]:
        """A-weighted L_p of tones at ``frequency_hz``, dB(A) re 20 uPa."""
        return spl_at_receiver_dba(lw_db, frequency_hz, self.distance_m, self.ground)


_RECEIVER_REQUIRED = ('name', 'distance_m')
_RECEIVER_OPTIONAL = ('height_m', 'ground', 'source', 'description', 'preset')


def receiver_from_dict(data: Any, fld: str = 'receiver') -> Receiver:
    """Build a :class:`Receiver` from a mapping; ``{preset: NAME}`` loads config/receivers/NAME.yaml."""
    data = resolve_preset(data, 'receivers', fld)
    check_keys(fld, data, _RECEIVER_REQUIRED, _RECEIVER_OPTIONAL)
    kwargs = dict(name=data['name'], distance_m=data['distance_m'], height_m=data.get('height_m'),
                  ground=data.get('ground', 'reflecting'), source=str(data.get('source', '')))
    return build_rooted(Receiver, kwargs, 'receiver', fld)


def load_receiver(source: str | Path | Mapping[str, Any]) -> Receiver:
    """Load a receiver from a YAML path, a preset name (``wayside``, ``onboard``) or a mapping."""
    return load_source(source, receiver_from_dict)
