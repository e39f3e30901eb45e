"""Curve radius from a yaw rate and the train speed (onboard use).

On a curve of radius R a vehicle running at speed V turns at the yaw rate
``omega = V / R`` (rigid-body kinematics of a vehicle following the track
centre line), so ``R = V / omega``. The estimator filters the *curvature*
``kappa = omega / V`` (1/m) rather than the radius: curvature is finite
and continuous through tangent track (kappa = 0) and transitions (clothoids
have a curvature linear in distance), while R jumps to infinity.

Filter and thresholds (all in :class:`CurvatureConfig`):

- First-order low-pass on kappa, ``kappa_f += (1 - exp(-dt / tau)) (kappa -
  kappa_f)`` with the time constant ``time_constant_s`` (default 1 s). With
  a gyro noise density of about 0.005 rad/s rms at 100 Hz and V = 10 m/s the
  raw curvature noise is 5e-4 1/m; the filter reduces it by about
  ``sqrt(dt / (2 tau))`` = 0.07 to 3.5e-5 1/m, well under the tangent
  threshold below.
  The filter starts from tangent track (kappa_f = 0) and converges in a
  few time constants.
- Below ``min_speed_m_s`` (default 2 m/s) the ratio omega / V is ill
  conditioned (a small gyro bias becomes a large curvature): the filter state
  is held, the last radius is kept.
- Tangent track: ``|kappa_f| < 1 / max_radius_m`` (default 3000 m, well
  above the 150-1000 m curves where squeal occurs) gives ``R = inf``. A
  hysteresis factor (default 0.8) avoids flicker at the threshold: once in
  a curve, the estimate returns to tangent only below ``0.8 / max_radius_m``.
- Yaw rates above ``max_yaw_rate_rad_s`` (default 1 rad/s: R = 10 m at
  10 m/s, far tighter than any railway curve) are rejected as faults.

The radius is reported unsigned (the squeal model needs its size); the
sign of the curvature (positive: curve to the left, REP-103 z up) is kept in
:attr:`CurvatureEstimator.curvature_per_m`. No ROS imports here.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from squeal_ros.validation import ParameterError, check_fields, check_real, check_speed, spec

__all__ = ['CurvatureConfig', 'CurvatureEstimator']


@dataclass(frozen=True)
class CurvatureConfig:
    """Filter and thresholds of the radius estimate.

    Attributes:
        time_constant_s: low-pass time constant on curvature, s.
        min_speed_m_s: below this speed the estimate is held, m/s.
        max_radius_m: radii above this are tangent track (inf), m.
        hysteresis: return to tangent below ``hysteresis / max_radius_m`` (0 < h <= 1).
        max_yaw_rate_rad_s: larger |yaw rate| is rejected as a fault, rad/s.
    """

    time_constant_s: float = spec(1.0, 'low-pass time constant on curvature 1/R', 's', 0.0, 60.0, lo_open=True)
    min_speed_m_s: float = spec(2.0, 'below this speed the radius is held (yaw rate / V ill conditioned)', 'm/s',
                                0.1, 50.0)
    max_radius_m: float = spec(3000.0, 'radii above this are tangent track (published as +inf)', 'm', 10.0, 1.0e6)
    hysteresis: float = spec(0.8, 'a curve returns to tangent below hysteresis / max_radius_m', '', 0.0, 1.0,
                             lo_open=True)
    max_yaw_rate_rad_s: float = spec(1.0, 'larger |yaw rate| is rejected as a fault', 'rad/s', 0.0, 10.0,
                                     lo_open=True)

    def __post_init__(self) -> None:
        check_fields(self, 'curvature')


class CurvatureEstimator:
    """Streaming ``R = V / omega`` with a low-pass on curvature.

    Args:
        config: the :class:`CurvatureConfig`.
    """

    def __init__(self, config: CurvatureConfig | None = None) -> None:
        self.config = config if config is not None else CurvatureConfig()
        if not isinstance(self.config, CurvatureConfig):
            raise ParameterError('config', type(config).__name__, 'a CurvatureConfig')
        self.reset()

    def reset(self) -> None:
        """Forget the filter state (next sample initialises it)."""
        self._kappa: float | None = None
        self._t: float | None = None
        self._in_curve = False

    @property
    def curvature_per_m(self) -> float | None:
        """Filtered signed curvature, 1/m (positive: left-hand curve), or None before the first sample."""
        return self._kappa

    @property
    def radius_m(self) -> float | None:
        """Current unsigned radius estimate, m (inf on tangent track), or None before the first sample."""
        if self._kappa is None:
            return None
        return abs(1.0 / self._kappa) if self._in_curve else math.inf

    def update(self, time_s: float, yaw_rate_rad_s: float, speed_m_s: float) -> float | None:
        """Feed one yaw-rate sample with the current speed; return the radius estimate, m.

        Args:
            time_s: sample time, s (non-decreasing; an older sample is ignored).
            yaw_rate_rad_s: yaw rate about the vertical (z up), rad/s.
            speed_m_s: train speed, m/s.

        Raises:
            ParameterError: NaN/infinite/absurd yaw rate or speed (the state is unchanged).
        """
        cfg = self.config
        t = check_real('time_s', time_s, unit='s')
        w = check_real('yaw_rate_rad_s', yaw_rate_rad_s, -cfg.max_yaw_rate_rad_s, cfg.max_yaw_rate_rad_s,
                       unit='rad/s')
        v = check_speed(speed_m_s)
        if self._t is not None and t <= self._t:
            return self.radius_m
        if v < cfg.min_speed_m_s:
            # omega / V is ill conditioned at standstill: hold the estimate, keep the time base.
            self._t = t
            return self.radius_m
        kappa = w / v
        if self._kappa is None or self._t is None:
            # Start from tangent track: a single raw gyro sample is too noisy to start from.
            self._kappa = 0.0
        else:
            alpha = 1.0 - math.exp(-(t - self._t) / cfg.time_constant_s)
            self._kappa += alpha * (kappa - self._kappa)
        self._t = t
        enter = 1.0 / cfg.max_radius_m
        leave = cfg.hysteresis / cfg.max_radius_m
        mag = abs(self._kappa)
        self._in_curve = mag >= leave if self._in_curve else mag >= enter
        return self.radius_m
