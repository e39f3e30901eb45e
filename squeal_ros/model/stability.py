"""Linear stability of steady lateral sliding: the Nyquist criterion.

Linearising the friction force about the steady state (creepage alpha,
normal load N, speed V; Chiello 2022 eq. 2, De Beer et al. 2003 eq. 5):

    f_t = (N / V) mu_s dv_t + (mu + N mu_N) f_n,

and closing the loop with the contact mobilities (doc/model.md) gives
f_t = H(omega) f_t with the closed-loop transfer function (Chiello eq. 5)

    H(omega) = -(N / V) mu_s Y_eq(omega) - (mu + N mu_N) Y_nt(omega) / Y_nn(omega).

The first term is the falling-friction (negative damping) loop, the second
the normal/tangential coupling of De Beer. Unstable pulsations: Im H = 0
and Re H > 1 (Nyquist; De Beer section 2.4).

Lightly damped wheel modes (zeta down to 1e-5) make H vary over a fraction
of a hertz, so the crossings are found on a grid built from the system's own
poles and antiresonances (dense, sinh-spaced around each one, resolving
the half-power width) plus a logarithmic background grid, refined where the
Nyquist contour turns quickly, then polished by a vectorised bracketing
root finder (Illinois regula falsi) on Im H. A coarse uniform grid is never
relied upon.
"""
from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from squeal_ros.model.mobility import ContactSystem, N, T, closed_contact
from squeal_ros.validation import MAX_SPEED_M_S, ParameterError, check_real


@dataclass(frozen=True)
class OperatingPoint:
    """Steady state of the sliding contact.

    Attributes:
        speed_m_s: rolling speed V, m/s (> 0).
        creepage: steady lateral creepage s0 (= angle of attack alpha, rad), > 0.
        normal_load_n: static normal load N, N (> 0).
        lateral_offset_m: lateral contact offset x on the wheel, m.
    """

    speed_m_s: float
    creepage: float
    normal_load_n: float
    lateral_offset_m: float = 0.0

    def __post_init__(self) -> None:
        check_real('operating_point.speed_m_s', self.speed_m_s, 0.0, MAX_SPEED_M_S, lo_open=True, unit='m/s')
        check_real('operating_point.creepage', self.creepage, 0.0, 0.5, lo_open=True)
        check_real('operating_point.normal_load_n', self.normal_load_n, 0.0, 1e6, lo_open=True, unit='N')
        check_real('operating_point.lateral_offset_m', self.lateral_offset_m, -0.1, 0.1, unit='m')


@dataclass(frozen=True)
class LinearisedFriction:
    """Friction and its derivatives at the operating point.

    mu: coefficient mu(alpha, N); mu_s: d mu / d s; mu_n: d mu / d F_n, 1/N.
    """

    mu: float
    mu_s: float
    mu_n: float

    def falling_gain(self, op: OperatingPoint) -> float:
        """-(N / V) mu_s, N s/m: the gain of the falling-friction loop."""
        return -op.normal_load_n / op.speed_m_s * self.mu_s

    def coupling_gain(self, op: OperatingPoint) -> float:
        """-(mu + N mu_N): the gain of the normal/tangential coupling loop."""
        return -(self.mu + op.normal_load_n * self.mu_n)


def linearise(friction, op: OperatingPoint) -> LinearisedFriction:
    """Evaluate a friction law's mu, d mu/ds and d mu/dN at ``op``."""
    v = friction.evaluate(op.creepage, op.normal_load_n, op.speed_m_s)
    return LinearisedFriction(float(v.mu), float(v.dmu_ds), float(v.dmu_dn))


def loop_gain_from_components(ynn: NDArray, ynt: NDArray, ytt: NDArray, lin: LinearisedFriction,
                              op: OperatingPoint) -> NDArray[np.complex128]:
    """H(omega) from the total mobilities Y_nn, Y_nt = Y_tn, Y_tt (Chiello 2022 eq. 5).

    H = -(N/V) mu_s (Y_tt - Y_tn Y_nt / Y_nn) - (mu + N mu_N) Y_nt / Y_nn; the one place the
    loop gain is formed.
    """
    y_eq, r = closed_contact(ynn, ynt, ytt)
    return np.asarray(lin.falling_gain(op) * y_eq + lin.coupling_gain(op) * r, dtype=np.complex128)


def loop_gain_from_mobility(y: NDArray[np.complex128], lin: LinearisedFriction,
                            op: OperatingPoint) -> NDArray[np.complex128]:
    """H(omega) from a total mobility matrix Y (..., 2, 2) in the (n, t) frame."""
    return loop_gain_from_components(y[..., N, N], y[..., N, T], y[..., T, T], lin, op)


def loop_gain(system: ContactSystem, friction, op: OperatingPoint, omega: ArrayLike) -> NDArray[np.complex128]:
    """Closed-loop transfer function H(omega) (Chiello 2022 eq. 5), dimensionless."""
    return _loop_gain_fn(system, linearise(friction, op), op)(np.asarray(omega))


def _loop_gain_fn(system: ContactSystem, lin: LinearisedFriction, op: OperatingPoint) -> Callable[[NDArray], NDArray]:
    def evaluate(w: NDArray) -> NDArray:
        return loop_gain_from_components(*system.components(w), lin, op)
    return evaluate


@dataclass(frozen=True)
class Crossing:
    """A crossing of the real axis by the Nyquist contour (Im H = 0).

    Attributes:
        frequency_hz: frequency of the crossing, Hz.
        loop_gain: Re H at the crossing (> 1: unstable).
        growth_rate_per_s: estimated growth rate of the closed-loop pole near
            the crossing, 1/s (> 0: the oscillation grows; amplitude ~ e^{sigma t}).
        mode: label of the wheel mode that dominates Y_tt there, e.g. '(4,0)',
            or 'track' when no wheel mode dominates.
        mode_index: index of that mode in the wheel's mode list, or -1.
    """

    frequency_hz: float
    loop_gain: float
    growth_rate_per_s: float
    mode: str
    mode_index: int

    @property
    def unstable(self) -> bool:
        """Nyquist criterion: Re H > 1 where Im H = 0."""
        return self.loop_gain > 1.0

    @property
    def omega(self) -> float:
        """Pulsation of the crossing, rad/s."""
        return 2.0 * math.pi * self.frequency_hz


@dataclass(frozen=True)
class StabilityResult:
    """All crossings of one operating point, with the linearised friction used."""

    crossings: tuple[Crossing, ...]
    friction: LinearisedFriction
    operating_point: OperatingPoint
    grid_size: int
    contour_omega: NDArray | None = field(default=None, repr=False, compare=False)  # rad/s, the sampled contour
    contour: NDArray | None = field(default=None, repr=False, compare=False)        # H on contour_omega

    @property
    def unstable(self) -> tuple[Crossing, ...]:
        """The unstable crossings, highest loop gain first."""
        return tuple(sorted((c for c in self.crossings if c.unstable), key=lambda c: -c.loop_gain))

    @property
    def is_stable(self) -> bool:
        return not any(c.unstable for c in self.crossings)

    @property
    def max_loop_gain(self) -> float:
        """Largest Re H over all crossings (0 if there is none)."""
        return max((c.loop_gain for c in self.crossings), default=0.0)


# ----------------------------------------------------------------------------
# Frequency grid built from the system's own resonances

_BACKGROUND_POINTS = 200
_LOCAL_POINTS = 25
_LOCAL_RESOLUTION = 0.15   # grid step at a resonance, in half-power half-widths
_LOCAL_SPAN = 0.03         # relative span covered on each side of a resonance
_MIN_ZETA = 1e-7
_GROWTH_MIN_GAIN = 0.3  # Re H above which a crossing gets a growth-rate estimate


def _local_grid(omega_c: NDArray, zeta: NDArray, w_min: float, w_max: float) -> NDArray:
    """Sinh-spaced pulsations around each resonance: fine at the peak, coarse far out."""
    omega_c = np.asarray(omega_c, float)
    zeta = np.maximum(np.asarray(zeta, float), _MIN_ZETA)
    half = (_LOCAL_POINTS - 1) // 2
    span = _LOCAL_SPAN / zeta  # in half-widths
    t_max = np.arcsinh(span / _LOCAL_RESOLUTION)
    t = np.linspace(-1.0, 1.0, 2 * half + 1)[None, :] * t_max[:, None]
    u = _LOCAL_RESOLUTION * np.sinh(t)
    w = omega_c[:, None] * (1.0 + zeta[:, None] * u)
    w = w.ravel()
    return w[(w > w_min) & (w < w_max)]


def _normal_antiresonances(system: ContactSystem, w_min: float, w_max: float) -> tuple[NDArray, NDArray]:
    """Antiresonances of Y_nn (poles of Y_eq and of Y_nt/Y_nn) and their damping.

    Between two consecutive wheel poles the undamped reactance Im Y_nn rises
    from -inf to +inf (Foster's reactance theorem), so each interval holds a
    zero, bracketed and found by bisection on the undamped mobility. The
    zero's half-power width follows from the damped Y_nn there:
    d omega = Re Y_nn / (d Im Y_nn / d omega).
    """
    wheel = system.wheel
    wk = wheel.omegas
    order = np.argsort(wk)
    wk = wk[order]
    phi_nt = system.wheel_mode_shapes_nt()[:, order]
    pn2 = phi_nt[N] ** 2
    keep = pn2 > 1e-30
    if not np.any(keep):
        return np.empty(0), np.empty(0)
    wk, pn2 = wk[keep], pn2[keep]
    # Intervals between consecutive poles, and above the last one, where a
    # contact spring (reactance + omega / k_H) eventually overtakes the
    # mass-like wheel: the coupled wheel-on-contact-spring mode.
    lo = wk * (1 + 1e-12)
    hi = np.append(wk[1:] * (1 - 1e-12), max(10.0 * w_max, 10.0 * wk[-1]))

    # Rail and contact reactances vary slowly: interpolate them in log frequency.
    w_tab = np.geomspace(lo.min(), hi.max(), 200)
    x_tab = system.track_components(w_tab)[0].imag
    log_tab = np.log(w_tab)

    def reactance(w: NDArray) -> NDArray:
        modal = (w[:, None] * pn2 / (wk**2 - w[:, None] ** 2)).sum(axis=1)
        x = modal + np.interp(np.log(w), log_tab, x_tab)
        # Times (w^2 - w_lo^2)(w_hi^2 - w^2) of the poles around w: the same zeros and signs
        # inside each interval, but finite at its ends, so regula falsi converges in a few steps.
        j = np.searchsorted(wk, w)
        w_lo = wk[np.clip(j - 1, 0, wk.size - 1)]
        w_hi = np.where(j < wk.size, wk[np.clip(j, 0, wk.size - 1)], np.inf)
        upper = np.where(np.isfinite(w_hi), (w_hi**2 - w**2) / np.where(np.isfinite(w_hi), w_hi**2, 1.0), 1.0)
        return x * (w**2 - w_lo**2) / w**2 * upper

    f_lo, f_hi = reactance(lo), reactance(hi)
    bracketed = (f_lo < 0) & (f_hi > 0)
    if not np.any(bracketed):
        return np.empty(0), np.empty(0)
    lo, hi, f_lo, f_hi = lo[bracketed], hi[bracketed], f_lo[bracketed], f_hi[bracketed]
    # 1e-8 relative is well inside the narrowest half-power width (zeta >= 1e-5: 1e-5 relative)
    # and inside the grid's step at a resonance (0.15 half-width).
    wz = _illinois(lo, hi, f_lo, f_hi, reactance, iterations=30, rtol=1e-8)
    wz = wz[(wz > w_min) & (wz < w_max)]
    if wz.size == 0:
        return wz, wz
    h = wz * 1e-7
    n = wz.size
    ynn = system.components(np.concatenate([wz, wz + h, wz - h]))[0]
    y0 = ynn[:n]
    slope = (ynn[n:2 * n].imag - ynn[2 * n:].imag) / (2 * h)
    with np.errstate(divide='ignore', invalid='ignore'):
        zeta = np.abs(y0.real / (slope * wz))
    zeta = np.where(np.isfinite(zeta), zeta, 1e-3)
    return wz, np.clip(zeta, _MIN_ZETA, 0.2)


def analysis_grid(system: ContactSystem, f_min_hz: float, f_max_hz: float) -> NDArray[np.float64]:
    """Pulsations (rad/s, sorted) on which H is sampled before root finding."""
    w_min, w_max = 2 * math.pi * f_min_hz, 2 * math.pi * f_max_hz
    parts = [np.geomspace(w_min, w_max, _BACKGROUND_POINTS)]
    wheel = system.wheel
    parts.append(_local_grid(wheel.omegas, wheel.damping_ratios, w_min, w_max))
    wz, zz = _normal_antiresonances(system, w_min, w_max)
    if wz.size:
        parts.append(_local_grid(wz, zz, w_min, w_max))
    return np.unique(np.concatenate(parts))


def _refine(grid: NDArray, h: NDArray, evaluate: Callable[[NDArray], NDArray], passes: int = 4,
            max_turn_rad: float = 0.35) -> tuple[NDArray, NDArray]:
    """Bisect grid intervals where the contour turns or stretches too quickly."""
    for _ in range(passes):
        dphi = np.abs(np.angle(h[1:] / np.where(h[:-1] == 0, 1e-300, h[:-1])))
        ratio = np.abs(np.log(np.abs(h[1:]) + 1e-300) - np.log(np.abs(h[:-1]) + 1e-300))
        bad = (dphi > max_turn_rad) | (ratio > 0.5)
        if not np.any(bad):
            break
        mid = 0.5 * (grid[:-1][bad] + grid[1:][bad])
        hm = evaluate(mid)
        grid = np.concatenate([grid, mid])
        h = np.concatenate([h, hm])
        order = np.argsort(grid)
        grid, h = grid[order], h[order]
    return grid, h


def _illinois(a: NDArray, b: NDArray, fa: NDArray, fb: NDArray, f: Callable[[NDArray], NDArray],
              iterations: int = 40, rtol: float = 1e-13) -> NDArray:
    """Vectorised Illinois regula falsi on brackets [a, b] with f(a) f(b) < 0.

    Only the brackets that have not converged are evaluated at each step.
    """
    a, b, fa, fb = (np.array(x, dtype=float) for x in (a, b, fa, fb))
    side = np.zeros(a.shape, int)
    c = 0.5 * (a + b)
    active = np.arange(a.size)
    for _ in range(iterations):
        if active.size == 0:
            break
        aa, bb, ffa, ffb = a[active], b[active], fa[active], fb[active]
        cc = (aa * ffb - bb * ffa) / (ffb - ffa)
        cc = np.where(np.isfinite(cc), cc, 0.5 * (aa + bb))
        fc = f(cc)
        left = np.sign(fc) == np.sign(ffa)
        sd = side[active]
        # Where f(c) has the sign of f(a), c replaces a; halve the stale end's value
        # when the same end is kept twice (Illinois modification).
        ffb = np.where(left & (sd == 1), ffb / 2, ffb)
        ffa = np.where(~left & (sd == -1), ffa / 2, ffa)
        a[active] = np.where(left, cc, aa)
        fa[active] = np.where(left, fc, ffa)
        b[active] = np.where(left, bb, cc)
        fb[active] = np.where(left, ffb, fc)
        side[active] = np.where(left, 1, -1)
        done = (np.abs(cc - c[active]) <= rtol * np.abs(cc)) | (fc == 0)
        c[active] = cc
        active = active[~done]
    return c


def find_crossings(
    system: ContactSystem,
    friction,
    op: OperatingPoint,
    f_min_hz: float = 20.0,
    f_max_hz: float = 10000.0,
    growth_rates: bool = True,
) -> StabilityResult:
    """All Nyquist crossings Im H = 0 between ``f_min_hz`` and ``f_max_hz``.

    Args:
        system: wheel, rail and contact springs (its lateral offset is used).
        friction: friction law with ``evaluate(s, N, V)``.
        op: operating point (speed, creepage, load).
        f_min_hz, f_max_hz: analysis band, Hz.
        growth_rates: estimate the growth rate of each crossing (skip for maps).

    Returns:
        A :class:`StabilityResult`; its ``unstable`` crossings are the
        candidate squeal pulsations, with growth-rate estimates and mode labels.
    """
    check_real('analysis.f_min_hz', f_min_hz, 0.0, lo_open=True, unit='Hz')
    check_real('analysis.f_max_hz', f_max_hz, f_min_hz, 1e5, lo_open=True, unit='Hz')
    if system.lateral_offset_m != op.lateral_offset_m:
        system = replace(system, lateral_offset_m=op.lateral_offset_m)
    lin = linearise(friction, op)
    evaluate = _loop_gain_fn(system, lin, op)

    grid = analysis_grid(system, f_min_hz, f_max_hz)
    h = evaluate(grid)
    grid, h = _refine(grid, h, evaluate)
    im = h.imag
    sign_change = np.nonzero(np.sign(im[:-1]) * np.sign(im[1:]) < 0)[0]
    exact = np.nonzero(im == 0)[0]
    if sign_change.size:
        a, b = grid[sign_change], grid[sign_change + 1]
        # Full analyses polish the crossings to 1e-12; maps (no growth rates) need only Re H, which
        # varies slowly along the real-axis crossing: 1e-9 suffices there.
        roots = _illinois(a, b, im[sign_change], im[sign_change + 1], lambda w: evaluate(w).imag,
                          rtol=1e-12 if growth_rates else 1e-9)
    else:
        roots = np.empty(0)
    roots = np.sort(np.concatenate([roots, grid[exact]]))
    if roots.size > 1:  # two brackets may converge on one root
        roots = roots[np.concatenate([[True], np.diff(roots) > 1e-9 * roots[1:]])]
    crossings = _describe(system, lin, op, roots, evaluate, growth_rates)
    return StabilityResult(crossings=crossings, friction=lin, operating_point=op, grid_size=grid.size,
                           contour_omega=grid, contour=h)


def _growth_rates(roots: NDArray, evaluate: Callable[[NDArray], NDArray], iterations: int = 10) -> NDArray:
    """Growth rate -Im(omega_p) of the closed-loop pole near each crossing, 1/s.

    The closed-loop poles solve H(omega) = 1 in the complex omega plane (H is
    analytic: wheel, rail and contact mobilities continue to complex
    pulsations). Newton's method on 1/H - 1, started at the crossing, is
    exact in one step for an isolated mode, where 1/H is linear in omega
    (review eq. 2.5: sigma = omega0 (zeta_lim - zeta)). A pole that does not
    converge within 20 % of the crossing frequency gives NaN.
    """
    w = roots.astype(complex)
    last = np.full(w.shape, np.inf)
    active = np.arange(w.size)
    with np.errstate(divide='ignore', invalid='ignore', over='ignore'):
        for _ in range(iterations):
            if active.size == 0:
                break
            wa = w[active]
            n = wa.size
            dw = np.abs(wa) * 1e-8
            hh = evaluate(np.concatenate([wa, wa + dw, wa - dw]))
            h, dh = hh[:n], (hh[n:2 * n] - hh[2 * n:]) / (2 * dw)
            step = (1.0 / h - 1.0) / (-dh / h**2)
            step = np.where(np.isfinite(step), step, 0.0)
            # Damped Newton: a step is limited to 2 % of |omega| so that the
            # iteration stays on this resonance's branch of the contour.
            big = np.abs(step) > 0.02 * np.abs(wa)
            step = np.where(big, step * (0.02 * np.abs(wa) / np.maximum(np.abs(step), 1e-300)), step)
            w[active] = wa - step
            last[active] = np.abs(step)
            active = active[np.abs(step) > 1e-9 * np.abs(wa)]
        ok = np.isfinite(w) & (np.abs(w - roots) < 0.2 * roots) & (last <= 1e-6 * np.abs(w))
        # Both crossings of one resonance circle lead to the same pole: it belongs
        # to the crossing with the larger loop gain (the other is not a pole's own).
        gain = evaluate(roots).real
        for i in range(w.size):
            same = ok & (np.abs(w - w[i]) <= 1e-6 * np.abs(w[i]))
            if ok[i] and np.count_nonzero(same) > 1 and gain[i] < gain[same].max():
                ok[i] = False
    return np.where(ok, -w.imag, np.nan)


def _describe(system: ContactSystem, lin: LinearisedFriction, op: OperatingPoint, roots: NDArray,
              evaluate: Callable[[NDArray], NDArray], growth_rates: bool = True) -> tuple[Crossing, ...]:
    if roots.size == 0:
        return ()
    # One evaluation of the components gives both H and the tangential mobility of the labels.
    ynn, ynt, ytt = system.components(roots)
    h0 = loop_gain_from_components(ynn, ynt, ytt, lin, op)
    growth = np.full(roots.shape, np.nan)
    # Only crossings near or beyond +1 own a nearby closed-loop pole worth a
    # growth rate; the far side of each resonance circle (Re H << 1) does not.
    near = h0.real > _GROWTH_MIN_GAIN
    if growth_rates and np.any(near):
        growth[near] = _growth_rates(roots[near], evaluate)
    # Mode label: the wheel mode contributing most to the tangential mobility.
    phi = system.wheel_mode_shapes_nt()
    d = system.wheel.modal_factor(roots)
    contrib = np.abs(d * phi[T] ** 2)
    y_other = np.abs(ytt - (d * phi[T] ** 2).sum(axis=-1))
    best = np.argmax(contrib, axis=-1)
    out = []
    for i, w in enumerate(roots):
        k = int(best[i])
        dominant = contrib[i, k] >= 0.5 * y_other[i]
        label = system.wheel.modes[k].label if dominant else 'track'
        out.append(Crossing(frequency_hz=float(w / (2 * math.pi)), loop_gain=float(h0[i].real),
                            growth_rate_per_s=float(growth[i]), mode=label, mode_index=k if dominant else -1))
    return tuple(out)


# ----------------------------------------------------------------------------
# Stability maps

@dataclass(frozen=True)
class StabilityMap:
    """Maximum loop gain and number of unstable crossings over a parameter grid.

    Attributes:
        axes: parameter names, one or two.
        values: the grid values of each axis.
        max_loop_gain: largest Re H at a crossing, shape of the grid.
        n_unstable: number of unstable crossings, shape of the grid.
        max_growth_rate_per_s: largest growth rate of an unstable crossing (0 if none).
        dominant_frequency_hz: frequency of the crossing with the largest growth rate (NaN if stable).
    """

    axes: tuple[str, ...]
    values: tuple[NDArray, ...]
    max_loop_gain: NDArray
    n_unstable: NDArray
    max_growth_rate_per_s: NDArray
    dominant_frequency_hz: NDArray

    @property
    def unstable(self) -> NDArray[np.bool_]:
        return self.n_unstable > 0


def stability_map(
    build: Callable[..., tuple[ContactSystem, object, OperatingPoint]],
    axes: dict[str, Sequence[float]],
    f_min_hz: float = 20.0,
    f_max_hz: float = 10000.0,
    growth_rates: bool = True,
) -> StabilityMap:
    """Scan one or two parameters and run :func:`find_crossings` at each point.

    Args:
        build: called with keyword arguments named as ``axes`` (one value each)
            and returning ``(system, friction, operating_point)``; e.g. a
            function of ``lateral_offset_m`` and ``damping_ratio``.
        axes: one or two parameter names with their values.
        growth_rates: estimate growth rates (the dominant crossing is then the
            fastest-growing one; without, the one of highest loop gain).
    """
    if not 1 <= len(axes) <= 2:
        raise ParameterError('stability_map.axes', list(axes), 'one or two parameters')
    names = tuple(axes)
    values = tuple(np.asarray(axes[n], float) for n in names)
    shape = tuple(v.size for v in values)
    gain = np.zeros(shape)
    count = np.zeros(shape, int)
    growth = np.zeros(shape)
    dom = np.full(shape, np.nan)
    for idx in np.ndindex(*shape):
        kwargs = {n: float(values[i][idx[i]]) for i, n in enumerate(names)}
        system, friction, op = build(**kwargs)
        res = find_crossings(system, friction, op, f_min_hz, f_max_hz, growth_rates)
        gain[idx] = res.max_loop_gain
        uns = res.unstable
        count[idx] = len(uns)
        if uns:
            key = (lambda c: c.growth_rate_per_s) if growth_rates else (lambda c: c.loop_gain)
            best = max(uns, key=key)
            growth[idx] = max(best.growth_rate_per_s, 0.0) if growth_rates else np.nan
            dom[idx] = best.frequency_hz
    return StabilityMap(names, values, gain, count, growth, dom)
