"""The detector run shared by the matching tests: 100 ms blocks, predicted tones and a speed set first."""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from squeal_ros.detection.decision import Request
from squeal_ros.detection.detector import Detector, DetectorConfig
from squeal_ros.detection.matching import MatchingConfig, PredictedTone
from squeal_ros.detection.tracking import Event


def run_squeal(x: np.ndarray, tones: Sequence[PredictedTone], speed: float,
               mounting: str = 'wayside') -> tuple[list[Event], list[Request]]:
    """(tonal events, requests) of a Detector fed ``x`` (Pa, 48 kHz) in 100 ms blocks; ``speed`` in m/s.

    Tonal events: those of kind 'squeal' and 'struck' (a struck tone is a tonal event that is no squeal)."""
    det = Detector(DetectorConfig(matching=MatchingConfig(mounting=mounting)))
    det.set_predicted(tones)
    det.set_speed(speed)
    events, requests = [], []
    for i in range(0, x.size, 4800):
        u = det.push(x[i:i + 4800])
        events += u.events
        requests += u.requests
    u = det.finish()
    return [e for e in events + list(u.events) if e.kind in ('squeal', 'struck')], requests + list(u.requests)
