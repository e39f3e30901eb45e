"""Shared set-up of the benchmarks: one core, one BLAS thread.

Import this module before numpy: the affinity of a process is inherited by
the threads it creates later (numpy's BLAS pool among them), and the BLAS
thread count is read when numpy loads.
"""
import os

os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')
os.environ.setdefault('OMP_NUM_THREADS', '1')
os.environ.setdefault('MKL_NUM_THREADS', '1')


def pin_one_core() -> int | None:
    """Run this process on one core, return it (None where unsupported): ``SQUEAL_BENCH_CORE`` if set
    (a core the host's other work leaves quieter), else the lowest allowed one."""
    try:
        allowed = os.sched_getaffinity(0)
        wanted = os.environ.get('SQUEAL_BENCH_CORE', '')
        core = int(wanted) if wanted.strip() else min(allowed)
        if core not in allowed:
            raise SystemExit(f'SQUEAL_BENCH_CORE = {wanted!r} is invalid: allowed one of {sorted(allowed)}')
        os.sched_setaffinity(0, {core})
        return core
    except ValueError:
        raise SystemExit(f'SQUEAL_BENCH_CORE = {os.environ.get("SQUEAL_BENCH_CORE")!r} is invalid: allowed an integer') from None
    except (AttributeError, OSError):
        return None


CORE = pin_one_core()


#: Best time of :func:`host_speed` on this project's 2-core machine when quiet, s (measured
#: 2026-12-13 with the figures of the README; the bench scripts print the ratio).
QUIET_REFERENCE_S = 0.022


def host_speed(repeats: int = 7) -> float:
    """Best time, s, of a fixed workload: 20 batches of twenty 8192-point float32 FFTs and a
    300,000-step interpreter loop (the detector's and the model's two kinds of work).

    The host's other guests slow this virtual core by up to 30 % at times without it showing
    as steal; printing this beside a figure says how fast the core was while it was measured.
    """
    import time

    import numpy as np
    import scipy.fft as sp_fft

    x = np.random.default_rng(0).standard_normal((20, 8192)).astype(np.float32)
    best = float('inf')
    for _ in range(repeats):
        t0 = time.thread_time()
        for _ in range(20):
            sp_fft.rfft(x, axis=1)
        acc = 0
        for i in range(300000):
            acc += i & 7
        best = min(best, time.thread_time() - t0)
    return best


#: The last :func:`host_speed` ratio to the quiet reference that :func:`speed_note` measured (None before).
LAST_SPEED: float | None = None


def speed_note() -> str:
    """One line: the host-speed workload's time and its ratio to the quiet reference (kept in :data:`LAST_SPEED`)."""
    global LAST_SPEED
    t = host_speed()
    LAST_SPEED = QUIET_REFERENCE_S / t
    return (f'host speed workload: {t * 1e3:.1f} ms, {LAST_SPEED:.2f} of the quiet reference '
            f'({QUIET_REFERENCE_S * 1e3:.1f} ms; below 1: the figures here are slowed by as much)')
