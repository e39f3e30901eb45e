"""The glide a wayside tone must show at its place in the Doppler window (doppler.consistent_ratios).

Checked against the exact retarded-time pass-by of :func:`synthetic.passby_received_frequency`,
an independent computation of the received frequency.
"""
import math

import numpy as np
import pytest

from squeal_ros.acoustics import SPEED_OF_SOUND_M_S as C
from squeal_ros.detection import synthetic as syn
from squeal_ros.detection.doppler import consistent_ratios, track_ratios

V, D = 8.33, 7.5


def inside(q, ratios):
    return any(lo <= q <= hi for lo, hi in ratios)


def test_glide_rate_at_the_closest_approach_is_m_v_over_d():
    # |d ln f / dt| = M (V/d) sin^3 theta / (1 - M cos theta): 2.7 %/s at the closest approach
    # (8.33 m/s, 7.5 m), 1.35 % in 0.5 s, ten bins of 5.86 Hz at 4 kHz.
    t = np.linspace(-0.01, 0.01, 3)
    f = syn.passby_received_frequency(t, 4000.0, V, D, 0.0)
    rate = abs(math.log(f[2] / f[0])) / 0.02
    assert rate == pytest.approx(V / C * V / D, rel=0.01)
    assert 0.026 < rate < 0.028
    # at cos theta = 0.5 (the wheel at x = -d / sqrt(3), approaching)
    x = -D / math.sqrt(3.0)
    f = syn.passby_received_frequency(x / V + np.array([-0.01, 0.01]), 4000.0, V, D, 0.0)
    m = V / C
    expected = m * V / D * (math.sqrt(0.75) ** 3) / (1 - m * 0.5)
    assert abs(math.log(f[1] / f[0])) / 0.02 == pytest.approx(expected, rel=0.03)


def test_a_flat_track_leaves_only_the_far_positions():
    # Change 0 over 1 s, tolerance 0.1 %, no allowance for speed or distance: the allowed ratios
    # are those of the positions whose exact glide over the last second is below 0.1 %.
    tol = 1e-3
    ratios = consistent_ratios(1.0, 0.0, tol, V, D, speed_tolerance_rel=0.0, distance_factor=1.0)
    assert not inside(1.0, ratios)
    assert inside(1.0 / (1.0 - V / C), ratios) and inside(1.0 / (1.0 + V / C), ratios)
    t_end = np.linspace(-12.0, 12.0, 2401)
    f_end = syn.passby_received_frequency(t_end, 1.0, V, D, 0.0)
    change = np.abs(np.log(f_end / syn.passby_received_frequency(t_end - 1.0, 1.0, V, D, 0.0)))
    allowed_q = f_end[change <= tol]
    checked = 0
    for q, ch in zip(f_end, change):
        if ch < 0.8 * tol:
            assert inside(q, ratios), (q, ch)
            checked += 1
        elif ch > 1.5 * tol and np.min(np.abs(allowed_q / q - 1.0)) > 1.2 * tol:
            # gliding faster than the track, and farther than the tolerance from every ratio
            # a consistent position gives: refused
            assert not inside(q, ratios), (q, ch)
            checked += 1
    assert checked > 1000


def test_the_wheel_of_a_real_pass_by_is_always_allowed():
    # Wheels at 3-15 m (up to twice the configured 7.5 m), at 0.9-1.1 V, anywhere from -4 d to
    # +4 d, tracks of 0.3-3 s: the ratio heard at the track's end (and at its start) lies in the
    # ratios its exact change allows, with only a 0.01 % tolerance.
    rng = np.random.default_rng(7)
    for _ in range(400):
        d = rng.uniform(3.0, 15.0)
        v = V * rng.uniform(0.9, 1.1)
        span = rng.uniform(0.3, 3.0)
        t_end = rng.uniform(-4.0, 4.0) * d / v
        f = syn.passby_received_frequency(np.array([t_end - span, t_end]), 1.0, v, d, 0.0)
        change = abs(math.log(f[1] / f[0]))
        assert inside(f[1], consistent_ratios(span, change, 1e-4, V, D)), (d, v, span, t_end)
        assert inside(f[0], consistent_ratios(span, change, 1e-4, V, D, after_s=span)), (d, v, span, t_end)


def test_track_ratios_from_a_noisy_track():
    # A flat tone with 0.3 Hz jitter at 4 kHz over 1.2 s: the centre of the window is refused;
    # the same frames of a real pass-by through its closest approach keep its ratio allowed.
    rng = np.random.default_rng(3)
    t = np.arange(0.0, 1.2, 0.05)
    flat = 4000.0 + rng.normal(0.0, 0.3, t.size)
    r = track_ratios(t, flat, V, D, 5.86)
    assert r is not None and not inside(1.0, r)
    f = syn.passby_received_frequency(t, 4000.0, V, D, 0.9) + rng.normal(0.0, 0.3, t.size)
    r = track_ratios(t, f, V, D, 5.86)
    assert r is not None and inside(f[-1] / 4000.0, r)
    assert track_ratios(t, flat, 0.0, D, 5.86) is None          # speed unknown: nothing to judge
    assert track_ratios(t[:5], flat[:5], V, D, 5.86) is None    # 0.2 s: too short
