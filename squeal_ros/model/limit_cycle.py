"""Mono-harmonic limit cycles of the squealing contact and their harmonics.

Chiello et al. 2022 (sections 2.4-2.6) and doc/model.md ("Mono-harmonic limit
cycle"). At an unstable pulsation omega of the Nyquist analysis the sliding
velocity is assumed to be one harmonic,

    dv_t(t) = A cos(omega t),   A > 0 (m/s),

so that the linear structures (wheel + rail + contact springs, closed
contact) carry the forces on the rail (complex amplitudes, e^{i omega t})

    f_t = -A / Y_eq,   f_n = -(Y_nt / Y_nn) f_t = (Y_nt / (Y_nn Y_eq)) A,

and the instantaneous normal load and creepage are

    F_n(t) = max(0, N + Re(f_n e^{i omega t}))     (loss of contact clipped),
    s(t)   = alpha + dv_t(t) / V.

The mean power the structures dissipate and the mean power the nonlinear
friction force F(t) = mu(s(t), F_n(t)) F_n(t) (on the rail) injects are
(Chiello eqs 6 and 8):

    W_dis(A) = (A^2 / 2) Re(1 / Y_eq),
    W_inj(A) = -(1/T) int_0^T dv_t(t) F(t) dt = -(A / 2) Re(F_1),

F_1 the fundamental of F. The structures receive -f across the contact, so
the power flowing into them is -<f . dv>; the friction force's share of it
is W_inj. Linearising F about (alpha, N) gives
W_inj - W_dis = (A^2 / 2) Re((H - 1) / Y_eq), H the Nyquist loop gain
(:mod:`.stability`), so at a crossing (Im H = 0) and small A the sign of
W_inj - W_dis is the sign of Re H - 1 (doc/model.md check 4; Chiello
section 2.4: passivity gives Re(1 / Y_eq) > 0).

The cycle amplitude is a stable root of W_inj(A) = W_dis(A) (Chiello
eq. 9): W_inj - W_dis falls through zero as A grows, so a larger cycle
loses energy and a smaller one gains it. The search scans A on a
logarithmic grid from 1e-6 m/s to A_max, then refines the first stable
root reachable from small amplitude (the cycle that grows out of the linear
instability) with a bracketing root finder; the number of further stable
roots on the grid is reported. All crossings of one operating point are
solved together, vectorised over crossings, amplitudes and the time samples
of one period. The period integral is the trapezoid rule on ``n_time``
equally spaced samples (an FFT): spectrally accurate for smooth laws (64
samples give A to 1e-6 on the metro case), second order across the kinks of
contact loss, sliding reversal or a piecewise law (raise ``n_time`` there).
Against the time-domain reference (:mod:`.time_domain`, doc/model.md check 2)
A agrees within 0.1-3.5 % for zeta <= 0.6 zeta_lim on the review's creep
curve, a SHE law and the two-disk rig's Polach curve.

Harmonics: the Fourier series of F(t) over the cycle gives the friction
force at k omega (k = 2..5; harmonics as in the two-disk rig paper,
section 4.2, and De Beer 2003). Each is applied to the linear structure as a
forced response with the contact closed: f_n,k = -(Y_nt / Y_nn)(k omega) f_t,k,
the wheel receiving -f_k. Modal velocity amplitudes of the wheel (input of the
radiation model, :mod:`.radiation`), with D_k the modal factor of
:meth:`ModalWheel.modal_factor` and phi_k the mode shape at the contact in
(n, t):

    q_dot_k = D_k(omega) phi_k . (-f),   v_W = sum_k phi_k q_dot_k.

Limits of the method: the frequency is the crossing's, fixed (the
reactive part of the balance, Im(F_1 + A / Y_eq), is the frequency error it
ignores; it is reported as the mismatch between ``friction_force_n`` and
``tangential_force_n``); the slip keeps one harmonic even where the contact
opens or the sliding reverses; the harmonics do not feed back on the
fundamental. No ROS imports.
"""
from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, replace
from functools import lru_cache

import numpy as np
from numpy.typing import ArrayLike, NDArray

from squeal_ros.model.mobility import ContactSystem, closed_contact
from squeal_ros.model.stability import Crossing, OperatingPoint, StabilityResult
from squeal_ros.validation import ParameterError, check_int, check_real

#: Harmonic orders reported above each fundamental.
HARMONIC_ORDERS = (2, 3, 4, 5)
#: Smallest amplitude of the scan, m/s.
A_MIN_M_S = 1e-6


@dataclass(frozen=True, eq=False)
class Harmonic:
    """Response at k times a squeal frequency, forced by the friction force's harmonic.

    Attributes:
        order: k (2..5).
        frequency_hz: k times the fundamental frequency, Hz.
        fundamental_frequency_hz: frequency of the cycle it belongs to, Hz.
        fundamental_mode: mode label of that cycle.
        force_t_n: complex amplitude of the tangential friction force on the rail at k omega, N.
        force_n_n: complex amplitude of the normal force on the rail, -(Y_nt/Y_nn)(k omega) f_t,k, N.
        slip_velocity_m_s: complex sliding velocity -Y_eq(k omega) f_t,k, m/s.
        wheel_velocity_nt: complex wheel velocity at the contact, (n, t), m/s, shape (2,).
        modal_velocities: complex modal velocities q_dot of every wheel mode, m sqrt(kg)/s, shape (K,).
    """

    order: int
    frequency_hz: float
    fundamental_frequency_hz: float
    fundamental_mode: str
    force_t_n: complex
    force_n_n: complex
    slip_velocity_m_s: complex
    wheel_velocity_nt: NDArray[np.complex128] = field(repr=False)
    modal_velocities: NDArray[np.complex128] = field(repr=False)


@dataclass(frozen=True, eq=False)
class LimitCycle:
    """Mono-harmonic limit cycle at one unstable pulsation.

    Complex amplitudes use e^{i omega t} with the sliding velocity real:
    dv_t(t) = A cos(omega t). Forces act on the rail (the wheel receives
    their opposite). Where no cycle exists, ``exists`` is False, ``reason``
    says why, the amplitude and every response are zero and there are no
    harmonics.

    Attributes:
        frequency_hz, omega: frequency (Hz) and pulsation (rad/s) of the cycle.
        mode: wheel mode label of the crossing ('' when an omega was given).
        loop_gain: Re H at the crossing (NaN when an omega was given).
        exists: True if a stable power balance was found.
        reason: why there is no cycle ('' if there is one).
        slip_velocity_m_s: A, amplitude of the sliding velocity, m/s.
        tangential_force_n: f_t = -A / Y_eq, N (complex).
        normal_force_n: dynamic normal force f_n = -(Y_nt/Y_nn) f_t, N (complex).
        friction_force_n: fundamental of the nonlinear friction force F(t), N
            (complex); its real part equals that of f_t at the balance.
        normal_load_min_n, normal_load_max_n: extremes of F_n(t) over the cycle, N (clipped at 0).
        contact_loss_fraction: fraction of the period with F_n = 0.
        creepage_min, creepage_max: extremes of s(t) = alpha + dv_t / V.
        power_w: mean power dissipated by the structures, W_dis(A), W (= W_inj at a balance).
        power_excess_w: W_inj - W_dis at A, W (0 at a balance, up to the root tolerance).
        wheel_velocity_nt: complex wheel velocity at the contact (n, t), m/s, shape (2,).
        modal_velocities: complex modal velocities of every wheel mode, m sqrt(kg)/s, shape (K,).
        harmonics: responses at 2..5 omega.
        other_stable_roots: number of further stable roots of the balance
            found on the scan above the reported one (or, when the steady
            sliding is linearly stable, stable roots that small
            perturbations cannot reach).
        a_max_m_s: upper end of the amplitude search, m/s.
    """

    frequency_hz: float
    omega: float
    mode: str
    loop_gain: float
    exists: bool
    reason: str
    slip_velocity_m_s: float
    tangential_force_n: complex
    normal_force_n: complex
    friction_force_n: complex
    normal_load_min_n: float
    normal_load_max_n: float
    contact_loss_fraction: float
    creepage_min: float
    creepage_max: float
    power_w: float
    power_excess_w: float
    wheel_velocity_nt: NDArray[np.complex128] = field(repr=False)
    modal_velocities: NDArray[np.complex128] = field(repr=False)
    harmonics: tuple[Harmonic, ...] = field(repr=False)
    other_stable_roots: int
    a_max_m_s: float

    @property
    def contact_lost(self) -> bool:
        """True if the normal load reaches zero during the cycle."""
        return self.contact_loss_fraction > 0.0

    @property
    def sliding_reverses(self) -> bool:
        """True if the creepage changes sign during the cycle (s(t) < 0 somewhere)."""
        return self.exists and self.creepage_min < 0.0


# ----------------------------------------------------------------------------
# Power balance, vectorised over crossings, amplitudes and time samples

@dataclass(frozen=True)
class _Loop:
    """Mobility terms of the balance at M pulsations (arrays of shape (M,))."""

    omega: NDArray[np.float64]
    y_eq: NDArray[np.complex128]
    coupling: NDArray[np.complex128]     # Y_nt / Y_nn

    @property
    def normal_per_slip(self) -> NDArray[np.complex128]:
        """f_n / A = Y_nt / (Y_nn Y_eq), N s/m."""
        return self.coupling / self.y_eq

    @property
    def conductance(self) -> NDArray[np.float64]:
        """Re(1 / Y_eq), N s/m (>= 0 for passive structures)."""
        return (1.0 / self.y_eq).real


def _loop(system: ContactSystem, omega: NDArray[np.float64]) -> _Loop:
    y_eq, r = closed_contact(*system.components(omega))
    return _Loop(omega, y_eq, r)


@lru_cache(maxsize=8)
def _phases(n_time: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """cos and sin of omega t at n_time equally spaced samples of one period (read-only)."""
    theta = 2.0 * math.pi * np.arange(n_time) / n_time
    cos, sin = np.cos(theta), np.sin(theta)
    cos.flags.writeable = sin.flags.writeable = False
    return cos, sin


@dataclass(frozen=True)
class _Cycle:
    """Time histories over one period for arrays of amplitudes, shape (..., n_time)."""

    normal_raw: NDArray[np.float64]    # N + Re(f_n e^{i theta}), before clipping
    creepage: NDArray[np.float64]
    force: NDArray[np.float64]         # mu(s, F_n) F_n - T

    def spectrum(self) -> NDArray[np.complex128]:
        """Complex amplitudes of the friction force at k omega, k = 0..n/2 (index k)."""
        return np.fft.rfft(self.force, axis=-1) * (2.0 / self.force.shape[-1])


def _steady_force(friction, op: OperatingPoint) -> float:
    """T = mu(alpha, N) N, N."""
    return float(friction.evaluate(op.creepage, op.normal_load_n, op.speed_m_s).mu) * op.normal_load_n


def _cycle(loop_coupling: NDArray[np.complex128], friction, op: OperatingPoint, amplitudes: NDArray,
           n_time: int, steady: float) -> _Cycle:
    """F(t) - T over one period; ``loop_coupling`` (M,), ``amplitudes`` (M,) or (M, nA)."""
    cos, sin = _phases(n_time)
    a = np.asarray(amplitudes, dtype=float)[..., None]
    c = np.asarray(loop_coupling).reshape(np.shape(loop_coupling) + (1,) * np.ndim(amplitudes))
    fn_raw = op.normal_load_n + a * (c.real * cos - c.imag * sin)
    fn = np.maximum(fn_raw, 0.0)
    s = op.creepage + a * cos / op.speed_m_s
    mu = friction.evaluate(s, fn, op.speed_m_s).mu
    # The steady force T does no work over a period; removing it keeps the
    # small-amplitude balance free of round-off.
    return _Cycle(fn_raw, s, mu * fn - steady)


def _excess(loop: _Loop, friction, op: OperatingPoint, amplitudes: NDArray, n_time: int, steady: float
            ) -> NDArray:
    """(W_inj - W_dis) / A^2 for amplitudes of shape (M, nA), W/(m/s)^2."""
    cyc = _cycle(loop.normal_per_slip, friction, op, amplitudes, n_time, steady)
    f1 = cyc.spectrum()[..., 1]
    a = np.asarray(amplitudes, dtype=float)
    return -0.5 * f1.real / a - 0.5 * loop.conductance.reshape(loop.conductance.shape + (1,) * (a.ndim - 1))


def _check_inputs(op: OperatingPoint, n_time: int) -> int:
    if not isinstance(op, OperatingPoint):
        raise ParameterError('operating_point', op, 'an OperatingPoint')
    n = check_int('limit_cycle.n_time', n_time, 16, 1 << 16)
    return n


def power_balance(
    system: ContactSystem,
    friction,
    op: OperatingPoint,
    omega: float,
    amplitudes: ArrayLike,
    n_time: int = 64,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Injected and dissipated mean powers of a mono-harmonic cycle (Chiello eqs 6, 8).

    Args:
        system: wheel, rail and contact springs (its lateral offset is replaced
            by the operating point's, as in :func:`.stability.find_crossings`).
        friction: friction law with ``evaluate(s, N, V)``.
        op: operating point (alpha, N, V).
        omega: pulsation of the cycle, rad/s.
        amplitudes: sliding-velocity amplitudes A >= 0, m/s, any shape.
        n_time: samples per period for the time integral.

    Returns:
        (W_inj, W_dis), W, each of the shape of ``amplitudes``.
    """
    n = _check_inputs(op, n_time)
    w = check_real('limit_cycle.omega', omega, 0.0, lo_open=True, unit='rad/s')
    a = np.asarray(amplitudes, dtype=float)
    if not np.all(np.isfinite(a)) or np.any(a < 0):
        raise ParameterError('limit_cycle.amplitudes', amplitudes, 'finite amplitudes >= 0 m/s')
    system = _at_offset(system, op)
    loop = _loop(system, np.array([w]))
    flat = a.reshape(1, -1)
    cyc = _cycle(loop.normal_per_slip, friction, op, flat, n, _steady_force(friction, op))
    w_inj = (-0.5 * flat * cyc.spectrum()[..., 1].real).reshape(a.shape)
    w_dis = 0.5 * a**2 * float(loop.conductance[0])
    return w_inj, w_dis


def _at_offset(system: ContactSystem, op: OperatingPoint) -> ContactSystem:
    if system.lateral_offset_m != op.lateral_offset_m:
        return replace(system, lateral_offset_m=op.lateral_offset_m)
    return system


# ----------------------------------------------------------------------------
# Stable roots

def _falling_root(lo: NDArray, hi: NDArray, f_lo: NDArray, f_hi: NDArray, f, iterations: int = 60,
                  rtol: float = 1e-5) -> NDArray:
    """Vectorised safeguarded Halley iteration in log A on brackets with f_lo > 0 >= f_hi.

    Each step evaluates f at x - rtol/2, x, x + rtol/2 in one call (on these
    small arrays one friction evaluation of three amplitudes costs about as
    much as one of a single amplitude). The three values give the slope and
    the curvature for a Halley step (cubic convergence: the balance curve
    bends sharply near its root, where Newton alone converges slowly from
    one side), and, when f changes sign between the outer two, end the
    search with the root inside an interval of width rtol in log A (relative
    rtol on A: 1e-5 is far inside the accuracy of the mono-harmonic
    approximation itself, a few per cent against the time domain). Every
    sign seen shrinks the bracket; a step that leaves it, a slope that does
    not fall, or a step not at most half the one before last (the rule of
    Numerical Recipes' ``rtsafe``) is replaced by the bisection of the
    bracket, so the search always converges. The metro and single-mode cases
    converge in three steps (the Illinois method needed six).

    ``f(sel, x)`` evaluates the brackets ``sel`` (indices) at amplitudes x of
    shape (len(sel), 3); only unconverged brackets are evaluated at each step.
    """
    a, b = np.log(lo), np.log(hi)
    fa, fb = np.array(f_lo, float), np.array(f_hi, float)
    h = 0.5 * rtol
    x = _regula_falsi(a, b, fa, fb, h)
    root = x.copy()
    step_1 = np.full(a.shape, np.inf)       # |step| of the last and the one before
    step_2 = np.full(a.shape, np.inf)
    active = np.arange(a.size)
    offsets = np.array([-h, 0.0, h])
    column = np.arange(3)
    for _ in range(iterations):
        if active.size == 0:
            break
        xs = x[active, None] + offsets
        g = f(active, np.exp(xs))
        rows = np.arange(active.size)
        aa, bb, ga, gb = a[active], b[active], fa[active], fb[active]
        # The bracket keeps f(a) > 0 >= f(b): a moves to the rightmost positive point
        # inside it, b to the leftmost non-positive one.
        inside = (xs > aa[:, None]) & (xs < bb[:, None])
        positive = g > 0.0
        ia = np.where(inside & positive, column, -1).max(axis=1)
        ib = np.where(inside & ~positive, column, 3).min(axis=1)
        moved_a, moved_b = ia >= 0, ib <= 2
        ia, ib = np.maximum(ia, 0), np.minimum(ib, 2)
        aa = np.where(moved_a, xs[rows, ia], aa)
        ga = np.where(moved_a, g[rows, ia], ga)
        bb = np.where(moved_b, xs[rows, ib], bb)
        gb = np.where(moved_b, g[rows, ib], gb)
        a[active], b[active], fa[active], fb[active] = aa, bb, ga, gb
        done = (positive[:, 0] & ~positive[:, 2]) | (bb - aa <= rtol)
        if done.any():
            root[active[done]] = _regula_falsi(aa[done], bb[done], ga[done], gb[done], 0.0)
        d1 = (g[:, 2] - g[:, 0]) / (2.0 * h)
        d2 = (g[:, 2] - 2.0 * g[:, 1] + g[:, 0]) / (h * h)
        with np.errstate(divide='ignore', invalid='ignore', over='ignore'):
            newton = -g[:, 1] / d1
            denominator = 1.0 + 0.5 * newton * d2 / d1
            dx = np.where(denominator > 0.5, newton / denominator, newton)
        xa = x[active]
        new = xa + dx
        ok = ((d1 < 0.0) & np.isfinite(new) & (new > aa + h) & (new < bb - h)
              & (np.abs(dx) <= 0.5 * step_2[active]))
        nxt = np.where(ok, new, 0.5 * (aa + bb))
        step_2[active] = step_1[active]
        step_1[active] = np.abs(nxt - xa)
        x[active] = nxt
        active = active[~done]
    if active.size:
        root[active] = _regula_falsi(a[active], b[active], fa[active], fb[active], 0.0)
    return np.exp(root)


def _regula_falsi(a: NDArray, b: NDArray, fa: NDArray, fb: NDArray, margin: float) -> NDArray:
    """Secant point of the brackets [a, b], kept ``margin`` inside them (midpoint when degenerate)."""
    with np.errstate(divide='ignore', invalid='ignore'):
        c = (a * fb - b * fa) / (fb - fa)
    lo, hi = np.minimum(a, b) + margin, np.maximum(a, b) - margin
    mid = 0.5 * (a + b)
    return np.where(np.isfinite(c) & (lo < hi), np.clip(c, lo, hi), mid)


def _stable_roots(loop: _Loop, friction, op: OperatingPoint, a_max: NDArray, n_scan: int, n_time: int,
                  steady: float) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """First stable root per pulsation, whether small amplitudes grow, and root counts.

    Returns (A, found, grows, n_stable) of shape (M,): A the refined root (NaN if none).
    """
    m = loop.omega.size
    u = np.linspace(0.0, 1.0, n_scan)
    grid = A_MIN_M_S * (a_max[:, None] / A_MIN_M_S) ** u[None, :]          # (M, n_scan)
    g = _excess(loop, friction, op, grid, n_time, steady)
    pos = g > 0.0
    falls = pos[:, :-1] & ~pos[:, 1:]                                     # + -> - : stable root
    grows = pos[:, 0]
    n_stable = falls.sum(axis=1)
    first = np.where(falls.any(axis=1), np.argmax(falls, axis=1), -1)
    found = grows & (first >= 0)
    root = np.full(m, np.nan)
    if np.any(found):
        idx = np.nonzero(found)[0]
        j = first[idx]
        lo, hi = grid[idx, j], grid[idx, j + 1]
        def f(sel: NDArray, x: NDArray) -> NDArray:
            k = idx[sel]
            sub = _Loop(loop.omega[k], loop.y_eq[k], loop.coupling[k])
            return _excess(sub, friction, op, x, n_time, steady)

        root[idx] = _falling_root(lo, hi, g[idx, j], g[idx, j + 1], f)
    return root, found, grows, n_stable


# ----------------------------------------------------------------------------
# Responses

def _forced_response(system: ContactSystem, omega: NDArray, f_t: NDArray, f_n: NDArray
                     ) -> tuple[NDArray, NDArray]:
    """Wheel modal velocities (M, K) and contact velocity (M, 2) for forces f on the rail."""
    phi = system.wheel_mode_shapes_nt()                         # (2, K)
    d = system.wheel.modal_factor(omega)                        # (M, K)
    generalised = -(phi[0][None, :] * f_n[:, None] + phi[1][None, :] * f_t[:, None])
    q_dot = d * generalised
    return q_dot, q_dot @ phi.T


def _harmonics(system: ContactSystem, omega: NDArray, spectrum: NDArray, modes: Sequence[str]
               ) -> list[tuple[Harmonic, ...]]:
    """Harmonics k = 2..5 of each cycle from the friction force's Fourier series (M, n/2+1)."""
    orders = np.array(HARMONIC_ORDERS)
    m = omega.size
    if m == 0:
        return []
    wk = (omega[:, None] * orders[None, :]).ravel()
    ft = spectrum[:, orders].ravel()
    loop = _loop(system, wk)
    fn = -loop.coupling * ft
    q_dot, v_w = _forced_response(system, wk, ft, fn)
    slip = -loop.y_eq * ft
    out = []
    for i in range(m):
        items = []
        for j, k in enumerate(HARMONIC_ORDERS):
            r = i * orders.size + j
            items.append(Harmonic(order=int(k), frequency_hz=float(wk[r] / (2 * math.pi)),
                                  fundamental_frequency_hz=float(omega[i] / (2 * math.pi)),
                                  fundamental_mode=modes[i], force_t_n=complex(ft[r]), force_n_n=complex(fn[r]),
                                  slip_velocity_m_s=complex(slip[r]), wheel_velocity_nt=v_w[r],
                                  modal_velocities=q_dot[r]))
        out.append(tuple(items))
    return out


def _a_max(op: OperatingPoint, a_max_m_s: float | None) -> float:
    if a_max_m_s is None:
        return 10.0 * op.creepage * op.speed_m_s
    return check_real('limit_cycle.a_max_m_s', a_max_m_s, 10.0 * A_MIN_M_S, 1e3, unit='m/s')


def _describe(system: ContactSystem, friction, op: OperatingPoint, loop: _Loop, modes: Sequence[str],
              gains: Sequence[float], amp: NDArray, found: NDArray, reasons: Sequence[str], extras: Sequence[int],
              a_max: float, n_time: int, steady: float) -> tuple[LimitCycle, ...]:
    """LimitCycle records for amplitudes ``amp`` (0 where ``found`` is False)."""
    omega = loop.omega
    cyc = _cycle(loop.normal_per_slip, friction, op, amp, n_time, steady)
    spectrum = cyc.spectrum()
    f_t = -amp / loop.y_eq
    f_n = loop.normal_per_slip * amp
    q_dot, v_w = _forced_response(system, omega, f_t, f_n)
    harm_iter = iter(_harmonics(system, omega[found], spectrum[found], [modes[int(i)] for i in np.nonzero(found)[0]]))
    fn = np.maximum(cyc.normal_raw, 0.0)
    w_dis = 0.5 * amp**2 * loop.conductance
    w_inj = -0.5 * amp * spectrum[:, 1].real
    cycles = []
    for i in range(omega.size):
        ok = bool(found[i])
        cycles.append(LimitCycle(
            frequency_hz=float(omega[i] / (2 * math.pi)), omega=float(omega[i]), mode=modes[i],
            loop_gain=float(gains[i]), exists=ok, reason=reasons[i], slip_velocity_m_s=float(amp[i]),
            tangential_force_n=complex(f_t[i]), normal_force_n=complex(f_n[i]),
            friction_force_n=complex(spectrum[i, 1]) if ok else 0j,
            normal_load_min_n=float(fn[i].min()), normal_load_max_n=float(fn[i].max()),
            contact_loss_fraction=float(np.mean(cyc.normal_raw[i] <= 0.0)),
            creepage_min=float(cyc.creepage[i].min()), creepage_max=float(cyc.creepage[i].max()),
            power_w=float(w_dis[i]), power_excess_w=float(w_inj[i] - w_dis[i]),
            wheel_velocity_nt=v_w[i], modal_velocities=q_dot[i],
            harmonics=next(harm_iter) if ok else (), other_stable_roots=int(extras[i]), a_max_m_s=float(a_max)))
    return tuple(cycles)


def _solve(system: ContactSystem, friction, op: OperatingPoint, omega: NDArray, modes: Sequence[str],
           gains: Sequence[float], a_max_m_s: float | None, n_scan: int, n_time: int) -> tuple[LimitCycle, ...]:
    n_time = _check_inputs(op, n_time)
    n_scan = check_int('limit_cycle.n_scan', n_scan, 8, 10000)
    a_max = _a_max(op, a_max_m_s)
    system = _at_offset(system, op)
    m = omega.size
    if m == 0:
        return ()
    loop = _loop(system, omega)
    steady = _steady_force(friction, op)
    root, found, grows, n_stable = _stable_roots(loop, friction, op, np.full(m, a_max), n_scan, n_time, steady)
    reasons, extras = [], []
    for i in range(m):
        if found[i]:
            reasons.append('')
            extras.append(int(n_stable[i]) - 1)
        elif not grows[i]:
            reasons.append('linearly stable (W_inj < W_dis at small amplitude)')
            extras.append(int(n_stable[i]))
        else:
            reasons.append(f'no stable power balance below A_max = {a_max:.3g} m/s')
            extras.append(0)
    return _describe(system, friction, op, loop, modes, gains, np.where(found, root, 0.0), found, reasons, extras,
                     a_max, n_time, steady)


def cycle_at_amplitude(
    system: ContactSystem,
    friction,
    op: OperatingPoint,
    omega: float,
    amplitude_m_s: float,
    n_time: int = 64,
) -> LimitCycle:
    """The mono-harmonic cycle of a given amplitude, balanced or not (power balance plots, checks).

    Same record as :func:`solve_limit_cycle` with ``exists`` True and
    ``reason`` 'imposed amplitude'; ``power_excess_w`` = W_inj - W_dis says
    how far it is from a balance.
    """
    n = _check_inputs(op, n_time)
    w = check_real('limit_cycle.omega', omega, 0.0, lo_open=True, unit='rad/s')
    a = check_real('limit_cycle.amplitude_m_s', amplitude_m_s, 0.0, 1e3, lo_open=True, unit='m/s')
    system = _at_offset(system, op)
    loop = _loop(system, np.array([w]))
    return _describe(system, friction, op, loop, [''], [math.nan], np.array([a]), np.array([True]),
                     ['imposed amplitude (not a power balance)'], [0], math.nan, n,
                     _steady_force(friction, op))[0]


def solve_limit_cycle(
    system: ContactSystem,
    friction,
    op: OperatingPoint,
    crossing_or_omega: Crossing | float,
    *,
    a_max_m_s: float | None = None,
    n_scan: int = 16,
    n_time: int = 64,
) -> LimitCycle:
    """Mono-harmonic limit cycle at one pulsation (Chiello 2022 eq. 9).

    Args:
        system: wheel, rail and contact springs.
        friction: friction law with ``evaluate(s, N, V)``.
        op: operating point.
        crossing_or_omega: a :class:`.stability.Crossing` (its frequency, mode
            and loop gain are used) or a pulsation in rad/s.
        a_max_m_s: upper end of the amplitude scan, m/s (default 10 alpha V).
        n_scan: points of the logarithmic scan from 1e-6 m/s to a_max.
        n_time: samples per period.

    Returns:
        The :class:`LimitCycle`; ``exists`` is False (with a ``reason``) when
        the steady sliding is linearly stable there or no stable balance is
        found below a_max. Physics never raises; bad arguments raise
        :class:`.validation.ParameterError`.
    """
    if isinstance(crossing_or_omega, Crossing):
        c = crossing_or_omega
        omega, mode, gain = c.omega, c.mode, c.loop_gain
    else:
        omega = check_real('limit_cycle.omega', crossing_or_omega, 0.0, lo_open=True, unit='rad/s')
        mode, gain = '', math.nan
    return _solve(system, friction, op, np.array([omega]), [mode], [gain], a_max_m_s, n_scan, n_time)[0]


def solve_all(
    system: ContactSystem,
    friction,
    op: OperatingPoint,
    stability_result: StabilityResult,
    *,
    a_max_m_s: float | None = None,
    n_scan: int = 16,
    n_time: int = 64,
) -> tuple[LimitCycle, ...]:
    """Limit cycles of every unstable crossing of ``stability_result``, in its order.

    The crossings are solved together (one vectorised scan and root search).
    Arguments as :func:`solve_limit_cycle`.
    """
    crossings: Iterable[Crossing] = stability_result.unstable
    crossings = tuple(crossings)
    omega = np.array([c.omega for c in crossings], dtype=float)
    return _solve(system, friction, op, omega, [c.mode for c in crossings], [c.loop_gain for c in crossings],
                  a_max_m_s, n_scan, n_time)
