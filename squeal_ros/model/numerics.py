"""Small numerical tools of the model: monotone cubic interpolation and a bracketed root finder.

Both repeat scipy's algorithms operation for operation, so the model's results are those of
``scipy.interpolate.PchipInterpolator`` and ``scipy.optimize.brentq`` (tested against them),
without their imports: scipy.interpolate and scipy.optimize (which scipy.interpolate imports)
cost 0.3 to 0.5 s at start-up, for a table of 19 points and one scalar root per contact.

- :class:`Pchip`: piecewise cubic Hermite interpolation with the derivatives of Fritsch and
  Carlson (F. N. Fritsch, R. E. Carlson, Monotone piecewise cubic interpolation, SIAM J. Numer.
  Anal. 17 (1980) 238-246): the weighted harmonic mean of the neighbouring slopes (0 where they
  differ in sign or one is 0), and at the ends the one-sided three-point estimate kept to the
  shape of the data (C. Moler, Numerical Computing with MATLAB, SIAM 2004, section 3.6, pchiptx),
  as scipy's PchipInterpolator; cubic extrapolation of the end pieces.
- :func:`brentq`: Brent's method (R. P. Brent, Algorithms for Minimization without Derivatives,
  Prentice-Hall 1973, ch. 4) as scipy's C implementation runs it: inverse quadratic or secant
  steps, bisection when they are not short enough, convergence when the bracket is under
  xtol + rtol |x|.

No ROS imports.
"""
from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

#: scipy.optimize.brentq's smallest allowed rtol (4 machine epsilons).
BRENTQ_MIN_RTOL = 4.0 * float(np.finfo(np.float64).eps)


def _pchip_end(h0: float, h1: float, m0: float, m1: float) -> float:
    """One-sided three-point derivative at an end, set to 0 against the slope's sign and limited to
    3 m0 where the slopes change sign (scipy's PchipInterpolator._edge_case)."""
    d = ((2 * h0 + h1) * m0 - h0 * m1) / (h0 + h1)
    if np.sign(d) != np.sign(m0):
        return 0.0
    if np.sign(m0) != np.sign(m1) and abs(d) > 3.0 * abs(m0):
        return 3.0 * m0
    return d


class Pchip:
    """Monotone piecewise cubic Hermite interpolant of 1-D data (scipy's PchipInterpolator).

    Args:
        x: (n,) strictly increasing abscissae, n >= 2.
        y: (n,) ordinates.
    """

    def __init__(self, x: ArrayLike, y: ArrayLike) -> None:
        xs = np.asarray(x, dtype=np.float64)
        ys = np.asarray(y, dtype=np.float64)
        if xs.ndim != 1 or ys.shape != xs.shape or xs.size < 2 or not np.all(np.diff(xs) > 0.0):
            raise ValueError('Pchip needs 1-D x (strictly increasing, at least 2 points) and y of its shape')
        hk = xs[1:] - xs[:-1]
        mk = (ys[1:] - ys[:-1]) / hk
        dk = np.zeros_like(ys)
        if xs.size == 2:
            dk[:] = mk[0]
        else:
            smk = np.sign(mk)
            flat = (smk[1:] != smk[:-1]) | (mk[1:] == 0) | (mk[:-1] == 0)
            w1 = 2 * hk[1:] + hk[:-1]
            w2 = hk[1:] + 2 * hk[:-1]
            with np.errstate(divide='ignore', invalid='ignore'):
                whmean = (w1 / mk[:-1] + w2 / mk[1:]) / (w1 + w2)
            dk[1:-1][~flat] = 1.0 / whmean[~flat]
            dk[0] = _pchip_end(hk[0], hk[1], mk[0], mk[1])
            dk[-1] = _pchip_end(hk[-1], hk[-2], mk[-1], mk[-2])
        # Power-basis coefficients of each piece in s = x - x_i (scipy's CubicHermiteSpline).
        slope = np.diff(ys) / hk
        t = (dk[:-1] + dk[1:] - 2 * slope) / hk
        self.x = xs
        self.c = np.stack((t / hk, (slope - dk[:-1]) / hk - t, dk[:-1], ys[:-1]))

    def __call__(self, x: ArrayLike) -> NDArray[np.float64]:
        """Values at ``x`` (any shape; outside the data the end pieces are extended)."""
        xv = np.asarray(x, dtype=np.float64)
        # Piece i holds x_i <= x < x_i+1, the last one its right end too (scipy's find_interval).
        i = np.clip(np.searchsorted(self.x, xv, side='right') - 1, 0, self.x.size - 2)
        s = xv - self.x[i]
        c0, c1, c2, c3 = self.c[:, i]
        # Summed from the constant term up, with s^k by repeated products, as scipy's evaluate_poly1.
        s2 = s * s
        return np.asarray(((c3 + c2 * s) + c1 * s2) + c0 * (s2 * s), dtype=np.float64)


def brentq(f: Callable[[float], float], a: float, b: float, xtol: float = 2e-12,
           rtol: float = 8.881784197001252e-16, maxiter: int = 100) -> float:
    """Root of ``f`` in the bracket [a, b] by Brent's method (scipy.optimize.brentq's algorithm
    and defaults).

    Args:
        f: continuous function with f(a) and f(b) of opposite signs (or one of them 0).
        a, b: the bracket.
        xtol, rtol: convergence once half the bracket is under (xtol + rtol |x|) / 2, x the best
            estimate (scipy's test); xtol > 0 (units of x), rtol >= :data:`BRENTQ_MIN_RTOL`.
        maxiter: iterations before giving up.

    Raises:
        ValueError: bad tolerances, no sign change over the bracket, or f returned NaN.
        RuntimeError: no convergence in ``maxiter`` iterations.
    """
    if not xtol > 0.0:
        raise ValueError(f'xtol too small ({xtol:g} <= 0)')
    if rtol < BRENTQ_MIN_RTOL:
        raise ValueError(f'rtol too small ({rtol:g} < {BRENTQ_MIN_RTOL:g})')

    def fx(x: float) -> float:
        v = float(f(x))
        if math.isnan(v):
            raise ValueError(f'f({x!r}) is NaN: the root finder cannot continue')
        return v

    xpre, xcur = float(a), float(b)
    fpre, fcur = fx(xpre), fx(xcur)
    if fpre == 0.0:
        return xpre
    if fcur == 0.0:
        return xcur
    if math.copysign(1.0, fpre) == math.copysign(1.0, fcur):
        raise ValueError('f(a) and f(b) must have different signs')
    xblk = fblk = spre = scur = 0.0
    for _ in range(maxiter):
        if fpre != 0.0 and fcur != 0.0 and math.copysign(1.0, fpre) != math.copysign(1.0, fcur):
            xblk, fblk = xpre, fpre
            spre = scur = xcur - xpre
        if abs(fblk) < abs(fcur):
            xpre, xcur, xblk = xcur, xblk, xcur
            fpre, fcur, fblk = fcur, fblk, fcur
        delta = (xtol + rtol * abs(xcur)) / 2
        sbis = (xblk - xcur) / 2
        if fcur == 0.0 or abs(sbis) < delta:
            return xcur
        if abs(spre) > delta and abs(fcur) < abs(fpre):
            if xpre == xblk:
                stry = -fcur * (xcur - xpre) / (fcur - fpre)   # secant
            else:
                dpre = (fpre - fcur) / (xpre - xcur)           # inverse quadratic
                dblk = (fblk - fcur) / (xblk - xcur)
                stry = -fcur * (fblk * dblk - fpre * dpre) / (dblk * dpre * (fblk - fpre))
            if 2 * abs(stry) < min(abs(spre), 3 * abs(sbis) - delta):
                spre, scur = scur, stry   # the short step is good
            else:
                spre = scur = sbis
        else:
            spre = scur = sbis
        xpre, fpre = xcur, fcur
        if abs(scur) > delta:
            xcur += scur
        else:
            xcur += delta if sbis > 0 else -delta
        fcur = fx(xcur)
    raise RuntimeError(f'brentq: no convergence in {maxiter} iterations (last x = {xcur!r})')
