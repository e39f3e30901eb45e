"""Point mobility of an infinite rail on a continuous two-layer support.

The rail is an infinite beam (Euler-Bernoulli or Timoshenko) on a
continuous support made of rail pads (stiffness per unit length of rail),
the sleeper mass smeared along the rail, and the ballast. This is the
classical "Rodel"-type track of Chiello et al. 2022 (section 3.1) and the
continuously supported beam of Thompson, *Railway Noise and Vibration*
(2009), ch. 3 (Grassie et al. 1982; Knothe & Grassie 1993). No ROS imports.

Conventions (``doc/model.md``): time dependence ``exp(i omega t)``;
hysteretic damping ``k (1 + i eta)``; receptance ``alpha = w / F`` in m/N,
mobility ``Y = i omega alpha`` in m/(N s); a passive point mobility has
``Re Y >= 0``.

Derivation (wavenumber ``k``, field ``w(x) exp(i omega t)``, point force
``F delta(x)``). The Timoshenko equations

    m' w_tt - kappa G A (w'' - psi') + k_f w = F delta(x),
    rho I psi_tt - E I psi'' - kappa G A (w' - psi) = 0,

Fourier transformed, give ``W(k) = F N(k^2) / P(k^2)`` with, writing
``q = k^2``, ``s = kappa G A``, ``D = k_f - m' omega^2``,

    N(q) = E I q + s - rho I omega^2,
    P(q) = s E I q^2 + (E I D - s rho I omega^2) q + D (s - rho I omega^2).

The point receptance is ``(1 / 2 pi) int N / P dk``. With the two roots
``q_j`` of ``P`` and ``b_j = sqrt(-q_j)`` taken with ``Re b_j >= 0`` (the
waves ``exp(-b_j |x|)`` that decay, hence carry energy away from the load
once any damping is present), partial fractions and
``(1 / 2 pi) int dk / (k^2 - q_j) = 1 / (2 b_j)`` give the
cancellation-free closed form

    alpha = (E I b1 b2 + s - rho I omega^2) / (2 s E I b1 b2 (b1 + b2)).

Euler-Bernoulli (``s -> inf``, ``rho I -> 0``) reduces to the textbook
``alpha = -(1 + i) / (4 E I kappa^3)`` with ``E I kappa^4 = m' omega^2 - k_f``
and ``kappa`` the fourth root in the fourth quadrant (Thompson 2009 ch. 3;
static limit ``1 / (8 E I beta^3)``), which is what
:func:`point_receptance` evaluates for ``beam='euler_bernoulli'``.

Vertical-lateral coupling is neglected (the 2x2 matrix is diagonal): the
section is symmetric about its web plane, so bending about its two principal
axes is uncoupled for loads through the shear centre. Coupling in a real
rail comes from the lateral load acting at the railhead, above the shear
centre (lateral bending with torsion), and from a contact off the rail
centreline; this beam model has no torsion or cross-section deformation,
so it also underestimates the lateral mobility where web bending matters
(above roughly 1 kHz, Thompson 2009 ch. 3). The contact-angle rotation done
by the contact module still produces normal/tangential coupling from the two
direct terms.
"""
from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from squeal_ros.model import presets
from squeal_ros.validation import ParameterError, check_choice, check_keys, check_real, join

#: Beam theories; ``rigid`` is an immobile rail (zero mobility).
BEAMS = ('timoshenko', 'euler_bernoulli', 'rigid')
#: Directions of the point mobility, in the order of :meth:`Rail.mobility_vl`.
DIRECTIONS = ('vertical', 'lateral')
#: Upper bound for loss factors of steel and pads (hysteretic, dimensionless).
MAX_LOSS_FACTOR = 1.0
#: Ballast is far more dissipative than steel or pads: TWINS-type track models
#: use a ballast loss factor of 1.0 (Thompson 2009 ch. 3), so allow up to 2.
MAX_BALLAST_LOSS_FACTOR = 2.0


@contextlib.contextmanager
def _prefixed(prefix: str) -> Iterator[None]:
    """Re-raise a ParameterError with its field path under ``prefix``."""
    try:
        yield
    except ParameterError as err:
        raise ParameterError(join(prefix, err.field), err.value, err.allowed) from None


def _set_reals(obj: Any, limits: Mapping[str, dict[str, Any]]) -> None:
    """Check every float field of a frozen dataclass and store it as float."""
    for name, kwargs in limits.items():
        object.__setattr__(obj, name, check_real(name, getattr(obj, name), **kwargs))


def _check_name(value: Any) -> str:
    if not isinstance(value, str) or not value.strip():
        raise ParameterError('name', value, 'a non-empty string')
    return value


_POSITIVE = {'lo': 0.0, 'lo_open': True}
_SECTION_LIMITS: dict[str, dict[str, Any]] = {
    'youngs_modulus_pa': {**_POSITIVE, 'unit': 'Pa'},
    'shear_modulus_pa': {**_POSITIVE, 'unit': 'Pa'},
    'density_kg_m3': {**_POSITIVE, 'unit': 'kg/m^3'},
    'area_m2': {**_POSITIVE, 'unit': 'm^2'},
    'second_moment_vertical_m4': {**_POSITIVE, 'unit': 'm^4'},
    'second_moment_lateral_m4': {**_POSITIVE, 'unit': 'm^4'},
    'shear_coefficient_vertical': {**_POSITIVE, 'hi': 1.0},
    'shear_coefficient_lateral': {**_POSITIVE, 'hi': 1.0},
    'loss_factor': {'lo': 0.0, 'hi': MAX_LOSS_FACTOR, 'hi_open': True},
}
_SUPPORT_LIMITS: dict[str, dict[str, Any]] = {
    'pad_stiffness_vertical_n_m2': {**_POSITIVE, 'unit': 'N/m^2'},
    'pad_stiffness_lateral_n_m2': {**_POSITIVE, 'unit': 'N/m^2'},
    'pad_loss_factor': {'lo': 0.0, 'hi': MAX_LOSS_FACTOR, 'hi_open': True},
    'sleeper_mass_kg_m': {**_POSITIVE, 'unit': 'kg/m'},
    'ballast_stiffness_vertical_n_m2': {**_POSITIVE, 'unit': 'N/m^2'},
    'ballast_stiffness_lateral_n_m2': {**_POSITIVE, 'unit': 'N/m^2'},
    'ballast_loss_factor': {'lo': 0.0, 'hi': MAX_BALLAST_LOSS_FACTOR},
}


@dataclass(frozen=True)
class RailSection:
    """Rail cross-section and material.

    Attributes:
        name: designation, e.g. ``UIC60``.
        youngs_modulus_pa: Young's modulus E, Pa.
        shear_modulus_pa: shear modulus G, Pa; at least E/3 (Poisson ratio <= 0.5).
        density_kg_m3: density rho, kg/m^3; mass per length is rho A.
        area_m2: cross-section area A, m^2.
        second_moment_vertical_m4: I for vertical bending (about the horizontal axis), m^4.
        second_moment_lateral_m4: I for lateral bending (about the vertical axis), m^4.
        shear_coefficient_vertical: Timoshenko shear coefficient kappa, vertical bending, (0, 1].
        shear_coefficient_lateral: Timoshenko shear coefficient kappa, lateral bending, (0, 1].
        loss_factor: rail loss factor eta, applied to E and G, [0, 1).
    """

    name: str
    youngs_modulus_pa: float
    shear_modulus_pa: float
    density_kg_m3: float
    area_m2: float
    second_moment_vertical_m4: float
    second_moment_lateral_m4: float
    shear_coefficient_vertical: float
    shear_coefficient_lateral: float
    loss_factor: float

    def __post_init__(self) -> None:
        _check_name(self.name)
        _set_reals(self, _SECTION_LIMITS)
        if self.shear_modulus_pa < self.youngs_modulus_pa / 3.0:
            raise ParameterError(
                'shear_modulus_pa', self.shear_modulus_pa,
                f'[{self.youngs_modulus_pa / 3.0:g}, inf) Pa, i.e. E/3 or more (Poisson ratio E/(2G) - 1 <= 0.5)')

    @property
    def mass_per_length_kg_m(self) -> float:
        """Rail mass per unit length rho A, kg/m."""
        return self.density_kg_m3 * self.area_m2

    def second_moment_m4(self, direction: str) -> float:
        """Second moment of area for bending in ``direction`` (vertical/lateral), m^4."""
        check_choice('direction', direction, DIRECTIONS)
        return self.second_moment_vertical_m4 if direction == 'vertical' else self.second_moment_lateral_m4

    def shear_coefficient(self, direction: str) -> float:
        """Timoshenko shear coefficient for bending in ``direction``."""
        check_choice('direction', direction, DIRECTIONS)
        return self.shear_coefficient_vertical if direction == 'vertical' else self.shear_coefficient_lateral


@dataclass(frozen=True)
class RailSupport:
    """Continuous two-layer support, every quantity per unit length of rail.

    Discrete values per sleeper (rail seat) divide by the sleeper spacing:
    a 350 MN/m pad at 0.6 m spacing is 583 MN/m^2.

    Attributes:
        pad_stiffness_vertical_n_m2: rail pad vertical stiffness, N/m^2.
        pad_stiffness_lateral_n_m2: rail pad lateral stiffness, N/m^2.
        pad_loss_factor: pad loss factor, [0, 1).
        sleeper_mass_kg_m: sleeper mass carried by this rail (half sleeper) per length, kg/m.
        ballast_stiffness_vertical_n_m2: ballast vertical stiffness under this rail, N/m^2.
        ballast_stiffness_lateral_n_m2: ballast lateral stiffness under this rail, N/m^2.
        ballast_loss_factor: ballast loss factor, [0, 2] (typically 1.0).
    """

    pad_stiffness_vertical_n_m2: float
    pad_stiffness_lateral_n_m2: float
    pad_loss_factor: float
    sleeper_mass_kg_m: float
    ballast_stiffness_vertical_n_m2: float
    ballast_stiffness_lateral_n_m2: float
    ballast_loss_factor: float

    def __post_init__(self) -> None:
        _set_reals(self, _SUPPORT_LIMITS)

    def stiffness_per_length(self, omega: ArrayLike, direction: str) -> NDArray[np.complex128]:
        """Dynamic stiffness of the support per length k_f(omega), N/m^2.

        Complex pad stiffness in series with the sleeper mass on the complex
        ballast stiffness (Thompson 2009 ch. 3):
        ``k_f = k_p (k_b - m_s omega^2) / (k_p + k_b - m_s omega^2)``.
        ``omega`` in rad/s, any shape, real or complex.
        """
        check_choice('direction', direction, DIRECTIONS)
        lateral = direction == 'lateral'
        k_p = (self.pad_stiffness_lateral_n_m2 if lateral else self.pad_stiffness_vertical_n_m2) \
            * (1.0 + 1j * self.pad_loss_factor)
        k_b = (self.ballast_stiffness_lateral_n_m2 if lateral else self.ballast_stiffness_vertical_n_m2) \
            * (1.0 + 1j * self.ballast_loss_factor)
        w = np.asarray(omega)
        lower = k_b - self.sleeper_mass_kg_m * w * w
        return k_p * lower / (k_p + lower)


@dataclass(frozen=True)
class Rail:
    """A rail: section, support and beam theory.

    Attributes:
        section: cross-section; may be ``None`` only for ``beam='rigid'``.
        support: continuous support; may be ``None`` only for ``beam='rigid'``.
        beam: ``'timoshenko'``, ``'euler_bernoulli'`` or ``'rigid'`` (zero mobility).
        name: label of the track, e.g. ``uic60_medium``.
    """

    section: RailSection | None
    support: RailSupport | None
    beam: str = 'timoshenko'
    name: str = 'rail'

    def __post_init__(self) -> None:
        check_choice('beam', self.beam, BEAMS)
        _check_name(self.name)
        for key, cls in (('section', RailSection), ('support', RailSupport)):
            value = getattr(self, key)
            if not isinstance(value, cls) and (value is not None or self.beam != 'rigid'):
                raise ParameterError(key, value, f'a {cls.__name__} (None only if beam is rigid)')

    def point_mobility(self, omega: ArrayLike, direction: str) -> NDArray[np.complex128]:
        """Point mobility in ``direction`` at the excitation point, m/(N s); see :func:`point_mobility`."""
        if self.beam == 'rigid':
            check_choice('direction', direction, DIRECTIONS)
            return np.zeros(_omega_array(omega).shape, dtype=complex)
        section, support = self._elastic()
        return point_mobility(omega, section, support, direction, self.beam)

    def _elastic(self) -> tuple[RailSection, RailSupport]:
        # __post_init__ guarantees both for every beam but 'rigid'
        assert self.section is not None and self.support is not None
        return self.section, self.support

    def mobility_vl(self, omega: ArrayLike) -> NDArray[np.complex128]:
        """Point mobility matrix in the (vertical, lateral) frame, m/(N s).

        Args:
            omega: angular frequency, rad/s, any shape (real >= 0, or complex).

        Returns:
            Complex array of shape ``omega.shape + (2, 2)``; index 0 is vertical,
            1 is lateral. The off-diagonal terms are zero (vertical-lateral
            coupling neglected, see the module docstring); all zeros for a
            rigid rail.
        """
        w = _omega_array(omega)
        out = np.zeros(w.shape + (2, 2), dtype=complex)
        if self.beam != 'rigid':
            section, support = self._elastic()
            out[..., 0, 0] = point_mobility(w, section, support, 'vertical', self.beam)
            out[..., 1, 1] = point_mobility(w, section, support, 'lateral', self.beam)
        return out


def _omega_array(omega: ArrayLike) -> NDArray[Any]:
    """Angular frequencies as an array; real ones must be finite and >= 0."""
    w = np.asarray(omega)
    if not (np.issubdtype(w.dtype, np.number) and not np.issubdtype(w.dtype, np.bool_)):
        raise ParameterError('omega', omega, 'real or complex numbers, rad/s')
    if np.iscomplexobj(w):
        bad = ~np.isfinite(w)
    else:
        w = w.astype(float, copy=False)
        # Hysteretic damping is not symmetric in omega: negative frequencies are refused.
        bad = ~(w >= 0.0) | ~np.isfinite(w)
    if bad.any():
        raise ParameterError('omega', w[bad].flat[0].item(), 'finite values >= 0 rad/s (complex: finite)')
    return w


def _sqrt_decaying(z: NDArray[np.complex128]) -> NDArray[np.complex128]:
    """Principal sqrt(z) (Re >= 0); on the negative real axis always +i sqrt(-z).

    Undamped propagating waves put ``z = -q`` on the negative real axis, where
    a negative signed zero would make numpy pick the incoming root -i sqrt(-z);
    adding +0.0 turns -0.0 into +0.0 and so takes the limit of vanishing
    damping, the outgoing wave.
    """
    return np.sqrt(z + 0.0)


def point_receptance(
    omega: ArrayLike,
    section: RailSection,
    support: RailSupport,
    direction: str = 'vertical',
    beam: str = 'timoshenko',
) -> NDArray[np.complex128]:
    """Point receptance w/F of the infinite supported rail, m/N.

    Args:
        omega: angular frequency, rad/s, any shape (real >= 0, or complex: the
            expressions are analytic in omega for fixed loss factors).
        section: rail cross-section.
        support: continuous support.
        direction: ``'vertical'`` or ``'lateral'`` bending.
        beam: ``'timoshenko'`` or ``'euler_bernoulli'`` (``'rigid'`` gives zeros).

    Returns:
        Complex receptance, same shape as ``omega`` (closed forms in the
        module docstring).
    """
    check_choice('direction', direction, DIRECTIONS)
    check_choice('beam', beam, BEAMS)
    w = _omega_array(omega)
    if beam == 'rigid':
        return np.zeros(w.shape, dtype=complex)
    damp = 1.0 + 1j * section.loss_factor
    ei = section.youngs_modulus_pa * section.second_moment_m4(direction) * damp
    w2 = w * w
    dyn = support.stiffness_per_length(w, direction)
    dyn -= section.mass_per_length_kg_m * w2  # k_f - m' omega^2
    if beam == 'euler_bernoulli':
        # kappa^4 = -dyn / EI, kappa the fourth root with Re > 0 and Im <= 0; then
        # -(1 + i) / (4 EI kappa^3) = (1 + i) kappa / (4 dyn) since EI kappa^4 = -dyn.
        kappa = np.sqrt(np.sqrt(dyn / -ei))
        kappa = np.where(kappa.imag > 0.0, -1j * kappa, kappa)
        return (0.25 + 0.25j) * kappa / dyn
    shear = section.shear_coefficient(direction) * section.shear_modulus_pa * section.area_m2 * damp
    rest = shear - section.density_kg_m3 * section.second_moment_m4(direction) * w2  # s - rho I omega^2
    a = shear * ei
    b = ei * dyn + shear * (rest - shear)
    c = dyn * rest
    disc = np.sqrt(b * b - (4.0 * a) * c)
    # Larger-magnitude root from the quadratic formula, the other from q1 q2 = c / a,
    # so that neither loses digits by cancellation.
    disc *= np.copysign(1.0, b.real * disc.real + b.imag * disc.imag)
    minus_q1 = (b + disc) * (0.5 / a)
    b1 = _sqrt_decaying(minus_q1)
    b2 = _sqrt_decaying(c / (a * minus_q1))
    prod = b1 * b2
    return (ei * prod + rest) / ((2.0 * a) * prod * (b1 + b2))


def point_mobility(
    omega: ArrayLike,
    section: RailSection,
    support: RailSupport,
    direction: str = 'vertical',
    beam: str = 'timoshenko',
) -> NDArray[np.complex128]:
    """Point mobility v/F = i omega alpha of the infinite supported rail, m/(N s).

    Arguments as :func:`point_receptance`. ``Re Y >= 0`` (passive) for real omega.
    """
    w = _omega_array(omega)
    return 1j * w * point_receptance(w, section, support, direction, beam)


# --- Loading ---------------------------------------------------------------

_RAIL_KEYS = ('name', 'beam', 'section', 'support')
_SECTION_KEYS = tuple(f.name for f in fields(RailSection))
_SUPPORT_KEYS = tuple(f.name for f in fields(RailSupport))


def rail_from_mapping(data: Any, field: str = 'rail', default_name: str = 'rail') -> Rail:
    """Build a :class:`Rail` from a parsed mapping (YAML layout of :func:`load_rail`).

    Raises:
        ParameterError: unknown or missing key, or bad value, with the dotted
            field path (e.g. ``rail.support.pad_loss_factor``).
    """
    data = presets.resolve_preset(data, 'rails', field, name_key='name')
    check_keys(field, data, ('beam',), ('name', 'section', 'support'))
    with _prefixed(field):
        beam = check_choice('beam', data['beam'], BEAMS)
        name = _check_name(data.get('name', default_name))
    parts: dict[str, Any] = {}
    for key, cls, keys in (('section', RailSection, _SECTION_KEYS), ('support', RailSupport, _SUPPORT_KEYS)):
        sub = join(field, key)
        if key not in data:
            if beam != 'rigid':
                raise ParameterError(sub, None, 'a mapping (required unless beam is rigid)')
            parts[key] = None
            continue
        check_keys(sub, data[key], keys)
        with _prefixed(sub):
            parts[key] = cls(**data[key])
    return Rail(section=parts['section'], support=parts['support'], beam=beam, name=name)


def load_rail(source: str | os.PathLike[str] | Mapping[str, Any], field: str = 'rail') -> Rail:
    """Load a rail from a YAML file or an already-parsed mapping.

    Layout::

        name: uic60_medium            # optional label
        beam: timoshenko              # timoshenko | euler_bernoulli | rigid
        section: {name: UIC60, youngs_modulus_pa: 2.1e+11, ...}   # all RailSection fields
        support: {pad_stiffness_vertical_n_m2: 5.83e+08, ...}      # all RailSupport fields

    or ``preset: uic60_medium`` (a file of ``config/rails``, see
    :func:`squeal_ros.model.presets.find`) plus any keys overriding it;
    ``section`` and ``support`` overrides merge key by key, e.g.
    ``{preset: uic60_medium, support: {pad_loss_factor: 0.4}}``.

    Args:
        source: path of a YAML file, or a mapping (e.g. the ``rail`` entry of a scenario).
        field: dotted path prefix used in error messages.

    Raises:
        ParameterError: naming the field, value and allowed range.
    """
    if isinstance(source, Mapping):
        return rail_from_mapping(source, field)
    if isinstance(source, (str, os.PathLike)):
        path = Path(source)
        return rail_from_mapping(presets.read_yaml(path, field), field, default_name=path.stem)
    raise ParameterError(field, source, 'a YAML file path or a mapping')
