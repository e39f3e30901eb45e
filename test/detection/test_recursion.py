"""squeal_ros.detection.recursion against scipy.signal: the same kernel, the same numbers."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy import signal

from squeal_ros.detection import recursion
from squeal_ros.detection.levels import a_weighting_filter

ROOT = Path(__file__).resolve().parents[2]
CUTS = (1, 2, 1000, 4097, 30000, 77777)


def _blocks(x):
    return np.split(x, [c for c in CUTS if c < x.size])


def _stable_sections(rng, n):
    """n random second-order sections with poles and zeros inside the unit circle."""
    rows = []
    for _ in range(n):
        r, t = rng.uniform(0.2, 0.999), rng.uniform(0.0, np.pi)
        rz, tz = rng.uniform(0.0, 1.2), rng.uniform(0.0, np.pi)
        rows.append([rng.uniform(0.5, 2.0), -2 * rz * np.cos(tz), rz * rz, 1.0, -2 * r * np.cos(t), r * r])
    return np.array(rows)


@pytest.mark.parametrize('case', ['A', 'C', 'random'])
def test_sosfilt_is_bit_identical_to_scipy_with_state_carried_over_blocks(case):
    rng = np.random.default_rng(3)
    sos = _stable_sections(rng, 5) if case == 'random' else a_weighting_filter(48000.0, case)
    x = rng.standard_normal(100000) * 3.0
    zi_ours = rng.standard_normal((sos.shape[0], 2))
    zi_ref = zi_ours.copy()
    ours, ref = [], []
    for block in _blocks(x):
        y, zi_ours = recursion.sosfilt(sos, block, zi_ours)
        ours.append(y)
        y_ref, zi_ref = signal.sosfilt(sos, block, zi=zi_ref)
        ref.append(y_ref)
    assert np.array_equal(np.concatenate(ours), np.concatenate(ref))
    assert np.array_equal(zi_ours, zi_ref)


@pytest.mark.parametrize('b0, b1, a1', [(0.01, 0.0, -0.99), (1.0, 0.0, -0.9999), (0.999, -0.999, -0.998)])
def test_first_order_is_bit_identical_to_lfilter(b0, b1, a1):
    """The F time weighting, the sub-block recursion and the DC high-pass (with its zero)."""
    x = np.random.default_rng(4).standard_normal(60000) ** 2
    z_ours, z_ref = 0.25, np.array([0.25])
    ours, ref = [], []
    for block in _blocks(x):
        y, z_ours = recursion.first_order(b0, b1, a1, block, z_ours)
        ours.append(y)
        y_ref, z_ref = signal.lfilter([b0, b1] if b1 else [b0], [1.0, a1], block, zi=z_ref)
        ref.append(y_ref)
    assert np.array_equal(np.concatenate(ours), np.concatenate(ref))
    assert z_ours == z_ref[0]


def test_inputs_are_not_modified_and_read_only_sections_are_taken():
    sos = a_weighting_filter(16000.0)
    sos.flags.writeable = False
    x = np.linspace(-1.0, 1.0, 500)
    zi = np.full((sos.shape[0], 2), 0.1)
    x0, zi0 = x.copy(), zi.copy()
    y, zf = recursion.sosfilt(sos, x, zi)
    assert np.array_equal(x, x0) and np.array_equal(zi, zi0)
    assert np.array_equal(y, signal.sosfilt(sos.copy(), x, zi=zi)[0]) and not np.array_equal(zf, zi)


def test_empty_block_keeps_the_state_and_bad_shapes_raise():
    sos = a_weighting_filter(48000.0, 'C')
    zi = np.ones((sos.shape[0], 2))
    y, zf = recursion.sosfilt(sos, np.zeros(0), zi)
    assert y.size == 0 and np.array_equal(zf, zi)
    with pytest.raises(ValueError, match='zi'):
        recursion.sosfilt(sos, np.zeros(10), np.zeros((2, 2)))
    with pytest.raises(ValueError, match='1-D'):
        recursion.sosfilt(sos, np.zeros((2, 10)), zi)
    with pytest.raises(ValueError, match='sos'):
        recursion.sosfilt(np.ones(6), np.zeros(10), zi)


def test_fallback_through_scipy_signal_gives_the_same_results(monkeypatch):
    assert recursion.uses_kernel()   # here scipy.signal is imported: its kernel is taken
    sos = a_weighting_filter(44100.0)
    x = np.random.default_rng(5).standard_normal(5000)
    zi = np.zeros((sos.shape[0], 2))
    direct = recursion.sosfilt(sos, x, zi)
    monkeypatch.setattr(recursion, '_kernel', lambda: None)
    fallback = recursion.sosfilt(sos, x, zi)
    assert np.array_equal(direct[0], fallback[0]) and np.array_equal(direct[1], fallback[1])


@pytest.mark.parametrize('use_kernel', [True, False])
def test_sosfilt_inplace_overwrites_with_sosfilts_results(monkeypatch, use_kernel):
    """Block after block, the in-place form leaves sosfilt's output and state, bit for bit (kernel
    and fallback), and refuses buffers its reshape would copy."""
    if not use_kernel:
        monkeypatch.setattr(recursion, '_kernel', lambda: None)
    sos = _stable_sections(np.random.default_rng(8), 5)
    x = np.random.default_rng(9).standard_normal(90000)
    zi = np.zeros((5, 2))
    z2 = zi.copy()
    for block in _blocks(x):
        want, zi = recursion.sosfilt(sos, block, zi)
        got = block.copy()
        recursion.sosfilt_inplace(sos, got, z2)
        assert np.array_equal(got, want) and np.array_equal(z2, zi)
    with pytest.raises(ValueError, match='contiguous'):
        recursion.sosfilt_inplace(sos, np.zeros(20)[::2], np.zeros((5, 2)))


def test_the_kernel_is_loaded_directly_in_a_fresh_interpreter():
    probe = ('import sys, numpy as np\n'
             'from squeal_ros.detection import recursion\n'
             'y, z = recursion.sosfilt(np.array([[1.0, 0, 0, 1, -0.5, 0]]), np.ones(4), np.zeros((1, 2)))\n'
             'assert y.tolist() == [1.0, 1.5, 1.75, 1.875], y\n'
             'print(recursion.uses_kernel(), "scipy.signal" in sys.modules, recursion.KERNEL_MODULE in sys.modules)\n'
             'import scipy.signal\n'   # a later import of scipy.signal works and reuses the loaded kernel
             'print(scipy.signal.sosfilt(np.array([[1.0, 0, 0, 1, -0.5, 0]]), np.ones(4)).tolist())\n')
    out = subprocess.run([sys.executable, '-c', probe], cwd=ROOT, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr[-800:]
    assert out.stdout.split('\n')[:2] == ['True False True', '[1.0, 1.5, 1.75, 1.875]']


@pytest.mark.parametrize('fs', [8000.0, 11025.0, 16000.0, 44100.0, 48000.0, 96000.0])
@pytest.mark.parametrize('fc', [0.5, 2.0, 7.3, 20.0])
def test_first_order_highpass_design_matches_scipy(fs, fc):
    b_ref, a_ref = signal.butter(1, fc, 'highpass', fs=fs)
    b, a = recursion.butter_highpass_first_order(fc, fs)
    np.testing.assert_allclose(b, b_ref, rtol=0.0, atol=1e-12)
    np.testing.assert_allclose(a, a_ref, rtol=0.0, atol=1e-12)
    np.testing.assert_allclose(recursion.first_order_zi(b, a), signal.lfilter_zi(b_ref, a_ref), rtol=0.0, atol=1e-12)
    # the steady state of a constant input: no transient from the first sample on
    y, _ = recursion.first_order(b[0], b[1], a[1], np.full(100, 3.0), 3.0 * recursion.first_order_zi(b, a)[0])
    np.testing.assert_allclose(y, 0.0, atol=1e-11)   # 3 Pa in: cancellation of b0 against the state


def test_highpass_design_refuses_cutoffs_outside_the_band():
    with pytest.raises(ValueError, match='cutoff'):
        recursion.butter_highpass_first_order(0.0, 48000.0)
    with pytest.raises(ValueError, match='cutoff'):
        recursion.butter_highpass_first_order(24000.0, 48000.0)
    with pytest.raises(ValueError, match='first-order'):
        recursion.first_order_zi([1.0, 2.0, 3.0], [1.0, 0.5])
