"""Friction / creep laws mu(s, N, V) of the squeal model, odd in creepage.

Every law gives the ratio of lateral creep force to normal load (the
"adhesion" or friction coefficient), signed like the creepage, and its two
partial derivatives used by the Nyquist loop gain (doc/model.md, "Linear
stability"; De Beer et al. 2003 eqs 4-5; Chiello et al. 2022 eq. 2):

    mu_s = d mu / d s   (fixed load and speed),
    mu_N = d mu / d N   (fixed creepage and speed), 1/N.

Variables: s the lateral creepage, sliding velocity over rolling speed
(dimensionless, any sign); N >= 0 the normal load, N; V >= 0 the rolling
speed, m/s. A velocity-dependent law uses the sliding velocity v = |s| V.
Oddness: mu(-s, N, V) = -mu(s, N, V) exactly, so large cycles that reverse the
sliding are handled. ``evaluate`` broadcasts its three arguments together and
returns :class:`FrictionValue`; ``coefficient`` returns mu only.

Shared structure (Shen, Hedrick & Elkins 1983; Vermeulen & Johnson 1964;
De Beer 2003 eq. 2): the adhesion region rises with the creep stiffness
C(N) = G a b C22 and saturates to the friction level mu_level times a
sliding-velocity factor w(v) (w(0) = 1):

    mu = mu_level * S(u) * w(|s| V),   u = C(N) s / (mu_level N),
    S(u) = sign(u) (x - x^2/3 + x^3/27) for x = |u| < 3,  sign(u) for x >= 3.

S is the SHE cubic, identical to Vermeulen-Johnson's 1 - (1 - u/3)^3; it
has a continuous first derivative (1 - x/3)^2 and initial slope
d mu / d s = C(N) / N at s = 0 (w(0) = 1). The creep stiffness depends on the
load through the Hertz semi-axes, a b ~ N^(2/3) (C22 depends on a/b only,
which is load-independent), so C(N) = C_ref (N / N_ref)^p with
p = ``load_exponent`` = 2/3 by default; hence u ~ N^(p-1) and
d mu / d N = mu_level S'(u) w (p - 1) u / N. Laws without an adhesion region
(creep stiffness None) are Coulomb-like: mu = sign(s) mu_level w(|s| V), with
a jump from -mu_level to +mu_level at s = 0 where mu(0) = 0 is defined, and
dmu_ds at s = 0 is the limit from either side (the Dirac part is left out).

N = 0 (loss of contact in a large cycle) is allowed: u is then infinite and
the law saturated (mu = sign(s) mu_level w).

References:
- F. G. de Beer, M. H. A. Janssens, P. P. Kooijman, Squeal noise of
  rail-bound vehicles influenced by lateral contact position, JSV 267 (2003)
  497-507, eqs 1-2 (friction law after Fingberg 1990).
- Z. Y. Shen, J. K. Hedrick, J. A. Elkins, A comparison of alternative creep
  force models for rail vehicle dynamic analysis, Proc. 8th IAVSD (1983).
- Wheel/rail noise control-measures paper (Applied Sciences 7 (2017) 1144),
  eqs 8 (Fingberg) and 9 (piecewise static/dynamic), after Fingberg (1990)
  and Xie (2006).
- Two-disk rig paper (UQ rail corrugation rig, Meehan et al.), section 4.1,
  eqs 3-6 and Fig. 7 (Polach-type creep curve, A = 2/3, B = 0.1, C = 1/0.005,
  mu0 = 0.45).
- D. Thompson, G. Squicciarini, B. Ding, L. Baeza, A state-of-the-art review
  of curve squeal noise, NNFM 139 (2018) 3-41, section 2.3, Fig. 4, Table 1.
"""
from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import MISSING, dataclass, fields
from typing import TYPE_CHECKING, Any, ClassVar, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from squeal_ros.validation import ParameterError, check_choice, check_keys, check_real, join

Array = NDArray[np.float64]


class FrictionValue(NamedTuple):
    """Friction coefficient and its partial derivatives, arrays broadcast together.

    mu: creep force / normal load (signed like the creepage).
    dmu_ds: d mu / d s at fixed load and speed.
    dmu_dn: d mu / d N at fixed creepage and speed, 1/N.
    """

    mu: Array
    dmu_ds: Array
    dmu_dn: Array


# ---------------------------------------------------------------------------
# Parameter specification and checks shared by the constructors and YAML
# ---------------------------------------------------------------------------

@dataclass(frozen=True)
class _Param:
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    unit: str = ''
    nullable: bool = False      # None is a meaningful value
    choices: tuple[str, ...] = ()


_MU = _Param(0.0, 2.0, lo_open=True)
_CREEP = _Param(0.0, None, lo_open=True, unit='N', nullable=True)
_REF_LOAD = _Param(0.0, None, lo_open=True, unit='N', nullable=True)
_EXPONENT = _Param(0.0, 1.0)


def _check_params(cls: type[_Law], values: Mapping[str, Any], field: str) -> dict[str, Any]:
    """Check every parameter of ``cls`` against its ``_SPEC``; return the cleaned values."""
    out: dict[str, Any] = {}
    for name, spec in cls._SPEC.items():
        value = values[name]
        path = join(field, name)
        if value is None and spec.nullable:
            out[name] = None
        elif spec.choices:
            out[name] = check_choice(path, value, spec.choices)
        else:
            out[name] = check_real(path, value, spec.lo, spec.hi, lo_open=spec.lo_open,
                                   hi_open=spec.hi_open, unit=spec.unit)
    cls._cross_check(out, field)
    return out


def _check_creep_pair(values: Mapping[str, Any], field: str) -> None:
    """A creep stiffness needs the load it was computed at (its N^p scaling)."""
    if values['creep_stiffness_n'] is not None and values['reference_load_n'] is None:
        raise ParameterError(join(field, 'reference_load_n'), None,
                             'a load > 0 in N (required with creep_stiffness_n: C = C_ref (N/N_ref)^p)')


# ---------------------------------------------------------------------------
# Core: saturation times velocity factor
# ---------------------------------------------------------------------------

def _she(u: Array) -> tuple[Array, Array]:
    """SHE / Vermeulen-Johnson saturation S(u) (odd) and dS/du (even)."""
    x = np.abs(u)
    inside = x < 3.0
    xs = np.where(inside, x, 3.0)
    g = np.where(inside, xs * (1.0 - xs / 3.0 + xs * xs / 27.0), 1.0)
    gp = np.where(inside, (1.0 - xs / 3.0) ** 2, 0.0)
    return np.sign(u) * g, gp


def _inputs(creepage: ArrayLike, normal_load_n: ArrayLike, speed_m_s: ArrayLike) -> tuple[Array, Array, Array]:
    """Checked float arrays; s and N broadcast together, a scalar V is left scalar.

    The limit-cycle search calls the laws many times on small arrays with one
    rolling speed: checking and broadcasting that scalar per element would be
    most of the cost. The laws' arithmetic broadcasts V itself.
    """
    s = np.asarray(creepage, dtype=float)
    n = np.asarray(normal_load_n, dtype=float)
    v = np.asarray(speed_m_s, dtype=float)
    if not np.isfinite(s).all():
        raise ParameterError('friction.creepage', creepage, 'finite creepages')
    if not np.isfinite(n).all() or (n < 0.0).any():
        raise ParameterError('friction.normal_load_n', normal_load_n, 'finite loads >= 0 N')
    if not np.isfinite(v).all() or (v < 0.0).any():
        raise ParameterError('friction.speed_m_s', speed_m_s, 'finite rolling speeds >= 0 m/s')
    shape = np.broadcast_shapes(s.shape, n.shape, v.shape)
    if s.shape != shape:
        s = np.broadcast_to(s, shape)
    if n.shape != shape:
        n = np.broadcast_to(n, shape)
    if v.ndim and v.shape != shape:
        v = np.broadcast_to(v, shape)
    return s, n, v


def _saturated(
    s: Array, n: Array, speed: Array,
    level: float,
    creep_stiffness_n: float | None,
    reference_load_n: float | None,
    load_exponent: float,
    factor: Callable[[Array], tuple[Array, Array]],
) -> FrictionValue:
    """mu = level S(u) w(|s| V) and its derivatives (module docstring)."""
    sliding = np.abs(s) * speed
    w, dw_dv = factor(sliding)
    dw_ds = dw_dv * speed * np.sign(s)
    if creep_stiffness_n is None:
        sat, dsat_ds, dsat_dn = np.sign(s), np.zeros_like(s), np.zeros_like(s)
    else:
        assert reference_load_n is not None
        loaded = n > 0.0
        n_safe = np.where(loaded, n, reference_load_n)
        # u = C_ref (N/N_ref)^p s / (level N) = gain(N) s; N = 0 is full sliding.
        gain = np.where(loaded, creep_stiffness_n / (level * reference_load_n)
                        * (n_safe / reference_load_n) ** (load_exponent - 1.0), 0.0)
        u = np.where(loaded, gain * s, 3.0 * np.sign(s))
        sat, dsat_du = _she(u)
        dsat_ds = dsat_du * gain
        dsat_dn = np.where(loaded, dsat_du * (load_exponent - 1.0) * u / n_safe, 0.0)
    mu = level * sat * w
    return FrictionValue(mu, level * (dsat_ds * w + sat * dw_ds), level * dsat_dn * w)


class _Law:
    """Shared evaluate/coefficient and validation hook of every friction law.

    The default :meth:`evaluate` is the saturated law of the module docstring
    with the friction level :meth:`_level`, the velocity factor
    :meth:`_velocity_factor` and the fields creep_stiffness_n,
    reference_load_n and load_exponent; laws of another shape override it.
    """

    _SPEC: ClassVar[dict[str, _Param]] = {}
    name: ClassVar[str] = ''
    if TYPE_CHECKING:   # every law is a dataclass with (at least) these fields
        __dataclass_fields__: ClassVar[dict[str, Any]]
        mu_static: float
        creep_stiffness_n: float | None
        reference_load_n: float | None
        load_exponent: float

    def __post_init__(self) -> None:
        _check_params(type(self), {f.name: getattr(self, f.name) for f in fields(self)}, 'friction')

    @classmethod
    def _cross_check(cls, values: Mapping[str, Any], field: str) -> None:
        """Checks across parameters: a creep stiffness needs its reference load."""
        if 'creep_stiffness_n' in values:
            _check_creep_pair(values, field)

    def _level(self) -> float:
        return float(self.mu_static)

    def _velocity_factor(self, sliding_m_s: Array) -> tuple[Array, Array]:
        raise NotImplementedError

    def evaluate(self, creepage: ArrayLike, normal_load_n: ArrayLike, speed_m_s: ArrayLike) -> FrictionValue:
        """mu, dmu/ds and dmu/dN at creepage s (-), load N (N) and rolling speed V (m/s)."""
        s, n, v = _inputs(creepage, normal_load_n, speed_m_s)
        return _saturated(s, n, v, self._level(), self.creep_stiffness_n,
                          self.reference_load_n, self.load_exponent,
                          self._velocity_factor)

    def coefficient(self, creepage: ArrayLike, normal_load_n: ArrayLike, speed_m_s: ArrayLike) -> Array:
        """mu only (see :meth:`evaluate`)."""
        return self.evaluate(creepage, normal_load_n, speed_m_s).mu


# ---------------------------------------------------------------------------
# Laws
# ---------------------------------------------------------------------------

@dataclass(frozen=True)
class ConstantFriction(_Law):
    """Coulomb friction mu = mu0 sign(s); mu(0) = 0, jump of 2 mu0 at s = 0.

    dmu_ds = dmu_dn = 0 everywhere (the jump is not a slope). With this law
    only the normal/tangential coupling term of the loop gain remains
    (doc/model.md check 7; the mode-coupling cases of the Thompson review,
    section 2.4).

    Attributes:
        mu: friction coefficient, in (0, 2].
    """

    mu: float
    name: ClassVar[str] = 'constant'
    _SPEC: ClassVar[dict[str, _Param]] = {'mu': _MU}

    def evaluate(self, creepage: ArrayLike, normal_load_n: ArrayLike, speed_m_s: ArrayLike) -> FrictionValue:
        s, _, _ = _inputs(creepage, normal_load_n, speed_m_s)
        zero = np.zeros_like(s)
        return FrictionValue(self.mu * np.sign(s), zero, zero.copy())


def de_beer_weakening(sliding_m_s: Array) -> tuple[Array, Array]:
    """De Beer 2003 eq. 2 velocity factor and its derivative, v in m/s.

    w(v) = 1 - 0.5 exp(-0.138/v) - 0.5 exp(-6.9/v),  w(0) = 1 (all
    derivatives vanish at v = 0). The constants 0.138 and 6.9 m/s are the
    paper's (after Fingberg 1990); w(0.1 m/s) = 0.874, w(1 m/s) = 0.564.
    """
    v = np.asarray(sliding_m_s, dtype=float)
    # Below 1 mm/s, exp(-138) and its derivative are far below double precision.
    sliding = v > 1e-3
    inv = 1.0 / np.where(sliding, v, 1.0)
    e1 = np.where(sliding, np.exp(-0.138 * inv), 0.0)
    e2 = np.where(sliding, np.exp(-6.9 * inv), 0.0)
    w = 1.0 - 0.5 * e1 - 0.5 * e2
    dw = -0.5 * (0.138 * e1 + 6.9 * e2) * inv * inv
    return w, dw


WEAKENINGS = ('de_beer', 'exponential', 'none')


@dataclass(frozen=True)
class ShenHedrickElkins(_Law):
    """Shen-Hedrick-Elkins saturation with a velocity-weakening friction level.

    De Beer 2003 eq. 2 (the law Chiello 2022 uses, its Fig. 2):

        mu(s) = mu0 {s' - s'^2/3 + s'^3/27} w(|s V0|)   for s' <= 3,
        mu(s) = mu0 w(|s V0|)                            for s' > 3,
        s' = s G a b C22 / (mu0 F0),

    written here odd in s (the paper's leading minus sign only orients the
    force against the wheel's sliding; here mu has the sign of s, doc/model.md),
    with creep_stiffness_n = G a b C22 at reference_load_n scaled as
    (N / N_ref)^load_exponent. The velocity factor ``weakening``:

    - 'de_beer': exactly De Beer's eq. 2 factor,
      w = 1 - 0.5 e^(-0.138/|sV|) - 0.5 e^(-6.9/|sV|) (:func:`de_beer_weakening`);
    - 'exponential': w = lambda + (1 - lambda) e^(-kappa |s| V), with
      lambda_ratio = mu_kinetic / mu_static and kappa_s_per_m, the form of
      Chiello et al. (JSV 293, 2006) and of the Thompson review's falling part;
    - 'none': w = 1 (the saturating creep curve without falling friction).

    mu0 itself can be computed from the shear strengths with De Beer eq. 1,
    :func:`fingberg_static_friction`.

    Attributes:
        mu_static: mu0, friction level at vanishing sliding velocity.
        creep_stiffness_n: C_ref = G a b C22 at the reference load, N per
            unit creepage (:func:`squeal_ros.model.contact.creep_stiffness_n`).
        reference_load_n: load at which creep_stiffness_n was computed, N.
        load_exponent: p in C ~ N^p, 2/3 for Hertz (0 for a load-independent
            creep stiffness).
        weakening: 'de_beer', 'exponential' or 'none'.
        lambda_ratio: mu at infinite sliding velocity over mu0, in (0, 1]
            ('exponential' only).
        kappa_s_per_m: decay rate of the exponential, s/m ('exponential' only).
    """

    mu_static: float
    creep_stiffness_n: float
    reference_load_n: float
    load_exponent: float = 2.0 / 3.0
    weakening: str = 'de_beer'
    lambda_ratio: float = 1.0
    kappa_s_per_m: float = 0.0
    name: ClassVar[str] = 'she'
    _SPEC: ClassVar[dict[str, _Param]] = {
        'mu_static': _MU,
        'creep_stiffness_n': _Param(0.0, None, lo_open=True, unit='N'),
        'reference_load_n': _Param(0.0, None, lo_open=True, unit='N'),
        'load_exponent': _EXPONENT,
        'weakening': _Param(choices=WEAKENINGS),
        'lambda_ratio': _Param(0.0, 1.0, lo_open=True),
        'kappa_s_per_m': _Param(0.0, None, unit='s/m'),
    }

    @classmethod
    def _cross_check(cls, values: Mapping[str, Any], field: str) -> None:
        if values['weakening'] != 'exponential':
            for key, neutral in (('lambda_ratio', 1.0), ('kappa_s_per_m', 0.0)):
                if values[key] != neutral:
                    raise ParameterError(join(field, key), values[key],
                                         f'{neutral:g} unless weakening is exponential',
                                         f"weakening is {values['weakening']!r}")

    def _velocity_factor(self, sliding_m_s: Array) -> tuple[Array, Array]:
        if self.weakening == 'de_beer':
            return de_beer_weakening(sliding_m_s)
        if self.weakening == 'exponential':
            e = np.exp(-self.kappa_s_per_m * sliding_m_s)
            return self.lambda_ratio + (1.0 - self.lambda_ratio) * e, -(1.0 - self.lambda_ratio) * self.kappa_s_per_m * e
        return np.ones_like(sliding_m_s), np.zeros_like(sliding_m_s)

    def saturation_creepage(self, normal_load_n: float) -> float:
        """|s| at which the adhesion region ends (u = 3): 3 mu0 N / C(N)."""
        c = self.creep_stiffness_n * (normal_load_n / self.reference_load_n) ** self.load_exponent
        return 3.0 * self.mu_static * normal_load_n / c


@dataclass(frozen=True)
class ReviewCreepCurve(ShenHedrickElkins):
    """Creep curve of the Thompson et al. review, Fig. 4a, for its Table 1 case.

    Vermeulen-Johnson saturation with a falling part after Huang (review
    section 2.3). Vermeulen-Johnson's cubic is the SHE cubic, so this is
    :class:`ShenHedrickElkins` with exponential weakening; the review does not
    print Huang's formula nor its parameters, only that the adhesion
    coefficient peaks at creepage 0.0018 (its slope changes sign there) for
    the Table 1 operating point (N = 42 kN, V = 10 m/s, steady creepage
    0.005) and a friction level of 0.4 (its constant-friction comparison).
    The defaults are fitted to that, and are this package's choice, not the
    review's: lambda = 0.75 (the level falls from 0.4 towards 0.3 in full
    sliding), kappa = 60 s/m, and the creep stiffness C = 2.198e7 N at 42 kN
    that puts the maximum (mu = 0.331) at s = 0.0018 for V = 10 m/s. (The
    Hertz-Kalker value G a b C22 of a 0.46 m wheel on a 0.3 m rail crown at
    42 kN is 7.4e6 N; with it no exponential falling part can peak as early
    as 0.0018.) At the Table 1 point, s = 0.005, the slope is
    d mu / d s = -2.99, so Thompson eq. 2.5 gives zeta_lim = 0.0064 for the
    156 kg, 1003 Hz mode.
    """

    mu_static: float = 0.4
    creep_stiffness_n: float = 2.198e7
    reference_load_n: float = 42e3
    load_exponent: float = 2.0 / 3.0
    weakening: str = 'exponential'
    lambda_ratio: float = 0.75
    kappa_s_per_m: float = 60.0
    name: ClassVar[str] = 'review'

    #: Review Table 1 operating point: N (N), V (m/s), steady creepage.
    TABLE1_LOAD_N: ClassVar[float] = 42e3
    TABLE1_SPEED_M_S: ClassVar[float] = 10.0
    TABLE1_CREEPAGE: ClassVar[float] = 0.005
    #: Creepage of maximum adhesion stated by the review (section 2.3).
    PEAK_CREEPAGE: ClassVar[float] = 0.0018


def fingberg_weakening(sliding_m_s: Array) -> tuple[Array, Array]:
    """Fingberg factor of the control-measures paper eq. 8 and its derivative.

    w(v) = 50/(100 + v^2) + 0.1/(0.2 + v), v in m/s; w(0) = 1 and w falls
    to 0 as v grows (w(1 m/s) = 0.578).
    """
    v = np.asarray(sliding_m_s, dtype=float)
    w = 50.0 / (100.0 + v * v) + 0.1 / (0.2 + v)
    dw = -100.0 * v / (100.0 + v * v) ** 2 - 0.1 / (0.2 + v) ** 2
    return w, dw


@dataclass(frozen=True)
class Fingberg(_Law):
    """Fingberg's falling friction law, control-measures paper eq. 8.

        mu(v) = mu_s [50/(100 + v^2) + 0.1/(0.2 + v)],  v = |s| V (m/s).

    The paper applies eq. 8 point by point inside Kalker's simplified theory
    (its eqs 2-7), which gives a creep curve rising linearly through the
    origin and saturating to mu(v) (its Fig. 2). Here, with
    ``creep_stiffness_n`` set, the adhesion region is the SHE cubic of
    :class:`ShenHedrickElkins` (continuous at s = 0); with None, the law is
    the bare sliding law sign(s) mu(|s| V), which jumps from -mu_s to mu_s at
    s = 0 (mu(0) = 0).

    Attributes:
        mu_static: mu_s, in (0, 2].
        creep_stiffness_n: G a b C22 at reference_load_n, N, or None.
        reference_load_n: N, required with creep_stiffness_n.
        load_exponent: p in C ~ N^p (2/3).
    """

    mu_static: float
    creep_stiffness_n: float | None = None
    reference_load_n: float | None = None
    load_exponent: float = 2.0 / 3.0
    name: ClassVar[str] = 'fingberg'
    _SPEC: ClassVar[dict[str, _Param]] = {
        'mu_static': _MU, 'creep_stiffness_n': _CREEP, 'reference_load_n': _REF_LOAD, 'load_exponent': _EXPONENT}

    def _velocity_factor(self, sliding_m_s: Array) -> tuple[Array, Array]:
        return fingberg_weakening(sliding_m_s)


@dataclass(frozen=True)
class StaticDynamic(_Law):
    """Piecewise static/dynamic law, control-measures paper eq. 9 (after Xie).

        mu = mu_s                                 at v = 0,
        mu = mu_s - (mu_s - mu_d) v / v_c         for 0 < v <= v_c,
        mu = mu_d                                 for v > v_c,   v = |s| V.

    mu is continuous in s except at s = 0 without an adhesion region (see
    :class:`Fingberg` for ``creep_stiffness_n``); d mu / d s jumps at
    |s| V = v_c (kink: the falling slope -(mu_s - mu_d) V / v_c ends). At the
    kink dmu_ds is the value on the falling side.

    Attributes:
        mu_static: mu_s, in (0, 2].
        mu_dynamic: mu_d, in (0, mu_s].
        critical_velocity_m_s: v_c > 0, m/s.
        creep_stiffness_n, reference_load_n, load_exponent: as :class:`Fingberg`.
    """

    mu_static: float
    mu_dynamic: float
    critical_velocity_m_s: float
    creep_stiffness_n: float | None = None
    reference_load_n: float | None = None
    load_exponent: float = 2.0 / 3.0
    name: ClassVar[str] = 'static_dynamic'
    _SPEC: ClassVar[dict[str, _Param]] = {
        'mu_static': _MU,
        'mu_dynamic': _MU,
        'critical_velocity_m_s': _Param(0.0, None, lo_open=True, unit='m/s'),
        'creep_stiffness_n': _CREEP, 'reference_load_n': _REF_LOAD, 'load_exponent': _EXPONENT}

    @classmethod
    def _cross_check(cls, values: Mapping[str, Any], field: str) -> None:
        if values['mu_dynamic'] > values['mu_static']:
            raise ParameterError(join(field, 'mu_dynamic'), values['mu_dynamic'],
                                 f"(0, mu_static = {values['mu_static']:g}]")
        _check_creep_pair(values, field)

    def _velocity_factor(self, v: Array) -> tuple[Array, Array]:
        drop = 1.0 - self.mu_dynamic / self.mu_static
        falling = v <= self.critical_velocity_m_s
        w = np.where(falling, 1.0 - drop * v / self.critical_velocity_m_s, 1.0 - drop)
        return w, np.where(falling, -drop / self.critical_velocity_m_s, 0.0)


@dataclass(frozen=True)
class PolachCurve(_Law):
    """Polach-type creep curve of the two-disk rig paper (section 4.1, eqs 3-6).

    With the non-dimensional creep w = C |s| (C the inverse of the critical
    creepage at which the curve peaks):

        mu = mu0 [1 - (1 - w)^3]                       for w < 1,
        mu = mu0 [(1 - A) exp(-B (w - 1)) + A]          for w >= 1,

    signed like s. The paper's falling part is Polach's
    mu0 [(1 - A) e^(-B w) + A] with w - 1 in place of w, so the curve is
    continuous at its peak mu0 (w = 1) and tends to A mu0 at infinite creep
    (the paper writes A = mu0/mu_inf, but its A = 2/3 < 1 with a falling curve
    means A = mu_inf/mu0). The equations themselves were lost from the
    available text; this is the rising Vermeulen-Johnson cubic that peaks
    with zero slope at w = 1, as the paper's Fig. 7 shows. dmu/ds is
    continuous except at w = 1, where it jumps from 0 to -mu0 (1 - A) B C
    (documented kink). mu does not depend on N nor V (dmu_dn = 0).

    Paper parameters (Fig. 7, section 4.2): A = 2/3, B = 0.1, C = 1/0.005 =
    200, mu0 = 0.45 (dry steel; 0.15 with friction modifier, Table 1), at
    P = 400 N and angle of attack 0.025 rad.

    Attributes:
        mu0: peak friction coefficient, in (0, 2].
        a: A = mu_inf / mu0, in (0, 1].
        b: B, decay rate per unit w, >= 0.
        c: C = 1 / critical creepage, > 0.
    """

    mu0: float = 0.45
    a: float = 2.0 / 3.0
    b: float = 0.1
    c: float = 200.0
    name: ClassVar[str] = 'polach'
    _SPEC: ClassVar[dict[str, _Param]] = {
        'mu0': _MU, 'a': _Param(0.0, 1.0, lo_open=True), 'b': _Param(0.0, None),
        'c': _Param(0.0, None, lo_open=True)}

    def evaluate(self, creepage: ArrayLike, normal_load_n: ArrayLike, speed_m_s: ArrayLike) -> FrictionValue:
        s, _, _ = _inputs(creepage, normal_load_n, speed_m_s)
        w = self.c * np.abs(s)
        rising = w < 1.0
        wr = np.where(rising, w, 1.0)
        decay = np.exp(-self.b * np.where(rising, 0.0, w - 1.0))
        g = np.where(rising, 1.0 - (1.0 - wr) ** 3, (1.0 - self.a) * decay + self.a)
        gp = np.where(rising, 3.0 * (1.0 - wr) ** 2, -(1.0 - self.a) * self.b * decay)
        sign = np.sign(s)
        return FrictionValue(self.mu0 * sign * g, self.mu0 * self.c * gp, np.zeros_like(s))


@dataclass(frozen=True)
class FrictionModifier(_Law):
    """Positive-friction characteristic standing for a top-of-rail friction modifier.

    Friction modifiers (e.g. the two-disk rig's 0.15, Table 1; the levels
    0.05-0.3 of the control-measures paper, section 3.2) bring the friction to
    an intermediate level with a positive slope, which removes the
    falling-friction loop (Thompson review, section 5). Model: the SHE
    adhesion region saturating to a level that rises with the sliding
    velocity,

        mu = level S(u) w(|s| V),   w(v) = 1 - (1 - r) exp(-kappa v),

    r = ``low_speed_ratio`` the fraction of ``level`` reached at vanishing
    sliding velocity. S and w both increase with |s|, so dmu_ds >= 0
    everywhere and mu rises monotonically to ``level``. The initial slope of
    the sliding friction is level (1 - r) kappa (s/m).

    Attributes:
        level: friction level reached at large sliding velocity, in (0, 1]
            (0.1 to 0.35 for friction modifiers).
        creep_stiffness_n: G a b C22 at reference_load_n, N, or None (no
            adhesion region: jump at s = 0, see :class:`Fingberg`).
        reference_load_n: N, required with creep_stiffness_n.
        low_speed_ratio: r in (0, 1].
        kappa_s_per_m: rate of rise, s/m (>= 0).
        load_exponent: p in C ~ N^p (2/3).
    """

    level: float
    creep_stiffness_n: float | None = None
    reference_load_n: float | None = None
    low_speed_ratio: float = 0.8
    kappa_s_per_m: float = 10.0
    load_exponent: float = 2.0 / 3.0
    name: ClassVar[str] = 'friction_modifier'
    _SPEC: ClassVar[dict[str, _Param]] = {
        'level': _Param(0.0, 1.0, lo_open=True),
        'creep_stiffness_n': _CREEP, 'reference_load_n': _REF_LOAD,
        'low_speed_ratio': _Param(0.0, 1.0, lo_open=True),
        'kappa_s_per_m': _Param(0.0, None, unit='s/m'),
        'load_exponent': _EXPONENT}

    @property
    def initial_velocity_slope_s_per_m(self) -> float:
        """d mu_sliding / d v at v = 0, s/m (> 0: positive friction)."""
        return self.level * (1.0 - self.low_speed_ratio) * self.kappa_s_per_m

    def _level(self) -> float:
        return self.level

    def _velocity_factor(self, v: Array) -> tuple[Array, Array]:
        e = np.exp(-self.kappa_s_per_m * v)
        rise = 1.0 - self.low_speed_ratio
        return 1.0 - rise * e, rise * self.kappa_s_per_m * e


def fingberg_static_friction(
    shear_strength_wheel_pa: float, shear_strength_rail_pa: float,
    semi_axis_a_m: float, semi_axis_b_m: float, normal_load_n: float,
) -> float:
    """Stationary friction coefficient of De Beer 2003 eq. 1 (after Fingberg).

    mu0 = tau_R tau_W / (tau_R + tau_W) * pi a b / F0, with the shear
    strengths tau (4e8 - 6e8 Pa in the paper) and the Hertz semi-axes.
    """
    t_w = check_real('friction.shear_strength_wheel_pa', shear_strength_wheel_pa, 0.0, None, lo_open=True, unit='Pa')
    t_r = check_real('friction.shear_strength_rail_pa', shear_strength_rail_pa, 0.0, None, lo_open=True, unit='Pa')
    a = check_real('friction.semi_axis_a_m', semi_axis_a_m, 0.0, None, lo_open=True, unit='m')
    b = check_real('friction.semi_axis_b_m', semi_axis_b_m, 0.0, None, lo_open=True, unit='m')
    load = check_real('friction.normal_load_n', normal_load_n, 0.0, None, lo_open=True, unit='N')
    return t_r * t_w / (t_r + t_w) * math.pi * a * b / load


FrictionLaw = ConstantFriction | ShenHedrickElkins | Fingberg | StaticDynamic | PolachCurve | FrictionModifier

#: YAML ``law`` names and their classes.
FRICTION_LAWS: dict[str, type[_Law]] = {
    cls.name: cls
    for cls in (ShenHedrickElkins, Fingberg, StaticDynamic, PolachCurve, ConstantFriction,
                FrictionModifier, ReviewCreepCurve)
}


def friction_from_dict(data: Any, field: str = 'friction') -> FrictionLaw:
    """Build a friction law from its YAML mapping ``{law: NAME, PARAM: VALUE, ...}``.

    NAME is one of :data:`FRICTION_LAWS` (she, fingberg, static_dynamic,
    polach, constant, friction_modifier, review). Keys are strict: an unknown
    key, a missing required parameter or a value out of range raises
    :class:`ParameterError` naming ``<field>.<param>``. Parameters with a
    dataclass default may be omitted (e.g. load_exponent 2/3), except
    lambda_ratio and kappa_s_per_m once ``weakening: exponential`` is given.
    """
    if not isinstance(data, Mapping):
        raise ParameterError(field, data, 'a mapping with key law: ' + ', '.join(FRICTION_LAWS))
    name = check_choice(join(field, 'law'), data.get('law'), FRICTION_LAWS)
    cls = FRICTION_LAWS[name]
    defaults = {f.name: f.default for f in fields(cls)}
    required = [key for key in cls._SPEC if defaults[key] is MISSING]
    optional = [key for key in cls._SPEC if key not in required]
    check_keys(field, data, ['law'] + required, optional)
    if data.get('weakening') == 'exponential':
        # an exponential falling part is meaningless without its two parameters
        check_keys(field, data, ['law', 'weakening', 'lambda_ratio', 'kappa_s_per_m'], list(cls._SPEC))
    values = {key: data.get(key, defaults[key]) for key in cls._SPEC}
    law: Any = cls(**_check_params(cls, values, field))   # one of the FrictionLaw members by construction
    return law

