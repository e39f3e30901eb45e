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


def test_consistent_ratios_with_kept_positions_are_the_formula_written_out():
    # consistent_ratios keeps the positions and ratios of each (distance, Mach number): interleaved
    # configurations give the ratios of the module's formula computed afresh, bit for bit.
    c_sound = doppler.SPEED_OF_SOUND_M_S

    def plain(span, change_rel, tol, v, d, after, v_tol, factor):
        v_slow, d_far = v * (1.0 - v_tol), d * factor
        mach = v_slow / c_sound
        cos = np.linspace(-1.0, 1.0, 401)
        x = -d_far * cos[1:-1] / np.sqrt(1.0 - cos[1:-1] ** 2)
        before = max(span - after, 0.0)
        cos_end, cos_start = -(x + v_slow * after) / np.hypot(x + v_slow * after, d_far), \
            -(x - v_slow * before) / np.hypot(x - v_slow * before, d_far)
        ok = np.r_[True, np.abs(np.log1p(-mach * cos_end) - np.log1p(-mach * cos_start)) <= change_rel + tol, True]
        ratio = 1.0 / (1.0 - mach * cos)
        out = []
        i = 0
        while i < ok.size:
            if not ok[i]:
                i += 1
                continue
            j = i
            while j < ok.size and ok[j]:
                j += 1
            lo = 0.0 if i == 0 else float(ratio[i]) / (1.0 + tol)
            hi = np.inf if j == ok.size else float(ratio[j - 1]) * (1.0 + tol)
            if out and lo <= out[-1][1]:
                out[-1] = (out[-1][0], hi)
            else:
                out.append((lo, hi))
            i = j
        return tuple(out)

    rng = np.random.default_rng(3)
    n_split = 0
    for _ in range(300):
        args = (float(rng.uniform(0.3, 3.0)), float(rng.uniform(0.0, 0.04)), float(rng.uniform(0.0005, 0.005)),
                float(rng.choice([5.0, 8.33, 20.0])), float(rng.choice([3.0, 7.5])), float(rng.uniform(0.0, 1.0)),
                0.1, float(rng.choice([1.0, 2.0])))
        got = doppler.consistent_ratios(*args[:5], after_s=args[5], speed_tolerance_rel=args[6],
                                        distance_factor=args[7])
        assert got == plain(*args)
        n_split += len(got) > 1
    assert n_split > 0   # some tracks glide too little for the middle of the window
