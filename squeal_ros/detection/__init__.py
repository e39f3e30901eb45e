"""Microphone signal processing for squeal detection (no ROS imports).

- :mod:`.audio`: block checks, calibration (Pa per unit), DC removal.
- :mod:`.spectrum`: streaming calibrated narrowband and one-third-octave spectra.
- :mod:`.levels`: A/C-weighting filters, LAeq, LAF(t), LAFmax, interval levels.
- :mod:`.passby`: pass-by summary (LAeq, LAFmax, LCpeak, one-third-octave Leq, squeal shares).
- :mod:`.recursion`: the linear recursions (scipy's second-order-section kernel, without scipy.signal).
- :mod:`.wavio`: WAV reading in blocks and writing (integer PCM and float; RF64 and FLAC read).
"""
from squeal_ros.detection.audio import (
    AudioConditioner,
    AudioConfig,
    BlockIssue,
    BlockReport,
    IssueKind,
    sensitivity_from_calibrator,
)
from squeal_ros.detection.levels import (
    LevelHistory,
    LevelSummary,
    TimeWeightedLevel,
    WeightingFilter,
    a_weighting_filter,
    laeq,
    lafmax,
)
from squeal_ros.detection.spectrum import (
    Frame,
    SpectrumConfig,
    StreamingSpectrum,
    interpolate_peak,
    window_enbw_bins,
)
from squeal_ros.detection.wavio import WavAudio, WavError, read_wav, write_wav

__all__ = [
    'AudioConditioner', 'AudioConfig', 'BlockIssue', 'BlockReport', 'Frame', 'IssueKind',
    'LevelHistory', 'LevelSummary', 'SpectrumConfig', 'StreamingSpectrum', 'TimeWeightedLevel',
    'WavAudio', 'WavError', 'WeightingFilter', 'a_weighting_filter', 'interpolate_peak', 'laeq',
    'lafmax', 'read_wav', 'sensitivity_from_calibrator', 'window_enbw_bins', 'write_wav',
]
