"""ROS-free node logic: input monitors, coalesced prediction, bounded audio intake, detection rows."""
import math
from types import SimpleNamespace

import numpy as np
import pytest

from squeal_ros.runtime.detector_core import detection_rows
from squeal_ros.runtime.intake import AudioIntake
from squeal_ros.runtime.monitor import InputMonitor
from squeal_ros.runtime.predictor_core import PredictorCore
from squeal_ros.wire import DETECTION_COLUMNS


def test_input_monitor_age_rate_and_rejects():
    m = InputMonitor('speed', timeout_s=2.0, rate_window_s=2.0)
    assert math.isinf(m.age_s(0.0)) and not m.fresh(0.0)
    for i in range(100):               # 50 Hz for 2 s
        m.accept(i * 0.02, 10.0 + i)
    assert m.rate_hz(1.99) == pytest.approx(50.0, abs=0.5)
    m.reject(2.0, 'speed_m_s = nan is invalid')
    assert m.value == 109.0            # last good value kept
    assert m.rejected == 1 and m.received == 101
    assert m.age_s(3.0) == pytest.approx(3.0 - 1.98)
    assert m.fresh(3.9) and not m.fresh(4.0)
    assert m.recent_error(4.0, 5.0).startswith('speed_m_s') and m.recent_error(8.0, 5.0) == ''
    assert m.summary(3.0)['speed rejected'] == '1'


class Counting:
    """predict(v, R, fm) = [[v, 1/R, fm]] counting the calls."""

    def __init__(self):
        self.calls = []

    def __call__(self, v, r, fm):
        self.calls.append((v, r, fm))
        return np.array([[v, 0.0 if math.isinf(r) else 1.0 / r, float(fm)]])


def test_100hz_noisy_input_runs_the_model_once():
    f = Counting()
    core = PredictorCore(f, speed_tolerance_m_s=0.25, radius_tolerance=0.02)
    rng = np.random.default_rng(0)
    for v, r in zip(8.333 + rng.uniform(-0.1, 0.1, 100), 150.0 * (1 + rng.uniform(-0.009, 0.009, 100))):
        rows, _ = core.update(v, r, False)
    assert len(f.calls) == 1 and core.reused == 99
    # The rows are those of the first point (the result is reused, not recomputed).
    assert rows[0, 0] == f.calls[0][0]


def test_changes_beyond_tolerance_and_cache():
    f = Counting()
    core = PredictorCore(f, speed_tolerance_m_s=0.25, radius_tolerance=0.02)
    core.update(8.0, 150.0, False)
    assert core.update(8.3, 150.0, False)[1] is True      # 0.3 m/s > 0.25
    assert core.update(8.3, 154.0, False)[1] is True      # curvature change 2.6 % > 2 %
    assert core.update(8.3, 154.0, True)[1] is True       # friction modifier switched on
    assert len(f.calls) == 4
    rows, changed = core.update(8.0, 150.0, False)        # back to the first point: cache hit
    assert changed and len(f.calls) == 4 and core.cache_hits == 1
    assert rows[0, 1] == pytest.approx(1 / 150.0)
    # Tangent track: curvature 0, one bin; a curve after it is a change.
    core.update(8.0, math.inf, False)
    assert core.update(8.0, math.inf, False)[1] is False
    assert core.update(8.0, 5000.0, False)[1] is True


def test_model_error_keeps_last_result():
    def bad(v, r, fm):
        raise ValueError('curve too sharp')
    core = PredictorCore(bad)
    with pytest.raises(ValueError):
        core.update(5.0, 10.0, False)
    assert core.rows is None and core.point is None


def test_intake_numbers_real_time_stream_with_jitter():
    fs, n = 48000.0, 4800
    intake = AudioIntake(fs, max_blocks=100, gap_tolerance_s=0.25)
    rng = np.random.default_rng(1)
    for k in range(50):   # 100 ms blocks arriving with up to 50 ms jitter
        intake.offer(0.1 * (k + 1) + rng.uniform(0, 0.05), np.zeros(n, np.float32))
    firsts = [intake.take().first_sample for _ in range(50)]
    assert firsts == [k * n for k in range(50)] and intake.gaps == 0


def test_intake_gap_jumps_by_missing_time():
    fs, n = 48000.0, 4800
    intake = AudioIntake(fs, max_blocks=100, gap_tolerance_s=0.25)
    for k in range(10):
        intake.offer(0.1 * (k + 1), np.zeros(n, np.float32))
    # 1 s without audio, then the stream goes on at its pace: time was lost.
    for k in range(4):
        intake.offer(2.1 + 0.1 * k, np.zeros(n, np.float32))
    blocks = [intake.take() for _ in range(14)]
    assert intake.gaps == 1 and intake.stalls == 0
    assert blocks[10].first_sample - 10 * n == pytest.approx(1.0 * fs, abs=2)
    assert [b.first_sample for b in blocks[10:]] == [blocks[10].first_sample + k * n for k in range(4)]


def test_intake_stall_then_burst_is_no_gap():
    # The subscriber was not scheduled for 0.4 s: the four blocks of that time arrive
    # together, late, then the stream is on time again. Nothing is missing.
    fs, n = 24000.0, 2400
    intake = AudioIntake(fs, max_blocks=100, gap_tolerance_s=0.25)
    arrivals = [0.1 * (k + 1) for k in range(10)] + [1.4 + 0.001 * k for k in range(4)] + [1.5, 1.6]
    for t in arrivals:
        intake.offer(t, np.zeros(n, np.float32))
    firsts = [intake.take().first_sample for _ in range(len(arrivals))]
    assert firsts == [k * n for k in range(len(arrivals))]
    assert intake.gaps == 0 and intake.stalls == 1


def test_intake_late_last_block_is_released_by_take():
    fs, n = 24000.0, 2400
    intake = AudioIntake(fs, max_blocks=100, gap_tolerance_s=0.25)
    for k in range(5):
        intake.offer(0.1 * (k + 1), np.zeros(n, np.float32))
    intake.offer(1.6, np.zeros(n, np.float32))   # 1 s late, and nothing after it
    assert [intake.take().first_sample for _ in range(5)] == [k * n for k in range(5)]
    assert intake.take(now_s=1.7) is None and len(intake) == 1   # held: might be a stall
    block = intake.take(now_s=1.9)                                 # waited gap_tolerance_s: lost time
    assert block.first_sample == 5 * n + round(1.0 * fs) and intake.gaps == 1 and len(intake) == 0


def test_intake_burst_drops_oldest_and_counts():
    fs, n = 48000.0, 4800
    intake = AudioIntake(fs, max_blocks=8)
    for k in range(100):   # 10 s of audio in 1 s: 10x real time, nobody takes
        intake.offer(0.01 * k, np.full(n, k, np.float32))
    assert len(intake) == 8 and intake.high_water == 8
    assert intake.dropped_blocks == 92 and intake.dropped_samples == 92 * n
    kept = [intake.take() for _ in range(8)]
    assert [int(b.samples[0]) for b in kept] == list(range(92, 100))
    assert intake.gaps == 0  # early arrivals are never gaps


def test_detection_rows_from_tracks():
    frame = SimpleNamespace(time_s=3.0, tone_frequencies_hz=(1170.5, 2341.0), tone_prominences_db=(28.0, 12.0))
    tracks = [
        SimpleNamespace(confirmed=True, last_s=3.0, frequency_hz=1170.5, level_db=85.0, start_s=1.0,
                        matched_frequency_hz=1170.4),
        SimpleNamespace(confirmed=False, last_s=3.0, frequency_hz=2341.0, level_db=70.0, start_s=2.9,
                        matched_frequency_hz=None),
        SimpleNamespace(confirmed=True, last_s=2.9, frequency_hz=500.0, level_db=60.0, start_s=0.5,
                        matched_frequency_hz=None),
    ]
    rows = detection_rows(tracks, frame, stream_now_s=3.1, clock_now_s=1000.0)
    assert rows.shape == (1, len(DETECTION_COLUMNS))
    # start on the node clock: 1000 - (3.1 - 1.0)
    assert rows[0].tolist() == [1170.5, 85.0, 28.0, 1170.4, pytest.approx(997.9)]
    assert detection_rows(tracks, None, 0.0, 0.0).shape == (0, 5)


def test_logic_modules_do_not_import_rclpy():
    import subprocess
    import sys
    code = ('import sys, squeal_ros.nodes, squeal_ros.runtime, squeal_ros.runtime.curvature, squeal_ros.runtime.lubrication; '
            'print("rclpy" in sys.modules)')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == 'False'


def test_intake_hold_is_bounded_by_the_queue():
    # 1 s of lost time, then the stream at 100x real time: still late when more blocks than the
    # queue holds have come, so the hold ends there, as a gap, without waiting gap_tolerance_s.
    fs, n = 24000.0, 2400
    intake = AudioIntake(fs, max_blocks=4, gap_tolerance_s=0.25)
    for k in range(3):
        intake.offer(0.1 * (k + 1), np.zeros(n, np.float32))
        assert intake.take().first_sample == k * n
    for k in range(5):                       # lateness 1.0, 0.901, ..., 0.604 s
        intake.offer(1.4 + 0.001 * k, np.zeros(n, np.float32))
    assert intake.gaps == 1 and intake.stalls == 0
    firsts = [b.first_sample for b in iter(intake.take, None)]
    # the smallest lateness seen is the lost time; the queue kept the newest 4 blocks
    assert intake.gap_samples == round(0.604 * fs) and intake.dropped_blocks == 1
    assert firsts == [3 * n + intake.gap_samples + k * n for k in range(1, 5)]
