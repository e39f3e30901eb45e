"""Time-domain reference solver of the squealing contact, to validate the mono-harmonic method.

Two solvers live here:

1. :func:`simulate`: a modal wheel (any number of modes), a rigid or modal
   rail (:class:`RailModes`), a normal contact spring (linearised or Hertzian)
   and the nonlinear friction law, integrated with ``scipy.integrate.solve_ivp``
   until the self-excited vibration is stationary. It returns the last
   stretch of the time history, the fundamental frequency and amplitude of
   the sliding velocity, its harmonics and its spectrum. It exists to
   check :mod:`.limit_cycle`, not to be fast.
2. :func:`stick_slip_cycle`: the exact, event-driven solution of the
   review's mass on a belt with static and dynamic friction (Thompson et al.
   2016, eqs 2.1-2.2), piecewise analytic between stick and slip events.

Equations of :func:`simulate` (doc/model.md conventions: f the contact force
on the rail, the wheel receives -f; index 0 normal, 1 tangential). Wheel modal
coordinates q_k (mass-normalised, shapes phi_k at the contact in (n, t)) and
rail modal coordinates r_j (shapes psi_j), both measured from the static
equilibrium under the steady forces (N, T = mu(alpha, N) N):

    q_k'' + 2 zeta_k w_k q_k' + w_k^2 q_k = -phi_k . (f - f0),
    r_j'' + 2 zeta_j w_j r_j' + w_j^2 r_j = +psi_j . (f - f0),    f0 = (N, T).

The relative motion of the wheel over the rail at the contact is
u = sum phi_k q_k - sum psi_j r_j (velocity dv = u'), so the spring
compression is delta0 + u_n and the creepage s = alpha + dv_t / V.

Normal contact (``normal_law``): 'linear', f_n = max(0, N + k_H u_n); or
'hertz', f_n = N max(0, 1 + u_n / delta0)^(3/2) with delta0 = 3 N / (2 k_H),
whose tangent stiffness at N is k_H. f_n = 0 is loss of contact. A rigid
normal contact (k_H infinite) is accepted only where nothing moves normally
at the contact (then f_n = N).

Tangential contact. With k_M infinite (rigid), the friction force is the
explicit F = mu(s, f_n) f_n of the structures' relative velocity; this is
the model of doc/model.md check 2 and of the review's eq. 2.3. A finite
Mindlin spring k_M in series with a *falling* friction characteristic is
ill-posed in the time domain: a massless interface gives the first-order
law F' = k_M (dv_t - w) with F = mu(alpha + w / V) N, whose linearisation has
the real (non-oscillating) pole growing at k_M V / (N |mu_s|) (3.4e4 1/s for
the metro case), and a small interface mass m_i gives an interface mode
m_i x'' + (N mu_s / V) x' + k_M x = 0 that is unstable for any m_i. (The
Nyquist crossings of :mod:`.stability` do not see that pole: it does not
oscillate.) The spring is therefore handled as Kalker/Knothe-type creep
relaxation (``tangential='relaxation'``): the friction law sees a creepage
s_r that lags the kinematic one,

    s_r' = (V / L) (alpha + dv_t / V - s_r),   L = C0 / k_M,

C0 = N d mu / d s at s = 0 the creep stiffness of the law. For a linear creep
curve this is exactly the massless Mindlin spring in series (F = C0 (s_r -
alpha) + T gives F' = k_M (dv_t - V (F - T) / C0)); on the falling branch it
stays stable because the relaxation time L / V is the adhesion region's.
Its frequency-domain counterpart is a first-order filter on the creepage,
not the contact mobility i omega / k_M of :mod:`.mobility`, so comparisons
with the mono-harmonic method use a rigid tangential contact.

Integration and stationarity: ``solve_ivp`` (LSODA by default, relative
tolerance 1e-6, at least 8 steps per period) in blocks of ``block_periods``
nominal periods, from a small perturbation of the sliding velocity; the run
stops when the peak sliding velocity of two consecutive blocks each differs
from the previous block's by less than ``tolerance`` (relative), or when it
has decayed below 1 % of the perturbation (stable sliding). The last block is then analysed: the period from the zero
crossings, the Fourier coefficients over an integer number of those periods.
The friction law is evaluated through a fine table (:class:`_FrictionTable`)
because a scalar call of a law costs more than the rest of the right-hand
side. Validation runs take about 0.5-3 s each.

Units SI. No ROS imports.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from squeal_ros.model.contact import rotation_vl_to_nt
from squeal_ros.model.mobility import ContactSystem
from squeal_ros.model.rail import Rail
from squeal_ros.model.stability import OperatingPoint
from squeal_ros.validation import ParameterError, check_choice, check_int, check_real

NORMAL_LAWS = ('linear', 'hertz')
#: A run whose peak sliding velocity falls below this fraction of the initial perturbation has decayed.
_DECAYED = 1e-2
TANGENTIAL_MODELS = ('rigid', 'relaxation')
#: Harmonic orders of the returned Fourier coefficients (0 = mean).
ORDERS = 6


# ----------------------------------------------------------------------------
# Modal rail

@dataclass(frozen=True)
class RailModes:
    """A rail (or any track structure) described by a few modes at the contact.

    Mass-normalised modes evaluated at the contact point in the rail's
    (vertical, lateral) frame, like the wheel's. It has ``mobility_vl`` so it
    can be the rail of a :class:`.mobility.ContactSystem`, which makes the
    frequency-domain and time-domain models use the same track.

    Attributes:
        frequencies_hz: natural frequencies, Hz (> 0), one per mode.
        damping_ratios: modal damping ratios in (0, 1).
        shapes_vl: (vertical, lateral) amplitudes per mode, 1/sqrt(kg):
            a sequence of two sequences (rows), each as long as the modes.
        name: label.
    """

    frequencies_hz: tuple[float, ...]
    damping_ratios: tuple[float, ...]
    shapes_vl: tuple[tuple[float, ...], tuple[float, ...]]
    name: str = 'rail_modes'

    def __post_init__(self) -> None:
        f = tuple(float(x) for x in self.frequencies_hz)
        z = tuple(float(x) for x in self.damping_ratios)
        if not f:
            raise ParameterError('rail_modes.frequencies_hz', self.frequencies_hz, 'at least one mode')
        for i, v in enumerate(f):
            check_real(f'rail_modes.frequencies_hz[{i}]', v, 0.0, 1e5, lo_open=True, unit='Hz')
        if len(z) != len(f):
            raise ParameterError('rail_modes.damping_ratios', self.damping_ratios, f'{len(f)} values (one per mode)')
        for i, v in enumerate(z):
            check_real(f'rail_modes.damping_ratios[{i}]', v, 0.0, 1.0, lo_open=True, hi_open=True)
        rows = tuple(tuple(float(x) for x in row) for row in self.shapes_vl)
        if len(rows) != 2 or any(len(r) != len(f) for r in rows):
            raise ParameterError('rail_modes.shapes_vl', self.shapes_vl,
                                 f'two rows (vertical, lateral) of {len(f)} amplitudes')
        for r, row in enumerate(rows):
            for i, v in enumerate(row):
                check_real(f'rail_modes.shapes_vl[{r}][{i}]', v, -1e3, 1e3, unit='1/sqrt(kg)')
        object.__setattr__(self, 'frequencies_hz', f)
        object.__setattr__(self, 'damping_ratios', z)
        object.__setattr__(self, 'shapes_vl', rows)

    @property
    def omegas(self) -> NDArray[np.float64]:
        """Natural pulsations, rad/s, shape (J,)."""
        return 2.0 * np.pi * np.array(self.frequencies_hz)

    @property
    def shapes(self) -> NDArray[np.float64]:
        """Mode shapes, shape (2, J), (vertical, lateral)."""
        return np.array(self.shapes_vl)

    def mobility_vl(self, omega: ArrayLike) -> NDArray[np.complex128]:
        """Point mobility matrix in the (vertical, lateral) frame, m/(N s), shape omega.shape + (2, 2)."""
        w = np.asarray(omega)[..., None]
        wk, zk = self.omegas, np.array(self.damping_ratios)
        d = 1j * w / (wk**2 - w**2 + 2j * zk * wk * w)
        phi = self.shapes
        return np.einsum('...k,ik,jk->...ij', d, phi, phi)


# ----------------------------------------------------------------------------
# Results

@dataclass(frozen=True, eq=False)
class TimeDomainResult:
    """Stationary (or last) stretch of a time-domain simulation.

    Attributes:
        time_s: sample times of the analysed window, s.
        slip_velocity_m_s: dv_t(t), dynamic sliding velocity of wheel over rail, m/s.
        creepage: s(t) = alpha + dv_t / V (the relaxed creepage with 'relaxation').
        normal_force_n: f_n(t), N.
        friction_force_n: F(t) on the rail, N.
        fundamental_hz: frequency of the cycle from the zero crossings, Hz.
        slip_velocity_m_s_amplitude: |fundamental| of dv_t, m/s (A of the mono-harmonic method).
        slip_harmonics: complex amplitudes of dv_t at k f (k = 0..5), m/s.
        friction_harmonics: complex amplitudes of F at k f (k = 0..5; k = 0 the mean), N.
        normal_harmonics: complex amplitudes of f_n at k f (k = 0..5; k = 0 the mean), N.
        spectrum_hz, spectrum_m_s: amplitude spectrum of dv_t over an integer number of measured
            periods at the end (rectangular window; the harmonics fall on every n-th bin), Hz and m/s.
        converged: the fundamental amplitude changed by less than the tolerance over the last blocks.
        periods: number of nominal periods integrated.
        history_time_s, history_slip_peak_m_s, history_creepage_min: per block: end time,
            peak |dv_t| and minimum creepage (growth of the cycle).
        oscillating: False if the vibration decayed (stable sliding).
    """

    time_s: NDArray[np.float64] = field(repr=False)
    slip_velocity_m_s: NDArray[np.float64] = field(repr=False)
    creepage: NDArray[np.float64] = field(repr=False)
    normal_force_n: NDArray[np.float64] = field(repr=False)
    friction_force_n: NDArray[np.float64] = field(repr=False)
    fundamental_hz: float
    slip_velocity_m_s_amplitude: float
    slip_harmonics: NDArray[np.complex128] = field(repr=False)
    friction_harmonics: NDArray[np.complex128] = field(repr=False)
    normal_harmonics: NDArray[np.complex128] = field(repr=False)
    spectrum_hz: NDArray[np.float64] = field(repr=False)
    spectrum_m_s: NDArray[np.float64] = field(repr=False)
    converged: bool
    periods: int
    history_time_s: NDArray[np.float64] = field(repr=False)
    history_slip_peak_m_s: NDArray[np.float64] = field(repr=False)
    history_creepage_min: NDArray[np.float64] = field(repr=False)
    oscillating: bool

    def harmonic_level_db(self, order: int) -> float:
        """20 lg(|dv_t at k f| / |dv_t at f|), dB re the fundamental."""
        k = check_int('order', order, 1, ORDERS - 1)
        return float(20.0 * np.log10(abs(self.slip_harmonics[k]) / abs(self.slip_harmonics[1])))


# ----------------------------------------------------------------------------
# Model assembly

@dataclass(frozen=True)
class _Model:
    omega: NDArray[np.float64]        # (M,) pulsations of wheel then rail modes
    zeta: NDArray[np.float64]
    psi: NDArray[np.float64]          # (2, M): relative-motion shapes [phi_W, -phi_R]
    k_h: float
    normal_law: str
    relaxation_m: float               # L; 0 for a rigid tangential contact
    steady: NDArray[np.float64]       # f0 = (N, T)
    table: _FrictionTable | None = None


class _FrictionTable:
    """mu(s, F_n, V) sampled once on a uniform grid and interpolated (bilinear in s and F_n).

    Evaluating a friction law costs ~0.1 ms per call on scalars, which would
    dominate the integration. The law is therefore sampled over
    s in alpha +- 15 alpha (2^17 points at a constant load, 2^14 when the load
    varies, then also over F_n in [0, 2 N] at 65 points) and interpolated:
    the error is below mu'' h^2 / 8 per direction (a few 1e-6 for the review's
    curve in s; the load dependence is a smooth power law), and every kink of
    the law stays within one step. Points outside the table are evaluated
    directly.
    """

    SPAN = 15.0

    def __init__(self, friction, op: OperatingPoint, varying_load: bool) -> None:
        span = self.SPAN * op.creepage
        self.s0, self.s1 = op.creepage - span, op.creepage + span
        n_s = 1 << 14 if varying_load else 1 << 17
        self.hs = (self.s1 - self.s0) / (n_s - 1)
        s = np.linspace(self.s0, self.s1, n_s)
        if varying_load:
            self.n_max = 2.0 * op.normal_load_n
            loads = np.linspace(0.0, self.n_max, 65)
            self.hn = loads[1]
            self.mu = friction.evaluate(s[None, :], loads[:, None], op.speed_m_s).mu
        else:
            self.n_max = math.nan
            self.s = s
            self.mu = friction.evaluate(s, op.normal_load_n, op.speed_m_s).mu

    def __call__(self, s: float, fn: float) -> float | None:
        """mu at (s, fn), or None outside the table."""
        if not self.s0 <= s < self.s1:
            return None
        if math.isnan(self.n_max):
            return float(np.interp(s, self.s, self.mu))
        if not 0.0 <= fn < self.n_max:
            return None
        x, y = (s - self.s0) / self.hs, fn / self.hn
        i, j = int(x), int(y)
        u, v = x - i, y - j
        m = self.mu
        return float((1 - v) * ((1 - u) * m[j, i] + u * m[j, i + 1]) + v * ((1 - u) * m[j + 1, i] + u * m[j + 1, i + 1]))


def _assemble(system: ContactSystem, friction, op: OperatingPoint, normal_law: str, tangential: str) -> _Model:
    normal_law = check_choice('time_domain.normal_law', normal_law, NORMAL_LAWS)
    tangential = check_choice('time_domain.tangential', tangential, TANGENTIAL_MODELS)
    phi_w = system.wheel_mode_shapes_nt()
    omega, zeta, shapes = [system.wheel.omegas], [system.wheel.damping_ratios], [phi_w]
    rail = system.rail
    if isinstance(rail, RailModes):
        omega.append(rail.omegas)
        zeta.append(np.array(rail.damping_ratios))
        shapes.append(-(rotation_vl_to_nt(system.contact_angle_rad) @ rail.shapes))
    elif not (isinstance(rail, Rail) and rail.beam == 'rigid'):
        raise ParameterError('time_domain.rail', getattr(rail, 'name', type(rail).__name__),
                             'a rigid Rail or RailModes (a continuous rail has no finite modal model)')
    psi = np.concatenate(shapes, axis=1)
    k_h = system.normal_stiffness_n_m
    if not math.isfinite(k_h) and np.any(psi[0] != 0.0):
        raise ParameterError('contact.normal_stiffness_n_m', k_h,
                             'a finite stiffness in N/m when the wheel or rail moves normally at the contact')
    fv = friction.evaluate(op.creepage, op.normal_load_n, op.speed_m_s)
    steady = np.array([op.normal_load_n, float(fv.mu) * op.normal_load_n])
    length = 0.0
    if tangential == 'relaxation':
        k_m = system.tangential_stiffness_n_m
        if not math.isfinite(k_m):
            raise ParameterError('contact.tangential_stiffness_n_m', k_m,
                                 "a finite stiffness with tangential='relaxation' (use 'rigid' otherwise)")
        c0 = float(friction.evaluate(0.0, op.normal_load_n, op.speed_m_s).dmu_ds) * op.normal_load_n
        if not c0 > 0.0:
            raise ParameterError('friction', type(friction).__name__,
                                 'a law with a finite adhesion slope (creep stiffness) for creep relaxation')
        length = c0 / k_m
    return _Model(np.concatenate(omega), np.concatenate(zeta), psi, float(k_h), normal_law, length, steady,
                  _FrictionTable(friction, op, varying_load=math.isfinite(k_h)))


def _forces(model: _Model, friction, op: OperatingPoint, u: NDArray, v: NDArray, s_relaxed: NDArray | None
            ) -> tuple[NDArray, NDArray, NDArray]:
    """Normal force, friction force and creepage for relative motion u, v (2, ...)."""
    n = op.normal_load_n
    if not math.isfinite(model.k_h):
        fn = np.full(np.shape(u[0]), n)
    elif model.normal_law == 'linear':
        fn = np.maximum(n + model.k_h * u[0], 0.0)
    else:
        delta0 = 1.5 * n / model.k_h
        fn = n * np.maximum(1.0 + u[0] / delta0, 0.0) ** 1.5
    s = op.creepage + v[1] / op.speed_m_s if s_relaxed is None else s_relaxed
    mu = model.table(float(s), float(fn)) if model.table is not None and np.ndim(s) == 0 else None
    if mu is None:
        mu = friction.evaluate(s, fn, op.speed_m_s).mu
    return fn, mu * fn, s


def _rhs(model: _Model, friction, op: OperatingPoint):
    m = model.omega.size
    w2, c = model.omega**2, 2.0 * model.zeta * model.omega
    psi = model.psi
    relax = model.relaxation_m > 0.0
    rate = op.speed_m_s / model.relaxation_m if relax else 0.0

    def f(_t: float, y: NDArray) -> NDArray:
        x, xd = y[:m], y[m:2 * m]
        u, v = psi @ x, psi @ xd
        fn, ft, _ = _forces(model, friction, op, u, v, y[2 * m] if relax else None)
        df = np.array([fn - model.steady[0], ft - model.steady[1]])
        out = np.empty_like(y)
        out[:m] = xd
        out[m:2 * m] = -c * xd - w2 * x - psi.T @ df
        if relax:
            out[2 * m] = rate * (op.creepage + v[1] / op.speed_m_s - y[2 * m])
        return out
    return f


def _zero_crossing_period(t: NDArray, x: NDArray) -> float:
    """Mean period from the upward zero crossings of x - mean(x) (linear interpolation)."""
    y = x - x.mean()
    idx = np.nonzero((y[:-1] < 0.0) & (y[1:] >= 0.0))[0]
    if idx.size < 2:
        return math.nan
    tc = t[idx] - y[idx] * (t[idx + 1] - t[idx]) / (y[idx + 1] - y[idx])
    return float((tc[-1] - tc[0]) / (tc.size - 1))


def simulate(
    system: ContactSystem,
    friction,
    op: OperatingPoint,
    *,
    normal_law: str = 'linear',
    tangential: str = 'rigid',
    frequency_hint_hz: float | None = None,
    initial_slip_m_s: float | None = None,
    block_periods: int = 10,
    max_periods: int = 4000,
    tolerance: float = 1e-3,
    samples_per_period: int = 64,
    method: str = 'LSODA',
    rtol: float = 1e-6,
) -> TimeDomainResult:
    """Integrate the contact to its stationary self-excited vibration.

    Args:
        system: wheel, rail (rigid :class:`.rail.Rail` or :class:`RailModes`) and contact springs.
        friction: friction law with ``evaluate(s, N, V)``.
        op: operating point (its lateral offset must be the system's).
        normal_law: 'linear' or 'hertz' normal spring (module docstring).
        tangential: 'rigid' or 'relaxation' (module docstring).
        frequency_hint_hz: expected cycle frequency, Hz, which sets the block
            length and the sampling (default: the wheel mode with the largest
            lateral participation).
        initial_slip_m_s: initial sliding-velocity perturbation, m/s
            (default 1e-3 alpha V), put into the modes in proportion to their
            tangential shapes.
        block_periods: nominal periods per convergence check.
        max_periods: give up (converged False) after this many periods.
        tolerance: relative change of the peak sliding velocity between
            consecutive blocks, twice in a row, taken as stationary (a growth
            slower than tolerance per block would stop early: lengthen the blocks).
        samples_per_period: output sampling of the dense solution.
        method, rtol: ``scipy.integrate.solve_ivp`` method and relative tolerance.

    Returns:
        :class:`TimeDomainResult` of the last block.
    """
    if abs(system.lateral_offset_m - op.lateral_offset_m) > 0.0:
        raise ParameterError('operating_point.lateral_offset_m', op.lateral_offset_m,
                             f'the system lateral offset {system.lateral_offset_m:g} m')
    from scipy.integrate import solve_ivp  # where used: scipy.integrate pulls in scipy.optimize, slow to import

    model = _assemble(system, friction, op, normal_law, tangential)
    block_periods = check_int('time_domain.block_periods', block_periods, 2, 10000)
    max_periods = check_int('time_domain.max_periods', max_periods, block_periods, 10**7)
    samples = check_int('time_domain.samples_per_period', samples_per_period, 16, 4096)
    tol = check_real('time_domain.tolerance', tolerance, 0.0, 1.0, lo_open=True)
    if frequency_hint_hz is None:
        phi_t = system.wheel_mode_shapes_nt()[1]
        f0 = float(system.wheel.omegas[int(np.argmax(phi_t**2))] / (2 * math.pi))
    else:
        f0 = check_real('time_domain.frequency_hint_hz', frequency_hint_hz, 0.0, 1e5, lo_open=True, unit='Hz')
    v0 = 1e-3 * op.creepage * op.speed_m_s if initial_slip_m_s is None else check_real(
        'time_domain.initial_slip_m_s', initial_slip_m_s, 0.0, 100.0, lo_open=True, unit='m/s')

    m = model.omega.size
    relax = model.relaxation_m > 0.0
    y = np.zeros(2 * m + (1 if relax else 0))
    pt = model.psi[1]
    y[m:2 * m] = pt * v0 / float(pt @ pt)
    if relax:
        y[2 * m] = op.creepage
    rhs = _rhs(model, friction, op)
    period = 1.0 / f0
    t = 0.0
    amp_prev = math.nan
    hist_t, hist_peak, hist_smin = [], [], []
    converged = False
    periods = steady_blocks = 0
    while periods < max_periods:
        t_end = t + block_periods * period
        sol = solve_ivp(rhs, (t, t_end), y, method=method, rtol=rtol, atol=1e-12 * max(v0, 1e-9),
                        dense_output=True, max_step=period / 8)
        if not sol.success:
            raise RuntimeError(f'time integration failed at t = {sol.t[-1]:.6g} s: {sol.message}')
        periods += block_periods
        ts = np.linspace(t, t_end, block_periods * samples + 1)
        ys = sol.sol(ts)
        y, t = sol.y[:, -1], t_end
        slip = model.psi[1] @ ys[m:2 * m]
        _, _, s = _forces(model, friction, op, model.psi @ ys[:m], model.psi @ ys[m:2 * m],
                          ys[2 * m] if relax else None)
        hist_t.append(t)
        hist_peak.append(float(np.abs(slip).max()))
        hist_smin.append(float(s.min()))
        amp = hist_peak[-1]
        if amp < _DECAYED * v0:
            break                                       # decayed: stable sliding
        # Stationary when two consecutive blocks each changed by less than the tolerance.
        small = math.isfinite(amp_prev) and abs(amp - amp_prev) <= tol * amp
        if small and steady_blocks >= 1:
            converged = True
            break
        steady_blocks = steady_blocks + 1 if small else 0
        amp_prev = amp
    return _analyse(model, friction, op, sol, t, period, samples, block_periods, converged, periods,
                    np.array(hist_t), np.array(hist_peak), np.array(hist_smin), v0)


def _analyse(model: _Model, friction, op: OperatingPoint, sol, t_end: float, period: float, samples: int,
             block_periods: int, converged: bool, periods: int, hist_t, hist_peak, hist_smin, v0: float
             ) -> TimeDomainResult:
    m = model.omega.size
    relax = model.relaxation_m > 0.0
    t0 = t_end - block_periods * period
    ts = np.linspace(t0, t_end, block_periods * samples + 1)
    ys = sol.sol(ts)
    slip = model.psi[1] @ ys[m:2 * m]
    measured = _zero_crossing_period(ts, slip)
    oscillating = hist_peak[-1] >= _DECAYED * v0 and math.isfinite(measured)
    if not oscillating:
        measured = period
    # Fourier coefficients over an integer number of measured periods at the end.
    n_per = max(1, int(block_periods * period / measured) - 1)
    n_s = 128
    tf = t_end - n_per * measured + measured * np.arange(n_per * n_s) / n_s
    yf = sol.sol(tf)
    u, v = model.psi @ yf[:m], model.psi @ yf[m:2 * m]
    fn_f, ft_f, _ = _forces(model, friction, op, u, v, yf[2 * m] if relax else None)
    bins = n_per * np.arange(ORDERS)
    # One-sided complex amplitudes x(t) = Re(sum_k X_k e^{i k omega t}), the mean at k = 0.
    slip_h, force_h, normal_h = (np.fft.rfft(x)[bins] * (2.0 / x.size) for x in (v[1], ft_f, fn_f))
    for h in (slip_h, force_h, normal_h):
        h[0] *= 0.5
    fn, ft, s = _forces(model, friction, op, model.psi @ ys[:m], model.psi @ ys[m:2 * m],
                        ys[2 * m] if relax else None)
    # Spectrum over the same integer number of periods: the harmonics fall on bins k n_per
    # (rectangular window, no leakage for a periodic cycle; energy between them is drift).
    spectrum = np.abs(np.fft.rfft(v[1] - v[1].mean())) * (2.0 / v[1].size)
    freqs = np.fft.rfftfreq(v[1].size, measured / n_s)
    return TimeDomainResult(
        time_s=ts, slip_velocity_m_s=slip, creepage=s, normal_force_n=fn, friction_force_n=ft,
        fundamental_hz=1.0 / measured if oscillating else math.nan,
        slip_velocity_m_s_amplitude=float(abs(slip_h[1])) if oscillating else 0.0,
        slip_harmonics=slip_h, friction_harmonics=force_h, normal_harmonics=normal_h,
        spectrum_hz=np.asarray(freqs, dtype=np.float64), spectrum_m_s=spectrum,
        converged=converged, periods=periods, history_time_s=hist_t, history_slip_peak_m_s=hist_peak,
        history_creepage_min=hist_smin, oscillating=oscillating)


# ----------------------------------------------------------------------------
# Stick-slip mass on a belt (review eqs 2.1-2.2), exact event-driven solution

@dataclass(frozen=True, eq=False)
class StickSlipCycle:
    """Periodic stick-slip motion of the review's mass on a belt, or its absence.

    Non-dimensional as in the review's Fig. 3: time tau = omega0 t, velocity
    U' / V0, displacement (U - U_d) omega0 / V0 with U_d = mu_d N / k the
    equilibrium of steady sliding.

    Attributes:
        beta: (mu_s - mu_d) N / (V0 m omega0), review eq. 2.2.
        damping_ratio: zeta = c / (2 m omega0).
        exists: True if the motion returns to stick (a stick-slip limit cycle);
            False if the vibration decays to steady sliding.
        period: omega0 T of the cycle (NaN if none).
        frequency_ratio: omega / omega0 = 2 pi / period (NaN if none).
        stick_fraction: stick time over the period.
        breakaway_displacement: non-dimensional displacement at which sliding starts, beta - 2 zeta.
        displacement, velocity: one period of the orbit in the phase plane (from breakaway).
    """

    beta: float
    damping_ratio: float
    exists: bool
    period: float
    frequency_ratio: float
    stick_fraction: float
    breakaway_displacement: float
    displacement: NDArray[np.float64] = field(repr=False)
    velocity: NDArray[np.float64] = field(repr=False)


def _damped(x0: float, v0: float, zeta: float, tau: NDArray) -> tuple[NDArray, NDArray]:
    """Free damped oscillator x'' + 2 zeta x' + x = 0 from (x0, v0): x(tau), x'(tau)."""
    wd = math.sqrt(1.0 - zeta * zeta)
    e = np.exp(-zeta * tau)
    b = (v0 + zeta * x0) / wd
    cos, sin = np.cos(wd * tau), np.sin(wd * tau)
    x = e * (x0 * cos + b * sin)
    v = e * ((b * wd - zeta * x0) * cos - (x0 * wd + zeta * b) * sin)
    return x, v


def stick_slip_cycle(beta: float, damping_ratio: float = 0.0, samples: int = 400) -> StickSlipCycle:
    """Exact stick-slip cycle of the mass on a belt with static and dynamic friction.

    Review (Thompson et al. 2016) eq. 2.1: m U'' + c U' + k U = F with
    U' = V0 and |F| <= mu_s N in stick, F = mu_d N in slip (the belt, at V0,
    drags the mass forward while it slides slower than the belt). In
    non-dimensional form (see :class:`StickSlipCycle`) slip is the free damped
    oscillator x'' + 2 zeta x' + x = 0 about x = 0, and stick is x' = 1; the
    spring and damper force k U + c V0 reaches mu_s N, so the mass breaks
    away, at x_b = beta - 2 zeta with beta = (mu_s - mu_d) N / (V0 m omega0)
    (eq. 2.2). Every breakaway starts from the same state (x_b, 1), so the
    motion is periodic as soon as the slip arc returns to x' = 1 (stick
    again, at x_s, then stick lasts x_b - x_s); if the damped arc never
    reaches x' = 1 again the mass keeps sliding and the vibration decays.

    Without damping the period is omega0 T = pi + 2 arctan(1/beta) + 2 beta
    (slip arc on the circle of radius sqrt(1 + beta^2) plus the stick
    segment), above 2 pi: the stick-slip frequency lies below the natural
    frequency and falls as beta grows (review section 2.2). Sliding faster
    than the belt cannot happen here: the arc ends when x' first reaches 1.

    Args:
        beta: review eq. 2.2, > 0.
        damping_ratio: zeta in [0, 1).
        samples: points of the returned orbit.
    """
    b = check_real('stick_slip.beta', beta, 0.0, 100.0, lo_open=True)
    z = check_real('stick_slip.damping_ratio', damping_ratio, 0.0, 1.0, hi_open=True)
    n = check_int('stick_slip.samples', samples, 16, 100000)
    xb = b - 2.0 * z
    # Search the slip arc for the first up-crossing of x' = 1 over two damped periods.
    tau = np.linspace(0.0, 4.0 * math.pi, 4001)[1:]
    _, v = _damped(xb, 1.0, z, tau)
    up = np.nonzero((v[:-1] < 1.0) & (v[1:] >= 1.0))[0]
    if up.size == 0:
        return StickSlipCycle(b, z, False, math.nan, math.nan, 0.0, xb, np.empty(0), np.empty(0))
    from scipy.optimize import brentq  # where used: scipy.optimize is slow to import

    i = int(up[0])
    t_slip = brentq(lambda s: float(_damped(xb, 1.0, z, np.array([s]))[1][0]) - 1.0, tau[i], tau[i + 1],
                    xtol=1e-14)
    xs = float(_damped(xb, 1.0, z, np.array([t_slip]))[0][0])
    t_stick = xb - xs
    period = t_slip + t_stick
    n_slip = max(2, int(round(n * t_slip / period)))
    ts = np.linspace(0.0, t_slip, n_slip)
    x_slip, v_slip = _damped(xb, 1.0, z, ts)
    x_stick = np.linspace(xs, xb, n - n_slip + 1)[1:]
    disp = np.concatenate([x_slip, x_stick])
    vel = np.concatenate([v_slip, np.ones(x_stick.size)])
    return StickSlipCycle(b, z, True, period, 2.0 * math.pi / period, t_stick / period, xb, disp, vel)


def stick_slip_damping_limit(beta: float, tol: float = 1e-6) -> float:
    """Damping ratio above which the stick-slip cycle of :func:`stick_slip_cycle` disappears.

    Bisection on ``exists``; the review's approximation is beta^2 / (4 pi) (section 2.2).
    """
    b = check_real('stick_slip.beta', beta, 0.0, 100.0, lo_open=True)
    lo, hi = 0.0, 0.99
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        if stick_slip_cycle(b, mid, samples=16).exists:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)
