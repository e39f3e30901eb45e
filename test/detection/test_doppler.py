"""Tests of the glide fit's numerics in squeal_ros.detection.doppler."""
import numpy as np

from squeal_ros.detection import doppler


def test_fit_grid_helpers_are_numpys_arithmetic():
    # The glide fit builds its refined grids with its own linspace and fits in place: the same
    # numbers as np.linspace and as the least squares written out with numpy's own temporaries.
    rng = np.random.default_rng(11)
    for _ in range(2000):
        a, b = (float(rng.normal() * 10.0 ** rng.uniform(-4, 4)) for _ in range(2))
        n = int(rng.integers(2, 30))
        assert np.array_equal(doppler._linspace(a, b, n), np.linspace(a, b, n))
    assert np.array_equal(doppler._linspace(1.0, 1.0, 9), np.linspace(1.0, 1.0, 9))
    t = np.arange(60) * 0.05
    y = 1.0 / doppler.passby_curve(t, 2000.0, 0.04, 1.4, 0.6)
    t0s, taus = np.linspace(-1.0, 4.0, 25), np.exp(np.linspace(-4.0, 2.0, 16))
    cost, a_, b_ = doppler._linear_fit(t, y, t0s, taus)
    u = (t[None, None, :] - t0s[:, None, None]) / taus[None, :, None]
    s = u / np.sqrt(1.0 + u * u)
    ds = s - s.mean(axis=2)[..., None]
    cov = ds @ (y - y.mean())
    var = np.einsum('ijk,ijk->ij', ds, ds)
    assert np.array_equal(b_, cov / var)
    assert np.array_equal(cost, np.sum((y - y.mean()) ** 2) - cov * (cov / var))
    # and the grid minimum is the true pass time and time scale
    i, j = np.unravel_index(np.argmin(cost), cost.shape)
    assert abs(t0s[i] - 1.4) <= t0s[1] - t0s[0] and taus[j - 1] < 0.6 < taus[j + 1]
