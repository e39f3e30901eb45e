"""Railway wheel as a modal superposition at the wheel/rail contact.

The wheel is described by its mass-normalised modes (FE model or modal test)
evaluated at the nominal contact point: per mode the vertical and lateral
modal amplitudes and the rotation of the tyre cross-section about the
circumferential axis, which moves the normal amplitude when the contact
patch sits at a lateral offset x from the nominal point (De Beer et al.
2003, eqs 8-9; doc/model.md, "Lateral contact offset"):

    phi_v(x) = phi_v0 + x * phi_rot,    phi_l(x) = phi_l0.

Point and cross mobilities (velocity / force, m/(N s)) in the wheel's
(vertical, lateral) frame, e^{i omega t} convention:

    Y_ij(omega) = sum_k  i omega phi_ik phi_jk / (omega_k^2 - omega^2 + 2 i zeta_k omega_k omega).

Index 0 of every 2x2 matrix is vertical, index 1 lateral. The contact angle
rotation into the (normal, tangential) frame is done by
:func:`squeal_ros.model.contact.rotate_mobility`.

Units: modal amplitudes of mass-normalised modes in 1/sqrt(kg), rotation in
rad/(m sqrt(kg)), frequencies in Hz, pulsations in rad/s.
"""
from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from squeal_ros.model.presets import load_source, resolve_preset
from squeal_ros.validation import ParameterError, check_choice, check_int, check_keys, check_real, join

MODE_FAMILIES = ('axial', 'radial', 'circumferential', 'rigid')
#: Relative frequency uncertainty of a mode whose data state none: a generic preset's modes
#: differ from a real wheel's by a few per cent (FE against hammer tests of the two-disk rig
#: paper, Table 3: 0.2-2 %; wheels of one type in service differ by their wear and tyre thickness).
DEFAULT_FREQUENCY_UNCERTAINTY = 0.02


@dataclass(frozen=True)
class WheelMode:
    """One mass-normalised mode of the wheel at the nominal contact point.

    Attributes:
        family: 'axial' (out of plane), 'radial', 'circumferential' or 'rigid'
            (e.g. a shaft/bearing mode of a test rig).
        nodal_diameters: n, number of nodal diameters.
        nodal_circles: m, number of nodal circles (None for radial and
            circumferential modes, which are labelled (n, R) and (n, C)).
        frequency_hz: natural frequency, Hz (> 0).
        damping_ratio: modal damping ratio zeta, in (0, 1).
        phi_vertical: vertical (radial at the tread) modal amplitude at the
            nominal contact point, 1/sqrt(kg).
        phi_lateral: lateral (axial) modal amplitude, 1/sqrt(kg).
        phi_rotation: rotation of the tyre cross-section about the
            circumferential axis, rad/(m sqrt(kg)); positive when a positive
            lateral offset x raises the vertical amplitude.
        frequency_uncertainty: relative uncertainty of ``frequency_hz`` (one
            standard deviation), e.g. 0.01 for an FE mode checked by a hammer
            test; None when the modal data do not state one (the prediction
            then uses :data:`DEFAULT_FREQUENCY_UNCERTAINTY`).
    """

    family: str
    nodal_diameters: int
    nodal_circles: int | None
    frequency_hz: float
    damping_ratio: float
    phi_vertical: float
    phi_lateral: float
    phi_rotation: float = 0.0
    frequency_uncertainty: float | None = None

    def __post_init__(self) -> None:
        if self.frequency_uncertainty is not None:
            check_real('mode.frequency_uncertainty', self.frequency_uncertainty, 0.0, 0.2, lo_open=True)

    @property
    def label(self) -> str:
        """Mode name as railway engineers write it: (3,0), (2,R), (4,C)."""
        if self.family == 'radial':
            return f'({self.nodal_diameters},R)'
        if self.family == 'circumferential':
            return f'({self.nodal_diameters},C)'
        if self.family == 'rigid':
            return f'rigid@{self.frequency_hz:.0f}Hz'
        return f'({self.nodal_diameters},{self.nodal_circles})'

    @property
    def omega(self) -> float:
        """Natural pulsation, rad/s."""
        return 2.0 * math.pi * self.frequency_hz


@dataclass(frozen=True)
class WheelRadiatingGeometry:
    """Geometry used by the radiation model (Thompson 2009, ch. 5).

    Attributes:
        radius_m: wheel (tread) radius, m.
        radiating_area_m2: area of the surfaces radiating axial modes (both
            web faces and the tyre's sides), m^2.
        modal_mass_kg: mass over which the modes' kinetic energy is spread
            (web and tyre), kg; the space-averaged |phi|^2 is 1 / modal_mass_kg.
    """

    radius_m: float
    radiating_area_m2: float
    modal_mass_kg: float


@dataclass(frozen=True)
class ModalWheel:
    """A wheel described by its modes at the nominal contact point."""

    name: str
    modes: tuple[WheelMode, ...]
    diameter_m: float
    geometry: WheelRadiatingGeometry | None = None
    source: str = ''
    _arrays: dict = field(default_factory=dict, compare=False, repr=False, hash=False)

    def __post_init__(self) -> None:
        if not self.modes:
            raise ParameterError('wheel.modes', [], 'at least one mode')
        freq = np.array([m.frequency_hz for m in self.modes])
        self._arrays['omega'] = 2.0 * np.pi * freq
        self._arrays['zeta'] = np.array([m.damping_ratio for m in self.modes])
        self._arrays['phi'] = np.array([[m.phi_vertical for m in self.modes],
                                        [m.phi_lateral for m in self.modes]])
        self._arrays['rot'] = np.array([m.phi_rotation for m in self.modes])

    # Arrays over modes, for vectorised evaluation.
    @property
    def omegas(self) -> NDArray[np.float64]:
        """Natural pulsations, rad/s, shape (K,)."""
        return self._arrays['omega']

    @property
    def damping_ratios(self) -> NDArray[np.float64]:
        """Modal damping ratios, shape (K,)."""
        return self._arrays['zeta']

    def mode_shapes(self, lateral_offset_m: ArrayLike = 0.0) -> NDArray[np.float64]:
        """Modal amplitudes at the offset contact point, shape offset.shape + (2, K).

        Row 0 vertical, row 1 lateral, 1/sqrt(kg) (De Beer 2003 eqs 8-9).
        """
        x = np.asarray(lateral_offset_m, dtype=float)
        phi = np.broadcast_to(self._arrays['phi'], x.shape + self._arrays['phi'].shape).copy()
        phi[..., 0, :] = phi[..., 0, :] + x[..., None] * self._arrays['rot']
        return phi

    def modal_factor(self, omega: ArrayLike) -> NDArray[np.complex128]:
        """i omega / (omega_k^2 - omega^2 + 2 i zeta_k omega_k omega), shape omega.shape + (K,).

        Units 1/(rad/s) times... : multiplied by phi_i phi_j it gives a mobility, m/(N s).
        Accepts complex omega (analytic continuation, used for growth rates).
        """
        w = np.asarray(omega)[..., None]
        wk = self.omegas
        if not np.iscomplexobj(w):
            # Real pulsations: i w / (a + i b) = w (b + i a) / (a^2 + b^2), without complex division.
            a = wk**2 - w**2
            b = (2.0 * self.damping_ratios * wk) * w
            scale = w / (a * a + b * b)
            out = np.empty(a.shape, dtype=complex)
            out.real = b * scale
            out.imag = a * scale
            return out
        return 1j * w / (wk**2 - w**2 + 2j * self.damping_ratios * wk * w)

    def mobility_vl(self, omega: ArrayLike, lateral_offset_m: float = 0.0) -> NDArray[np.complex128]:
        """Point/cross mobility matrix in the (vertical, lateral) frame, m/(N s).

        Args:
            omega: pulsations, rad/s, any shape.
            lateral_offset_m: lateral offset x of the contact from the nominal point, m.

        Returns:
            Complex array of shape omega.shape + (2, 2).
        """
        d = self.modal_factor(omega)
        phi = self.mode_shapes(lateral_offset_m)
        return np.einsum('...k,ik,jk->...ij', d, phi, phi)

    def with_added_damping(self, loss_factor: float) -> ModalWheel:
        """The same wheel with an added loss factor eta on every mode (zeta += eta / 2).

        Stands for wheel dampers or a resilient wheel (mitigation what-if).
        """
        eta = check_real('wheel.added_loss_factor', loss_factor, 0.0, 1.0, hi_open=True)
        modes = tuple(replace(m, damping_ratio=min(m.damping_ratio + eta / 2.0, 0.999)) for m in self.modes)
        return replace(self, modes=modes, _arrays={})

    def with_damping_ratio(self, damping_ratio: float) -> ModalWheel:
        """The same wheel with every modal damping ratio set to ``damping_ratio``."""
        z = check_real('wheel.damping_ratio', damping_ratio, 0.0, 1.0, lo_open=True, hi_open=True)
        return replace(self, modes=tuple(replace(m, damping_ratio=z) for m in self.modes), _arrays={})


def annular_plate_frequency(
    lambda_squared: ArrayLike,
    outer_radius_m: float,
    thickness_m: float,
    surface_density_kg_m2: float,
    youngs_modulus_pa: float,
    poisson_ratio: float,
) -> NDArray[np.float64]:
    """Natural frequencies of a thin annular plate, Hz (two-disk rig paper, eq. 1).

    f_ij = lambda_ij^2 / (2 pi a^2) * sqrt(E h^3 / (12 gamma (1 - nu^2)))

    Args:
        lambda_squared: dimensionless frequency parameters lambda_ij^2 for the
            plate's boundary conditions and radius ratio (Vogel and Skinner
            1965; Table 2 of the two-disk rig paper for b/a = 0.153,
            clamped inside, free outside).
        outer_radius_m: a, m. thickness_m: h, m.
        surface_density_kg_m2: gamma = rho h, kg/m^2.
        youngs_modulus_pa: E, Pa. poisson_ratio: nu.
    """
    a = check_real('plate.outer_radius_m', outer_radius_m, 0.0, lo_open=True)
    h = check_real('plate.thickness_m', thickness_m, 0.0, lo_open=True)
    g = check_real('plate.surface_density_kg_m2', surface_density_kg_m2, 0.0, lo_open=True)
    e = check_real('plate.youngs_modulus_pa', youngs_modulus_pa, 0.0, lo_open=True)
    nu = check_real('plate.poisson_ratio', poisson_ratio, 0.0, 0.5, hi_open=True)
    rigidity = e * h**3 / (12.0 * (1.0 - nu**2))
    return np.asarray(lambda_squared, dtype=float) / (2.0 * np.pi * a**2) * np.sqrt(rigidity / g)


# ----------------------------------------------------------------------------
# YAML loading

_MODE_REQUIRED = ('family', 'n', 'frequency_hz', 'damping_ratio', 'phi_lateral')
_MODE_OPTIONAL = ('m', 'phi_vertical', 'phi_rotation', 'modal_mass_kg', 'note', 'frequency_uncertainty')


def _mode_from_dict(data: Any, fld: str) -> WheelMode:
    check_keys(fld, data, _MODE_REQUIRED, _MODE_OPTIONAL)
    family = check_choice(join(fld, 'family'), data['family'], MODE_FAMILIES)
    n = check_int(join(fld, 'n'), data['n'], 0, 50)
    m = data.get('m')
    if family == 'axial':
        m = check_int(join(fld, 'm'), 0 if m is None else m, 0, 20)
    elif m is not None:
        m = check_int(join(fld, 'm'), m, 0, 20)
    f = check_real(join(fld, 'frequency_hz'), data['frequency_hz'], 0.0, 1e5, lo_open=True, unit='Hz')
    z = check_real(join(fld, 'damping_ratio'), data['damping_ratio'], 0.0, 1.0, lo_open=True, hi_open=True)
    scale = 1.0
    if 'modal_mass_kg' in data:
        # Shapes given as displacement ratios with a modal mass (e.g. review Table 2):
        # the mass-normalised amplitude is phi / sqrt(m_modal).
        mm = check_real(join(fld, 'modal_mass_kg'), data['modal_mass_kg'], 0.0, lo_open=True, unit='kg')
        scale = 1.0 / math.sqrt(mm)
    pv = check_real(join(fld, 'phi_vertical'), data.get('phi_vertical', 0.0), -1e3, 1e3)
    pl = check_real(join(fld, 'phi_lateral'), data['phi_lateral'], -1e3, 1e3)
    pr = check_real(join(fld, 'phi_rotation'), data.get('phi_rotation', 0.0), -1e4, 1e4)
    if pv == 0.0 and pl == 0.0 and pr == 0.0:
        raise ParameterError(join(fld, 'phi_lateral'), pl, 'a non-zero amplitude in at least one direction')
    u = data.get('frequency_uncertainty')
    if u is not None:
        u = check_real(join(fld, 'frequency_uncertainty'), u, 0.0, 0.2, lo_open=True)
    return WheelMode(family, n, m, f, z, pv * scale, pl * scale, pr * scale, u)


_WHEEL_REQUIRED = ('name', 'diameter_m', 'modes')
_WHEEL_OPTIONAL = ('source', 'radiation', 'preset', 'description')


def wheel_from_dict(data: Any, fld: str = 'wheel') -> ModalWheel:
    """Build a :class:`ModalWheel` from a mapping (YAML), checking every field.

    A mapping ``{preset: NAME}`` loads ``config/wheels/NAME.yaml``; other keys
    given with a preset override it (e.g. ``{preset: metro_monobloc, name: ...}``).
    """
    data = resolve_preset(data, 'wheels', fld)
    check_keys(fld, data, _WHEEL_REQUIRED, _WHEEL_OPTIONAL)
    name = data['name']
    if not isinstance(name, str) or not name:
        raise ParameterError(join(fld, 'name'), name, 'a non-empty string')
    diameter = check_real(join(fld, 'diameter_m'), data['diameter_m'], 0.05, 3.0, unit='m')
    modes_data = data['modes']
    if not isinstance(modes_data, Sequence) or isinstance(modes_data, (str, bytes)) or not modes_data:
        raise ParameterError(join(fld, 'modes'), modes_data, 'a non-empty list of modes')
    modes = tuple(_mode_from_dict(md, join(join(fld, 'modes'), i)) for i, md in enumerate(modes_data))
    geometry = None
    if 'radiation' in data:
        gf = join(fld, 'radiation')
        g = check_keys(gf, data['radiation'], ('radiating_area_m2', 'modal_mass_kg'), ('radius_m',))
        geometry = WheelRadiatingGeometry(
            radius_m=check_real(join(gf, 'radius_m'), g.get('radius_m', diameter / 2.0), 0.0, 2.0, lo_open=True),
            radiating_area_m2=check_real(join(gf, 'radiating_area_m2'), g['radiating_area_m2'], 0.0, 20.0,
                                         lo_open=True, unit='m^2'),
            modal_mass_kg=check_real(join(gf, 'modal_mass_kg'), g['modal_mass_kg'], 0.0, 5000.0,
                                     lo_open=True, unit='kg'),
        )
    source = data.get('source', '')
    return ModalWheel(name=name, modes=modes, diameter_m=diameter, geometry=geometry, source=str(source))


def load_wheel(source: str | Path | Mapping[str, Any]) -> ModalWheel:
    """Load a wheel from a YAML file path, a preset name or a parsed mapping."""
    return load_source(source, wheel_from_dict)
