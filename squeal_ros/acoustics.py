"""Acoustic references, frequency weighting and band definitions.

Shared by the squeal model (radiated levels) and the detector (measured
levels), so that both use one definition. No ROS imports.

References:
- IEC 61672-1:2013, Annex E: analytic A- and C-weighting.
- IEC 61260-1:2014: base-10 one-third-octave mid-band frequencies.
- ISO 1683:2015: reference values (20 uPa, 1 pW).
"""
from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

#: Reference sound pressure, Pa (ISO 1683). Levels in dB re 20 uPa.
P_REF_PA = 20e-6
#: 10 lg(P_REF_PA^2 / Pa^2), dB: a level in dB re 20 uPa is 10 lg(p^2 / Pa^2) minus this (the
#: streaming levels subtract it from their logarithms in place).
DB_P_REF = 10.0 * math.log10(P_REF_PA**2)
#: Reference sound power, W (ISO 1683). Levels in dB re 1 pW.
W_REF_W = 1e-12
#: Speed of sound in air at 20 degC, m/s.
SPEED_OF_SOUND_M_S = 343.0
#: Density of air at 20 degC, kg/m^3.
AIR_DENSITY_KG_M3 = 1.204

# IEC 61672-1 Annex E pole frequencies, Hz.
_F1 = 20.598997
_F2 = 107.65265
_F3 = 737.86223
_F4 = 12194.217
_A1000 = -2.000  # dB: normalisation so that A(1 kHz) = 0 dB
_C1000 = -0.062


def a_weighting_db(frequency_hz: ArrayLike) -> NDArray[np.float64]:
    """A-weighting in dB at ``frequency_hz`` (IEC 61672-1 eq. E.6).

    Returns -inf at 0 Hz. Vectorised over any array shape.
    """
    f = np.asarray(frequency_hz, dtype=float)
    f2 = f * f
    with np.errstate(divide='ignore'):
        num = _F4**2 * f2 * f2
        den = (f2 + _F1**2) * np.sqrt((f2 + _F2**2) * (f2 + _F3**2)) * (f2 + _F4**2)
        return 20.0 * np.log10(num / den) - _A1000


def c_weighting_db(frequency_hz: ArrayLike) -> NDArray[np.float64]:
    """C-weighting in dB at ``frequency_hz`` (IEC 61672-1 eq. E.1)."""
    f = np.asarray(frequency_hz, dtype=float)
    f2 = f * f
    with np.errstate(divide='ignore'):
        return 20.0 * np.log10(_F4**2 * f2 / ((f2 + _F1**2) * (f2 + _F4**2))) - _C1000


def third_octave_centres_hz(f_low: float = 20.0, f_high: float = 20000.0) -> NDArray[np.float64]:
    """Exact base-10 one-third-octave mid-band frequencies (IEC 61260-1 eq. 2).

    f_m = 1000 * 10^(x/10) for integer x, kept where f_low <= nominal <= f_high
    (compared with a 1 % margin so that 20 Hz and 20 kHz bands are included).
    """
    x = np.arange(-20, 14)
    fm = 1000.0 * 10.0 ** (x / 10.0)
    return fm[(fm >= f_low * 0.99) & (fm <= f_high * 1.01)]


def third_octave_edges_hz(centres_hz: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Lower and upper band-edge frequencies, f_m * 10^(-+1/20) (IEC 61260-1 eq. 4)."""
    fm = np.asarray(centres_hz, dtype=float)
    g = 10.0 ** (1.0 / 20.0)
    return fm / g, fm * g


def nominal_third_octave_hz(centres_hz: ArrayLike) -> NDArray[np.float64]:
    """Nominal (preferred-number) labels for exact mid-band frequencies."""
    nominal = np.array([10, 12.5, 16, 20, 25, 31.5, 40, 50, 63, 80])
    fm = np.asarray(centres_hz, dtype=float)
    decade = np.floor(np.log10(fm) + 1e-9)
    mant = fm / 10.0 ** (decade - 1)
    idx = np.argmin(np.abs(np.log(mant[..., None] / nominal)), axis=-1)
    return nominal[idx] * 10.0 ** (decade - 1)


def power_level_db(power_w: ArrayLike) -> NDArray[np.float64]:
    """Sound power level in dB re 1 pW."""
    with np.errstate(divide='ignore'):
        return 10.0 * np.log10(np.asarray(power_w, dtype=float) / W_REF_W)


def pressure_level_db(mean_square_pa2: ArrayLike) -> NDArray[np.float64]:
    """Sound pressure level in dB re 20 uPa from a mean-square pressure, Pa^2."""
    with np.errstate(divide='ignore'):
        return 10.0 * np.log10(np.asarray(mean_square_pa2, dtype=float) / P_REF_PA**2)
