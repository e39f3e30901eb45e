"""The detector configuration of a recording, shared by squeal-detect and squeal-analyze.

One file must give one result in both tools: the same calibration (dB re
20 uPa with a sensitivity, dBFS without), the same clipping threshold and the
same level floor of the tonal and flanging rules. No ROS imports.
"""
from __future__ import annotations

from dataclasses import replace
from typing import Any

from squeal_ros.detection.detector import DetectorConfig
from squeal_ros.detection.wavio import DEFAULT_MIN_LEVEL, LevelCalibration
from squeal_ros.validation import check_real
from squeal_ros.wire import EVENT_KEYS, EVENT_LEVEL_KEYS


def detector_config(sample_rate_hz: float, cal: LevelCalibration, min_level_db: float | None = None,
                    base: DetectorConfig | None = None) -> DetectorConfig:
    """``base`` (default: DetectorConfig()) at this rate, calibration, clipping threshold and level floor.

    Args:
        sample_rate_hz: sample rate, Hz.
        cal: from :func:`squeal_ros.detection.wavio.level_calibration`.
        min_level_db: minimum tone and flanging level in the calibration's
            reference, dB; None: :data:`~squeal_ros.detection.wavio.DEFAULT_MIN_LEVEL`
            (30 dB re 20 uPa, -100 dBFS).
    """
    min_level = DEFAULT_MIN_LEVEL[cal.level_reference] if min_level_db is None else check_real(
        '--min-level', min_level_db, -300.0, 200.0, unit='dB')
    base = base or DetectorConfig()
    return replace(base, sample_rate_hz=sample_rate_hz, sensitivity_pa_per_unit=cal.sensitivity_pa_per_unit,
                   full_scale=cal.clip_full_scale, tonal=replace(base.tonal, min_level_db=min_level),
                   flanging=replace(base.flanging, min_level_db=min_level))


def event_json(e: Any, levels: dict[str, Any] | None, level_reference: str) -> dict[str, Any]:
    """One event record of both tools: the keys of :data:`~squeal_ros.wire.EVENT_KEYS` in that order.

    Args:
        e: a :class:`~squeal_ros.detection.tracking.Event` (its ``to_dict`` gives the detector's keys).
        levels: from :func:`squeal_ros.detection.passby.event_levels`, or None (levels null).
        level_reference: 'dB re 20 uPa' or 'dBFS'.
    """
    d = dict(e.to_dict())
    for k in EVENT_LEVEL_KEYS[:-1]:
        v = None if levels is None else levels.get(k)
        d[k] = None if v is None else round(float(v), 2)
    d['level_reference'] = level_reference
    return {k: d.get(k) for k in EVENT_KEYS}
