"""Coalesced, cached evaluation of the squeal prediction for the operating point a train reports.

The one prediction cache of the package: the predictor node and the offline
analysis both run :class:`PredictorCore` around an uncached model call.
"""
from __future__ import annotations

import math
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from squeal_ros.validation import check_fields, spec

__all__ = ['PredictorCore', 'PredictorCoreConfig']


@dataclass(frozen=True)
class PredictorCoreConfig:
    """When a new prediction is made, and how many are kept (the predictor node's parameters of the same names)."""

    speed_tolerance_m_s: float = spec(0.25, 'speed change that triggers a new prediction', 'm/s', 0.0, 10.0,
                                      lo_open=True)
    radius_tolerance: float = spec(0.02, 'relative change of curvature 1/R that triggers a new prediction', '',
                                   0.0, 1.0, lo_open=True)
    cache_size: int = spec(64, 'operating points whose predictions are kept', '', 1, 100000)

    def __post_init__(self) -> None:
        check_fields(self, 'predictor')


_DEFAULT = PredictorCoreConfig()


def _curvature(radius_m: float) -> float:
    return 0.0 if math.isinf(radius_m) else 1.0 / radius_m


class PredictorCore:
    """Coalesced, cached evaluation of an expensive prediction.

    The operating point (speed, radius, friction-modifier state) is compared
    with the point of the last result: a speed change above
    ``speed_tolerance_m_s`` or a relative curvature (1/R) change above
    ``radius_tolerance`` (or a change of the friction-modifier state) counts
    as a change; otherwise the last result is reused. A change first looks
    in a small LRU cache keyed on the point rounded to the tolerances, so
    returning to a recent point costs nothing.

    Args:
        predict: ``predict(speed_m_s, radius_m, fm_on) -> rows`` (2-D array).
        speed_tolerance_m_s: speed change that triggers a new prediction, m/s.
        radius_tolerance: relative change of curvature 1/R that triggers one.
        cache_size: results kept.
    """

    def __init__(self, predict: Callable[[float, float, bool], NDArray[np.float64]],
                 speed_tolerance_m_s: float = _DEFAULT.speed_tolerance_m_s,
                 radius_tolerance: float = _DEFAULT.radius_tolerance, cache_size: int = _DEFAULT.cache_size) -> None:
        self._predict = predict
        cfg = PredictorCoreConfig(speed_tolerance_m_s, radius_tolerance, cache_size)   # checks the ranges
        self.speed_tolerance_m_s = float(cfg.speed_tolerance_m_s)
        self.radius_tolerance = float(cfg.radius_tolerance)
        self.cache_size = int(cfg.cache_size)
        self._cache: OrderedDict[tuple, NDArray[np.float64]] = OrderedDict()
        self.point: tuple[float, float, bool] | None = None
        self.rows: NDArray[np.float64] | None = None
        self.computed = 0
        self.cache_hits = 0
        self.reused = 0

    def clear(self) -> None:
        """Forget the cache and the last result (e.g. after a model change)."""
        self._cache.clear()
        self.point = None
        self.rows = None

    def changed(self, speed_m_s: float, radius_m: float, fm_on: bool) -> bool:
        """Whether the point differs from the last result's beyond the tolerances."""
        if self.point is None:
            return True
        v0, r0, fm0 = self.point
        if fm_on != fm0 or abs(speed_m_s - v0) > self.speed_tolerance_m_s:
            return True
        k0, k1 = _curvature(r0), _curvature(radius_m)
        return abs(k1 - k0) > self.radius_tolerance * max(k0, k1)

    def _key(self, speed_m_s: float, radius_m: float, fm_on: bool) -> tuple:
        k = _curvature(radius_m)
        # log-spaced curvature bins of relative width radius_tolerance; tangent track is its own bin
        kbin = None if k == 0.0 else round(math.log(k) / math.log1p(self.radius_tolerance))
        return round(speed_m_s / self.speed_tolerance_m_s), kbin, bool(fm_on)

    def update(self, speed_m_s: float, radius_m: float, fm_on: bool) -> tuple[NDArray[np.float64], bool]:
        """The rows at this point and whether they are new (a change was seen).

        Exceptions of ``predict`` propagate; the last result is then kept.
        """
        if not self.changed(speed_m_s, radius_m, fm_on):
            self.reused += 1
            assert self.rows is not None
            return self.rows, False
        key = self._key(speed_m_s, radius_m, fm_on)
        rows = self._cache.get(key)
        if rows is None:
            rows = np.asarray(self._predict(speed_m_s, radius_m, fm_on), dtype=np.float64)
            self.computed += 1
            self._cache[key] = rows
            while len(self._cache) > self.cache_size:
                self._cache.popitem(last=False)
        else:
            self.cache_hits += 1
            self._cache.move_to_end(key)
        self.point = (speed_m_s, radius_m, bool(fm_on))
        self.rows = rows
        return rows, True
