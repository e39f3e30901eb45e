"""The detector configuration of a recording, shared by squeal-detect and squeal-analyze.

One file must give one result in both tools: the same calibration (dB re
20 uPa with a sensitivity, dBFS without), the same clipping threshold and the
same level floor of the tonal and flanging rules. No ROS imports.
"""
from __future__ import annotations

from dataclasses import replace

from squeal_ros.detection.detector import DetectorConfig
from squeal_ros.detection.wavio import DEFAULT_MIN_LEVEL, LevelCalibration
from squeal_ros.validation import check_real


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
