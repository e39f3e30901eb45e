"""Linear recursions of the detection path: second-order sections and the first-order filters.

The meters and the DC high-pass run their recursions through scipy's compiled second-order-section
kernel ``_sosfilt`` (the extension module ``scipy/signal/_sosfilt*.so``), loaded on its own:
``import scipy.signal`` costs 0.4 to 0.7 s at start-up (it imports scipy.stats, scipy.interpolate,
scipy.optimize, scipy.linalg and scipy.sparse), a large share of a 5 s budget for a 10-minute bag,
while the kernel alone loads in under 1 ms once numpy is there (measured). The kernel is the one
``scipy.signal.sosfilt`` calls, on the same arrays, so results are bit-identical to it; scipy is
pinned in requirements.txt, so its file name and signature are fixed for a given install. Should the
kernel not load (another scipy layout), :func:`sosfilt` falls back to ``scipy.signal.sosfilt``
(same results, slower start-up). When scipy.signal is imported already, the kernel it imported
is taken from ``sys.modules`` (a kernel loaded here first is the one scipy.signal then imports).

A first-order recursion ``lfilter([b0, b1], [1, a1], x, zi)`` is one section
``[b0, b1, 0, 1, a1, 0]`` with state ``[zi, 0]``: the kernel's transposed direct form II then
computes ``y = b0 x + z``, ``z = b1 x - a1 y`` as lfilter does (the extra terms are exact zeros),
so :func:`first_order` matches ``scipy.signal.lfilter`` bit for bit (tested).

:func:`butter_highpass_first_order` and :func:`first_order_zi` are the closed forms of
``scipy.signal.butter(1, fc, 'highpass', fs=fs)`` and ``scipy.signal.lfilter_zi`` for it.

No ROS imports.
"""
from __future__ import annotations

import importlib.machinery
import importlib.util
import math
import sys
from collections.abc import Callable
from functools import lru_cache
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

#: Name under which scipy registers the kernel (so that a later ``import scipy.signal`` reuses it).
KERNEL_MODULE = 'scipy.signal._sosfilt'

Kernel = Callable[[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]], None]


@lru_cache(maxsize=1)
def _kernel() -> Kernel | None:
    """scipy's ``_sosfilt(sos, x, zi)`` (in place on x (n_signals, n) and zi (n_signals, n_sec, 2),
    float64, C-contiguous, writable), loaded without running scipy/signal/__init__.py; None if it
    cannot be found or loaded."""
    loaded = sys.modules.get(KERNEL_MODULE)
    if loaded is None:
        try:
            import scipy
            directory = Path(scipy.__file__).parent / 'signal'
            path = next((directory / f'_sosfilt{suffix}' for suffix in importlib.machinery.EXTENSION_SUFFIXES
                         if (directory / f'_sosfilt{suffix}').is_file()), None)
            if path is None:
                return None
            loader = importlib.machinery.ExtensionFileLoader(KERNEL_MODULE, str(path))
            spec = importlib.util.spec_from_file_location(KERNEL_MODULE, path, loader=loader)
            if spec is None:
                return None
            module = importlib.util.module_from_spec(spec)
            loader.exec_module(module)
            sys.modules[KERNEL_MODULE] = module
            loaded = module
        except (ImportError, OSError):
            return None
    kernel = getattr(loaded, '_sosfilt', None)
    return kernel if callable(kernel) else None


def uses_kernel() -> bool:
    """Whether :func:`sosfilt` runs scipy's kernel directly (False: through scipy.signal.sosfilt)."""
    return _kernel() is not None


def sosfilt(sos: ArrayLike, x: ArrayLike, zi: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``scipy.signal.sosfilt(sos, x, zi=zi)`` for one float64 signal.

    Args:
        sos: (n_sections, 6) second-order sections, ``sos[:, 3] == 1``.
        x: 1-D input (any unit).
        zi: (n_sections, 2) state carried from the previous block (zeros: silence before).

    Returns:
        (y, zf): the output, same length and unit as ``x``, and the (n_sections, 2) state after it
        (fresh arrays; the inputs are not modified).
    """
    s = np.array(sos, dtype=np.float64, order='C', copy=None)
    if s.ndim != 2 or s.shape[1] != 6:
        raise ValueError(f'sos must have shape (n_sections, 6), got {s.shape}')
    if not s.flags.writeable:   # the kernel takes writable buffers only
        s = s.copy()
    y = np.array(x, dtype=np.float64, order='C')
    z = np.array(zi, dtype=np.float64, order='C')
    if y.ndim != 1 or z.shape != (s.shape[0], 2):
        raise ValueError(f'x must be 1-D and zi of shape ({s.shape[0]}, 2), got {y.shape} and {z.shape}')
    _run(s, y, z)
    return y, z


def sosfilt_inplace(sos: NDArray[np.float64], y: NDArray[np.float64], zi: NDArray[np.float64]) -> None:
    """:func:`sosfilt` overwriting its arguments: ``y`` becomes the output, ``zi`` the state after it.

    For a caller that owns its buffers and runs one filter block after block (the pass-by meter):
    no copies and no checks beyond the kernel's own. The results are :func:`sosfilt`'s, bit for bit
    (the same kernel on the same values).

    Args:
        sos: (n_sections, 6) float64, C-contiguous, writable, ``sos[:, 3] == 1``.
        y: 1-D float64, C-contiguous, writable: the input on entry (any unit).
        zi: (n_sections, 2) float64, C-contiguous, writable: the state before ``y`` on entry.
    """
    if not (y.flags.c_contiguous and zi.flags.c_contiguous):   # reshape would copy: results lost
        raise ValueError('y and zi must be C-contiguous')
    _run(sos, y, zi)


def _run(sos: NDArray[np.float64], y: NDArray[np.float64], zi: NDArray[np.float64]) -> None:
    """The recursion on C-contiguous writable float64 buffers, in place: scipy's kernel, or
    scipy.signal.sosfilt where it cannot be loaded (the same results, the slow import)."""
    kernel = _kernel()
    if kernel is None:
        from scipy.signal import sosfilt as scipy_sosfilt
        out, zf = scipy_sosfilt(sos, y, zi=zi)
        y[...] = out
        zi[...] = zf
        return
    kernel(sos, y.reshape(1, -1), zi.reshape(1, sos.shape[0], 2))


def first_order(b0: float, b1: float, a1: float, x: ArrayLike,
                zi: float) -> tuple[NDArray[np.float64], float]:
    """``scipy.signal.lfilter([b0, b1], [1, a1], x, zi=[zi])`` for a 1-D float64 signal.

    Returns:
        (y, z): the output and the state after the last sample (the next block's ``zi``).
    """
    y, zf = sosfilt(np.array([[b0, b1, 0.0, 1.0, a1, 0.0]]), x, np.array([[zi, 0.0]]))
    return y, float(zf[0, 0])


def butter_highpass_first_order(cutoff_hz: float, sample_rate_hz: float) -> tuple[NDArray[np.float64],
                                                                                  NDArray[np.float64]]:
    """(b, a) of ``scipy.signal.butter(1, cutoff_hz, 'highpass', fs=sample_rate_hz)``.

    The bilinear transform of s / (s + w) with the cutoff prewarped, as scipy does it (on the
    normalised frequency Wn = fc / (fs / 2) with its design rate 2): w = 4 tan(pi Wn / 2), zero at
    z = 1, pole (4 - w) / (4 + w), gain 4 / (4 + w) (unit gain at Nyquist).

    Args:
        cutoff_hz: -3 dB frequency, Hz, in (0, fs / 2).
        sample_rate_hz: Hz.
    """
    wn = cutoff_hz / (sample_rate_hz / 2.0)
    if not 0.0 < wn < 1.0:
        raise ValueError(f'cutoff {cutoff_hz!r} Hz must lie strictly between 0 and half of {sample_rate_hz!r} Hz')
    warped = 2.0 * 2.0 * math.tan(math.pi * wn / 2.0)
    # numpy's complex division (which scipy's zpk arithmetic goes through) multiplies by the
    # reciprocal of the divisor: the same here gives scipy's coefficients bit for bit.
    scale = 1.0 / (4.0 + warped)
    pole = (4.0 - warped) * scale
    gain = 4.0 * scale
    return np.array([gain, -gain]), np.array([1.0, -pole])


def first_order_zi(b: ArrayLike, a: ArrayLike) -> NDArray[np.float64]:
    """``scipy.signal.lfilter_zi(b, a)`` of a first-order filter: the state of the step response's
    steady state, (b1 - a1 b0) / (1 + a1) for a normalised to a0 = 1; shape (1,)."""
    bb = np.asarray(b, dtype=np.float64)
    aa = np.asarray(a, dtype=np.float64)
    if bb.shape != (2,) or aa.shape != (2,) or aa[0] == 0.0:
        raise ValueError('b and a must be first-order: two coefficients each, a[0] != 0')
    bb, aa = bb / aa[0], aa / aa[0]
    return np.array([(bb[1] - aa[1] * bb[0]) / (1.0 + aa[1])])
