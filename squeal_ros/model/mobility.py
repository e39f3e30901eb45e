"""Relative mobility of wheel, rail and contact springs at the contact.

doc/model.md, "Frames and signs": in the contact's (normal, tangential) frame

    Y = Y_W + Y_R + Y_C,   Y_C = i omega diag(1/k_H, 1/k_M),

the relative velocity of the wheel over the rail is dv = -Y f (f the contact
force acting on the rail), and with contact maintained (dv_n = 0)

    f_n = -(Y_nt / Y_nn) f_t,   dv_t = -Y_eq f_t,   Y_eq = Y_tt - Y_tn Y_nt / Y_nn

(Chiello 2022 eq. 3; De Beer et al. 2003 eqs 6-9). Index 0 of every 2x2
matrix is the normal direction, index 1 the tangential (lateral) one.
Mobilities in m/(N s), pulsations in rad/s.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from squeal_ros.model import contact
from squeal_ros.model.wheel import ModalWheel
from squeal_ros.validation import check_real

N, T = 0, 1  # matrix indices: normal, tangential


class RailModel(Protocol):
    """Anything that gives the rail's point mobility in the (vertical, lateral) frame."""

    def mobility_vl(self, omega: ArrayLike) -> NDArray[np.complex128]:
        """Mobility matrix, m/(N s), shape omega.shape + (2, 2)."""


@dataclass(frozen=True)
class Mobilities:
    """Wheel, rail and contact mobilities at the contact, (n, t) frame, m/(N s).

    Each array has shape omega.shape + (2, 2).
    """

    omega: NDArray
    wheel: NDArray[np.complex128]
    rail: NDArray[np.complex128]
    contact: NDArray[np.complex128]

    @property
    def total(self) -> NDArray[np.complex128]:
        """Y = Y_W + Y_R + Y_C."""
        return self.wheel + self.rail + self.contact


def normal_coupling(ynt: NDArray, ynn: NDArray) -> NDArray:
    """Y_nt / Y_nn, so that f_n = -(Y_nt / Y_nn) f_t.

    Where the normal direction is rigid and uncoupled (Y_nn = Y_nt = 0, e.g.
    a purely lateral wheel mode on a rigid rail through a rigid contact) the
    normal force does not vary and the ratio is 0.
    """
    rigid = ynn == 0
    with np.errstate(divide='ignore', invalid='ignore'):
        ratio = ynt / np.where(rigid, 1.0, ynn)
    return np.where(rigid, np.where(ynt == 0, 0.0, np.inf), ratio)


def closed_contact(ynn: NDArray, ynt: NDArray, ytt: NDArray) -> tuple[NDArray, NDArray]:
    """(Y_eq, Y_nt / Y_nn) of the contact kept closed (dv_n = 0), from the total mobilities.

    Y_eq = Y_tt - Y_tn Y_nt / Y_nn (Y_tn = Y_nt) is the tangential mobility seen by the
    friction force: dv_t = -Y_eq f_t (doc/model.md; Chiello 2022 eq. 3).
    """
    r = normal_coupling(ynt, ynn)
    return ytt - ynt * r, r


# Rail mobility table: the infinite rail's mobility is smooth in frequency (its
# resonances on the support are damped by loss factors of 0.1 to 1), so a
# table at 2000 points per decade interpolated linearly in log frequency
# reproduces it to about 1e-7 relative, at a fraction of the cost of the
# Timoshenko closed form. Complex pulsations (growth rates) use the closed form.
_TABLE_F_MIN_HZ, _TABLE_F_MAX_HZ, _TABLE_PER_DECADE = 0.5, 1.0e5, 2000


_TABLES: dict[int, tuple[RailModel, tuple[NDArray, NDArray, NDArray]]] = {}


def _rail_table(rail: RailModel) -> tuple[NDArray, NDArray, NDArray]:
    """(log omega, Y_vv, Y_ll) of a rail, computed once per rail object.

    Keyed by identity: rail objects are immutable and shared by every
    contact system built from one scenario (hashing a frozen dataclass at
    every call would cost more than the interpolation).
    """
    hit = _TABLES.get(id(rail))
    if hit is not None and hit[0] is rail:
        return hit[1]
    decades = math.log10(_TABLE_F_MAX_HZ / _TABLE_F_MIN_HZ)
    w = 2 * math.pi * np.geomspace(_TABLE_F_MIN_HZ, _TABLE_F_MAX_HZ, int(decades * _TABLE_PER_DECADE) + 1)
    y = np.asarray(rail.mobility_vl(w))
    table = (np.log(w), y[:, 0, 0].copy(), y[:, 1, 1].copy())
    if len(_TABLES) >= 32:
        _TABLES.clear()
    _TABLES[id(rail)] = (rail, table)
    return table


def rail_mobility_vl_diagonal(rail: RailModel, omega: NDArray) -> tuple[NDArray, NDArray]:
    """(Y_vv, Y_ll) of the rail at ``omega``, tabulated for real pulsations inside the table.

    The rail's vertical-lateral cross mobility is zero (see :mod:`.rail`).
    """
    w = np.asarray(omega)
    if not np.iscomplexobj(w) and w.size > 0:
        lw, tv, tl = _rail_table(rail)
        with np.errstate(divide='ignore'):
            x = np.log(w)
        if x.min() >= lw[0] and x.max() <= lw[-1]:
            # Linear interpolation in log omega, weights computed once for both directions.
            i = np.clip(np.searchsorted(lw, x), 1, lw.size - 1)
            f = (x - lw[i - 1]) / (lw[i] - lw[i - 1])
            g = 1.0 - f
            return tv[i - 1] * g + tv[i] * f, tl[i - 1] * g + tl[i] * f
    y = np.asarray(rail.mobility_vl(w))
    return y[..., 0, 0], y[..., 1, 1]


@dataclass(frozen=True)
class ContactSystem:
    """Wheel on rail through contact springs, seen at one contact point.

    Attributes:
        wheel: modal wheel (mobility in the (vertical, lateral) frame).
        rail: rail model with ``mobility_vl(omega)``.
        contact_angle_rad: inclination of the contact plane (0 on the tread,
            large at the flange); rotates both structures' mobilities into (n, t).
        lateral_offset_m: lateral contact offset x on the wheel (De Beer eqs 8-9).
        normal_stiffness_n_m: linearised Hertz stiffness k_H, N/m (inf: rigid).
        tangential_stiffness_n_m: Mindlin tangential stiffness k_M, N/m (inf: rigid).
    """

    wheel: ModalWheel
    rail: RailModel
    contact_angle_rad: float = 0.0
    lateral_offset_m: float = 0.0
    normal_stiffness_n_m: float = math.inf
    tangential_stiffness_n_m: float = math.inf

    def __post_init__(self) -> None:
        check_real('contact.contact_angle_rad', self.contact_angle_rad, -math.pi / 2, math.pi / 2, unit='rad')
        check_real('operating_point.lateral_offset_m', self.lateral_offset_m, -0.1, 0.1, unit='m')
        check_real('contact.normal_stiffness_n_m', self.normal_stiffness_n_m, 0.0, lo_open=True,
                   allow_inf=True, unit='N/m')
        check_real('contact.tangential_stiffness_n_m', self.tangential_stiffness_n_m, 0.0, lo_open=True,
                   allow_inf=True, unit='N/m')

    def mobilities(self, omega: ArrayLike) -> Mobilities:
        """All mobilities at pulsations ``omega`` (rad/s), in the (n, t) frame."""
        w = np.asarray(omega)
        yw = contact.rotate_mobility(self.wheel.mobility_vl(w, self.lateral_offset_m), self.contact_angle_rad)
        yr = contact.rotate_mobility(np.asarray(self.rail.mobility_vl(w)), self.contact_angle_rad)
        yc = contact.contact_mobility(w, self.normal_stiffness_n_m, self.tangential_stiffness_n_m)
        return Mobilities(omega=w, wheel=yw, rail=yr, contact=yc)

    def total(self, omega: ArrayLike) -> NDArray[np.complex128]:
        """Y = Y_W + Y_R + Y_C at ``omega``, shape omega.shape + (2, 2)."""
        ynn, ynt, ytt = self.components(omega)
        return np.stack([np.stack([ynn, ynt], -1), np.stack([ynt, ytt], -1)], -2)

    def components(self, omega: ArrayLike) -> tuple[NDArray, NDArray, NDArray]:
        """(Y_nn, Y_nt, Y_tt) of the total mobility, each of shape omega.shape.

        The fast path of the stability analysis: the wheel's modal sum is taken
        directly with mode shapes rotated into (n, t), the rail's diagonal
        (v, l) mobility is rotated in closed form, and the contact springs
        are added on the diagonal. Accepts complex omega (analytic continuation).
        Y_tn = Y_nt (reciprocity of every part).
        """
        w = np.asarray(omega)
        d = self.wheel.modal_factor(w)
        ynn, ynt, ytt = np.moveaxis(d @ self._shape_products, -1, 0)
        rnn, rnt, rtt = self.track_components(w)
        return ynn + rnn, ynt + rnt, ytt + rtt

    def track_components(self, omega: ArrayLike) -> tuple[NDArray, NDArray, NDArray]:
        """(Y_nn, Y_nt, Y_tt) of the rail and the contact springs alone (no wheel), m/(N s).

        The rail's diagonal (v, l) mobility rotated into (n, t) in closed form,
        plus the contact springs on the diagonal.
        """
        w = np.asarray(omega)
        yv, yl = rail_mobility_vl_diagonal(self.rail, w)
        c, s = math.cos(self.contact_angle_rad), math.sin(self.contact_angle_rad)
        ynn: NDArray[np.complex128] = np.asarray(c * c * yv + s * s * yl, dtype=np.complex128)
        ynt = c * s * (yl - yv)
        ytt: NDArray[np.complex128] = np.asarray(s * s * yv + c * c * yl, dtype=np.complex128)
        if math.isfinite(self.normal_stiffness_n_m):
            ynn = ynn + 1j * w / self.normal_stiffness_n_m
        if math.isfinite(self.tangential_stiffness_n_m):
            ytt = ytt + 1j * w / self.tangential_stiffness_n_m
        return ynn, ynt, ytt

    def wheel_mode_shapes_nt(self) -> NDArray[np.float64]:
        """Wheel modal amplitudes at the contact in the (n, t) frame, shape (2, K)."""
        return self._shapes_nt

    @cached_property
    def _shapes_nt(self) -> NDArray[np.float64]:
        phi = self.wheel.mode_shapes(self.lateral_offset_m)
        return contact.rotation_vl_to_nt(self.contact_angle_rad) @ phi

    @cached_property
    def _shape_products(self) -> NDArray[np.float64]:
        # (K, 3): phi_n^2, phi_n phi_t, phi_t^2 for the modal sums of Y_nn, Y_nt, Y_tt.
        phi = self._shapes_nt
        return np.stack([phi[N] * phi[N], phi[N] * phi[T], phi[T] * phi[T]], axis=-1)
