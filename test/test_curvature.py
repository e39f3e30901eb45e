"""R = V / yaw rate estimator: kinematics, first-order filter, thresholds, faults."""
import math

import numpy as np
import pytest

from squeal_ros.runtime.curvature import CurvatureConfig, CurvatureEstimator
from squeal_ros.validation import ParameterError, check_radius, check_speed


def feed(est, t, yaw, v):
    r = None
    for ti, wi in zip(t, yaw):
        r = est.update(ti, wi, v)
    return r


def test_constant_curve_gives_v_over_omega():
    # V = 10 m/s on R = 200 m: omega = V / R = 0.05 rad/s (rigid-body kinematics).
    # The filter starts from tangent track: after 30 time constants e^-30 of the step is left.
    est = CurvatureEstimator()
    t = np.arange(0, 30, 0.01)
    r = feed(est, t, np.full(t.size, 0.05), 10.0)
    assert r == pytest.approx(200.0, rel=1e-12)
    # A right-hand curve: same radius, negative curvature.
    est = CurvatureEstimator()
    assert feed(est, t, np.full(t.size, -0.05), 10.0) == pytest.approx(200.0)
    assert est.curvature_per_m == pytest.approx(-0.005)


def test_step_follows_first_order_time_constant():
    # Curvature step 0 -> 1/300 1/m: after tau it reaches 1 - 1/e of the step (closed form).
    tau = 0.5
    est = CurvatureEstimator(CurvatureConfig(time_constant_s=tau, max_radius_m=1.0e6))
    est.update(0.0, 0.0, 10.0)
    dt = 0.001
    t = np.arange(dt, tau + dt / 2, dt)
    feed(est, t, np.full(t.size, 10.0 / 300.0), 10.0)
    expected = (1.0 / 300.0) * (1.0 - math.exp(-1.0))
    assert est.curvature_per_m == pytest.approx(expected, rel=1e-3)


def test_noise_is_filtered_below_the_tangent_threshold():
    # Gyro noise 0.005 rad/s rms at 100 Hz, V = 10 m/s: raw curvature noise 5e-4 1/m; the 1 s
    # filter leaves sqrt(dt/(2 tau)) ~ 0.071 of it, 3.5e-5 1/m < 1/3000 m: tangent stays inf.
    rng = np.random.default_rng(3)
    est = CurvatureEstimator()
    t = np.arange(0, 60, 0.01)
    kappas = []
    for ti, w in zip(t, rng.normal(0.0, 0.005, t.size)):
        r = est.update(ti, w, 10.0)
        assert math.isinf(r)
        kappas.append(est.curvature_per_m)
    std = np.std(kappas[500:])
    assert std == pytest.approx(5e-4 * math.sqrt(0.01 / 2.0), rel=0.15)


def test_tangent_threshold_and_hysteresis():
    est = CurvatureEstimator(CurvatureConfig(time_constant_s=0.01, max_radius_m=1000.0, hysteresis=0.8))
    t = iter(np.arange(0, 100, 0.01))
    def hold(radius, n=200):
        return feed(est, [next(t) for _ in range(n)], [10.0 / radius] * n, 10.0)
    assert math.isinf(hold(1100.0))          # above max radius: tangent
    assert hold(900.0) == pytest.approx(900.0)   # enters the curve below 1000 m
    assert hold(1100.0) == pytest.approx(1100.0)  # stays in: 1/1100 > 0.8/1000
    assert math.isinf(hold(1300.0))          # 1/1300 < 0.8/1000: back to tangent


def test_low_speed_holds_estimate():
    est = CurvatureEstimator()
    t = np.arange(0, 30, 0.01)
    feed(est, t, np.full(t.size, 0.05), 10.0)
    # At 0.5 m/s a 0.01 rad/s bias would read as R = 50 m: the estimate is held instead.
    r = feed(est, t + 30.0, np.full(t.size, 0.01), 0.5)
    assert r == pytest.approx(200.0, rel=1e-6)


@pytest.mark.parametrize('yaw, speed, field', [(math.nan, 10.0, 'yaw_rate_rad_s'), (5.0, 10.0, 'yaw_rate_rad_s'),
                                               (0.01, -1.0, 'speed_m_s'), (0.01, 200.0, 'speed_m_s'),
                                               (0.01, math.inf, 'speed_m_s')])
def test_faults_rejected_state_kept(yaw, speed, field):
    est = CurvatureEstimator(CurvatureConfig(time_constant_s=0.01))
    feed(est, np.arange(0, 1, 0.01), [0.05] * 100, 10.0)
    with pytest.raises(ParameterError) as err:
        est.update(1.5, yaw, speed)
    assert err.value.field == field
    assert est.radius_m == pytest.approx(200.0)


def test_input_checks():
    assert check_speed(150.0) == 150.0
    assert math.isinf(check_radius(math.inf))
    for bad in (0.0, -3.0, math.nan):
        with pytest.raises(ParameterError):
            check_radius(bad)
    for bad in (math.nan, -0.1, 150.1):
        with pytest.raises(ParameterError):
            check_speed(bad)
