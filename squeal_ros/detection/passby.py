"""Pass-by summary: the levels a railway noise engineer reports, streamed over blocks.

:class:`PassByMeter` takes the calibrated pressure stream (Pa, or the
pseudo-pressure of uncalibrated input that reads in dBFS, see
:func:`squeal_ros.detection.wavio.level_calibration`) block by block and keeps,
in bounded memory, what is needed to report any interval of it afterwards:

- per slot of 10 ms: the A-weighted energy (LAeq), the maximum of the
  F-time-weighted A level (LAFmax; IEC 61672-1 time weighting F, tau = 0.125 s,
  exponential, evaluated exactly at the ends of 0.5 ms sub-blocks: at most
  0.017 dB low, see :class:`PassByMeter`) and the largest C-weighted sample magnitude (LCpeak; the
  sampled peak, without oversampling: a tone at f reads up to
  20 lg cos(pi f / fs) low, 0.06 dB at 1 kHz and 0.3 dB at 4 kHz at 48 kHz);
  the weighting filters are those of :mod:`squeal_ros.detection.levels`;
- per analysis frame (about 85 ms): the unweighted energy in every IEC 61260-1
  one-third-octave band from 100 Hz to 10 kHz.

Band energies come from a sine-windowed FFT with 50 % overlap: the square of
the sine window is the periodic Hann window, whose copies at half-length
shifts add to exactly 1, so every sample's energy is counted once (Parseval):
the band energies of a frame add up to its windowed energy, and the bands of a
record add up to its unweighted energy, transients included. Bin k stands for
[(k - 1/2) df, (k + 1/2) df] and gives each band the fraction of that interval
inside the band (IEC 61260-1 band edges f_m 10^(-+1/20)). This is an FFT
synthesis of the bands, not the IEC 61260-1 filter bank: energies are exact
for broadband sound; a tone leaks less than 1 % of its energy (sine-window
side lobes, -23 dB and falling 12 dB per octave) into the neighbouring band,
and the frame length (df <= 6 Hz, 4 bins in the 100 Hz band) keeps tones
inside their band down to 100 Hz.

:func:`summarise` combines the meter with the detector's events into a
:class:`PassBySummary`: LAeq, LAFmax, LCpeak, the band Leq spectrum, squeal and
flanging durations (union of the events' spans) and their share of the
interval, the dominant squeal tones with their levels, and per event its
LAFmax and its one-third-octave band (the band holding its frequency, with
that band's Leq over the event).

No ROS imports.
"""
from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from squeal_ros.acoustics import (
    DB_P_REF,
    nominal_third_octave_hz,
    third_octave_centres_hz,
    third_octave_edges_hz,
)
from squeal_ros.detection.gather import BlockGatherer
from squeal_ros.detection.levels import TIME_CONSTANTS_S, weighting_design
from squeal_ros.detection.recursion import first_order, sosfilt_inplace
from squeal_ros.detection.spectrum import rfft_rows
from squeal_ros.validation import SAMPLE_RATE_RANGE_HZ, ParameterError, check_int, check_real, check_sample_rate

#: Frequency range of the band spectrum, Hz (nominal one-third-octave mid-band frequencies).
BAND_RANGE_HZ = (100.0, 10000.0)
#: Slot of the level history, s: interval ends are resolved to it.
SLOT_S = 0.01
#: Squeal events whose frequencies differ by less than this fraction count as one tone
#: (a wayside pass-by at 30 m/s shifts a tone by about +-9 %; this groups the
#: fragments of one steady tone, not the two Doppler plateaus).
TONE_GROUP_FRACTION = 0.02

#: Lowest sample rate at which A is taken from the C cascade (all rates the meter takes), Hz.
SHARED_CASCADE_MIN_FS_HZ = SAMPLE_RATE_RANGE_HZ[0]
#: Longest sub-block at whose end the F-weighted mean square is evaluated, s (see PassByMeter).
SUB_BLOCK_MAX_S = 0.0005
#: Band frames are transformed in multiples of this many: scipy.fft's pocketfft runs single-precision
#: transforms four at a time in SIMD lanes, and a leftover one costs about 2.6 times as much (26 us
#: against 9.5 us per 8192-point frame, measured).
FRAME_BATCH = 4


def _db(mean_square: float) -> float | None:
    """dB of a mean square (Pa^2), None for no energy (JSON has no -inf)."""
    return 10.0 * math.log10(mean_square) - DB_P_REF if mean_square > 0.0 else None


def a_from_c_sos(sample_rate_hz: float) -> NDArray[np.float64]:
    """The two second-order sections that turn C-weighted pressure into A-weighted pressure.

    IEC 61672-1 Annex E: A(s) = C(s) s^2 / ((s + w2)(s + w3)) up to a gain, w2 and w3 the poles
    at 107.7 Hz and 737.9 Hz: two zeros at z = 1 and the fitted part of
    :class:`~squeal_ros.detection.levels.WeightingDesign`, scaled so that the C cascade of
    :func:`~squeal_ros.detection.levels.a_weighting_filter` followed by them reads A(1 kHz) = 0 dB.
    :class:`PassByMeter` runs the poles of both in one recursion (see there).
    """
    return weighting_design(float(sample_rate_hz)).c_to_a_sos()


def sub_block_samples(slot_samples: int, sample_rate_hz: float) -> int:
    """Largest divisor of ``slot_samples`` not longer than :data:`SUB_BLOCK_MAX_S`, samples (at least 1)."""
    longest = max(1, int(SUB_BLOCK_MAX_S * sample_rate_hz))
    return max(d for d in range(1, min(longest, slot_samples) + 1) if slot_samples % d == 0)


def _segment_starts(pos: int, m: int, n: int) -> NDArray[np.intp]:
    """Starts of the pieces of n items cut at multiples of m, the first item at position pos."""
    starts = np.arange((m - pos) % m, n, m)
    return starts if starts.size and starts[0] == 0 else np.concatenate(([0], starts))


def _check_finite(x: NDArray[np.float64]) -> None:
    """Raise unless every sample is finite.

    The meter's first section (two zeros at z = 1, a double pole: b1 = -2 b0, a1 < 0) turns a NaN
    or an inf input into a NaN in its state that every later sample keeps (inf: b1 x - a1 x_new is
    inf - inf), so a finite state after a chunk proves the chunk finite: only the rest are looked at.
    """
    if not np.isfinite(x).all():
        raise ParameterError('pressure_pa', 'non-finite samples', 'finite values (condition the input first)')


def _frame_length(sample_rate_hz: float) -> int:
    """Power of two giving a bin width of at most 6 Hz (4 bins in the 100 Hz band, 23 Hz wide)."""
    return 1 << max(8, math.ceil(math.log2(sample_rate_hz / 6.0)))


def band_weights(frequencies_hz: NDArray[np.float64], df_hz: float,
                 edges_lo_hz: NDArray[np.float64], edges_hi_hz: NDArray[np.float64]) -> NDArray[np.float64]:
    """(n_bins, n_bands) fraction of each bin's interval [f - df/2, f + df/2] inside each band."""
    lo = frequencies_hz[:, None] - df_hz / 2.0
    hi = frequencies_hz[:, None] + df_hz / 2.0
    return np.clip(np.minimum(hi, edges_hi_hz[None, :]) - np.maximum(lo, edges_lo_hz[None, :]), 0.0, None) / df_hz


class PassByMeter:
    """Streaming levels of a pressure stream for later interval summaries.

    Args:
        sample_rate_hz: sample rate, Hz (8000..96000).
        history_s: stream time kept for interval queries, s; None keeps all
            (memory: about 2.4 kB per second of stream at any sample rate).

    Stream time counts the samples pushed, from 0 at the first sample.

    The C- and A-weighted pressures come out of one recursion: the sections of C
    (:class:`~squeal_ros.detection.levels.WeightingDesign`) and the poles of the part A
    has beyond C run as one ``sosfilt`` cascade, w = C / r_den, and two short FIRs give
    p_C = r_den w (3 taps) and p_A = (1 - z^-1)^2 r_num w (5 taps): the transfer functions
    of :func:`~squeal_ros.detection.levels.a_weighting_filter` 'C' and 'A', at the cost of
    one recursion (scipy's per-sample cost of a recursion is several times that of a FIR
    tap). w carries the gain of the f2, f3 poles (up to about 800, below 100 Hz), well inside
    double precision, and C's zeros at 0 Hz come first, so a DC offset never reaches it.

    Time weighting F (IEC 61672-1, tau = 0.125 s) is evaluated exactly at the end of every
    sub-block of :attr:`sub_samples` samples (the largest divisor of the 10 ms slot not
    longer than :data:`SUB_BLOCK_MAX_S`; 24 samples at 48 kHz): with a = exp(-1 / (fs tau)),
    y_end,k = a^L y_end,k-1 + sum_j (1 - a) a^(L-1-j) p_A,j^2, the closed form of the
    sample recursion y_n = a y_n-1 + (1 - a) p_A,n^2 over a sub-block (a matrix product and
    a recursion at fs / L). A slot's maximum is taken over these ends: from any sample to
    the end of its sub-block y falls by at most a^(L-1), so LAFmax reads at most
    :attr:`lafmax_bound_db` = 10 lg(e) (L - 1) / (fs tau) dB low (0.017 dB at 48 kHz,
    0.016 dB at 44.1 kHz, 0.013 dB at 8 kHz), never high.
    """

    def __init__(self, sample_rate_hz: float, history_s: float | None = None) -> None:
        self.sample_rate_hz = fs = check_sample_rate(sample_rate_hz)
        design = weighting_design(fs)
        self._sos = np.vstack((design.hp, design.lp, [1.0, 0.0, 0.0, *design.r_den]))
        self._zi = np.zeros((self._sos.shape[0], 2))
        self._fir_c = design.c_gain * np.asarray(design.r_den)
        self._fir_a = design.a_gain * np.convolve([1.0, -2.0, 1.0], design.r_num)
        self._w_hist = np.zeros(self._fir_a.size - 1)   # the last samples of w, for the FIRs
        if history_s is not None:
            check_real('history_s', history_s, 1.0, None, unit='s')
        self.history_s = history_s
        self.slot_samples = max(1, round(SLOT_S * fs))
        self.sub_samples = sub = sub_block_samples(self.slot_samples, fs)
        self._subs_per_slot = self.slot_samples // sub
        self.tau_s = TIME_CONSTANTS_S['F']
        a = math.exp(-1.0 / (fs * self.tau_s))
        self._decay, self._decay_sub = a, a**sub
        self._sub_sos = np.array([[1.0, 0.0, 0.0, 1.0, -self._decay_sub, 0.0]])   # y_k = a^L y_k-1 + u_k
        #: dB by which LAFmax may read low (F evaluated at sub-block ends), never high.
        self.lafmax_bound_db = 10.0 * math.log10(math.e) * (sub - 1) / (fs * self.tau_s)
        # Rows: the sum of a sub-block's squares; their weights in y at its end.
        self._sub_weights = np.stack((np.ones(sub), (1.0 - a) * a ** np.arange(sub - 1, -1, -1.0)))
        self._y = 0.0   # F mean square at the end of the last whole sub-block, Pa^2
        self._tail_e = np.zeros(0)   # p_A^2 of the unfinished sub-block, Pa^2
        self._n_sub = 0
        self.nfft = _frame_length(fs)
        self.hop = self.nfft // 2
        self.window = np.sin(np.pi * np.arange(self.nfft) / self.nfft)  # squared: periodic Hann
        self._window32 = self.window.astype(np.float32)
        self._window_cum = np.concatenate(([0.0], np.cumsum(self.window**2)))
        centres = third_octave_centres_hz(*BAND_RANGE_HZ)
        lo, hi = third_octave_edges_hz(centres)
        self.band_centres_hz = centres
        self.band_nominal_hz = nominal_third_octave_hz(centres)
        #: bands wholly below the Nyquist frequency (others are not reported)
        self.band_valid = hi <= fs / 2.0
        df = fs / self.nfft
        k_lo = max(0, int(lo[0] / df) - 1)
        k_hi = min(self.nfft // 2, int(hi[-1] / df) + 2)
        f = np.arange(k_lo, k_hi + 1, dtype=np.float64) * df
        self._bins = slice(k_lo, k_hi + 1)
        # Parseval of the one-sided rfft: energy of bin k is c_k |X_k|^2 / N, c = 2 but 1 at DC and Nyquist.
        c = np.where((f == 0.0) | (np.arange(k_lo, k_hi + 1) == self.nfft // 2), 1.0, 2.0)
        self._bin_scale = c / self.nfft
        # The frames apply it as 2 / N after the band sums and halve the DC and Nyquist bins before
        # (both powers of two: the same values as scaling every bin first).
        self._halved_bins = np.nonzero(c == 1.0)[0]
        # Band sums by the cumulative power (as band_weights, without a dense product): in u = f / df
        # + 1/2 - k_lo, local bin j spans [j, j + 1); C(u) = sum_{j < floor u} P_j + frac(u) P_floor(u).
        n_bins = k_hi + 1 - k_lo
        u = np.clip(np.concatenate((lo, hi[-1:])) / df + 0.5 - k_lo, 0.0, float(n_bins))
        self._edge_floor = np.minimum(np.floor(u).astype(np.intp), n_bins - 1)
        self._edge_frac = u - self._edge_floor
        # bands inside one bin (only above Nyquist): reduceat would give that bin, not an empty sum
        self._one_bin_bands = np.diff(self._edge_floor) == 0
        self._any_one_bin = bool(self._one_bin_bands.any())
        self._slots = np.zeros((3, 1024))   # rows: sum pA^2, max LAF mean square, max |pC|
        self._n_slots = 0
        self._first_slot = 0
        self._part = [0.0, 0.0, 0.0]   # the unfinished slot's whole sub-blocks
        self._frames = np.zeros((1024, centres.size))   # band energy per frame, Pa^2 samples
        self._n_frames = 0
        self._first_frame = 0
        # Frame j covers stream samples [(j - 1) hop, (j + 1) hop): frame 0 starts half a frame before
        # the first sample so the first hop gets its second window copy too.
        self._buf = np.zeros(self.hop, dtype=np.float32)
        self._n = 0
        self._pending = BlockGatherer(int(fs))   # about 1 s
        self._finished = False
        self._gaps: list[tuple[int, int]] = []   # stream samples [start, end) of skip()

    @property
    def duration_s(self) -> float:
        """Stream time pushed (and skipped) so far, s."""
        return (self._n + self._pending.n) / self.sample_rate_hz

    def skip(self, n_samples: int) -> None:
        """Let ``n_samples`` of stream time pass without levels (a block the detector refused:
        non-finite, or beyond any sound pressure).

        They run through the filters and frames as silence, so the stream time of every later
        sample stays that of the recording, and :meth:`levels` leave them out of the time they
        average over: LAeq and band Leq are those of the valid samples of an interval, LAFmax and
        LCpeak its valid samples' (the F decay runs on through the gap, as a meter's would in
        silence). An interval with no valid sample has no levels (None).
        """
        n = check_int('n_samples', n_samples, 0)
        if n == 0:
            return
        start = self._n + self._pending.n
        kept = self._first_slot * self.slot_samples   # gaps before the kept history are queried no more
        self._gaps = [g for g in self._gaps if g[1] > kept]
        if self._gaps and self._gaps[-1][1] == start:
            self._gaps[-1] = (self._gaps[-1][0], start + n)
        else:
            self._gaps.append((start, start + n))
        self.push(np.zeros(n))

    def push_or_skip(self, samples: NDArray[np.float64], sensitivity_pa_per_unit: float,
                     refused: bool) -> NDArray[np.float64] | None:
        """One block of the detector's input: its pressure (samples times the sensitivity) pushed, or,
        where the detector refused it (non-finite, beyond any sound pressure), its time skipped
        (:meth:`skip`). Returns what a picture on the same clock should get: the pressure, zeros for
        a skipped block, None where the block holds no time (empty, or not 1-D)."""
        if not refused:
            p = samples if sensitivity_pa_per_unit == 1.0 else samples * sensitivity_pa_per_unit
            self.push(p)
            return p
        if samples.ndim != 1 or samples.size == 0:
            return None
        self.skip(samples.size)
        return np.zeros(samples.size)

    def _skipped(self, lo: int, hi: int) -> int:
        """Skipped samples within stream samples [lo, hi)."""
        return sum(max(0, min(b, hi) - max(a, lo)) for a, b in self._gaps)

    def push(self, pressure_pa: ArrayLike) -> None:
        """Append a block of pressure samples, Pa (any length, including 0).

        Short blocks are gathered to about a second before they are processed (the filters'
        per-call cost would dominate at 100 ms; 4 s runs 3 % faster alone, but in squeal-analyze
        its 1.5 MB temporaries come fresh from the kernel each time: 0.1 s more system time over
        a 10-minute bag); every query processes what is pending first, so results do not depend
        on the block size.
        """
        if self._finished:
            raise ParameterError('pass-by meter', 'finished', 'push() before finish()')
        x = np.asarray(pressure_pa, dtype=np.float64)
        if x.ndim != 1:
            raise ParameterError('pressure_pa.shape', x.shape, 'a 1-D array')
        if x.size == 0:
            return
        if not self._pending and x.size >= self._pending.limit:
            self._process(x, checked=False)   # done before returning: no copy needed
            return
        # A NaN or inf makes the sum non-finite; only then (or for a sum beyond the float range) look closer.
        if not math.isfinite(float(np.sum(x))):
            _check_finite(x)
        self._pending.add(x)
        if self._pending.full:
            self._process_pending()

    def _process_pending(self) -> None:
        x = self._pending.take()
        if x is not None:
            self._process(x)

    def _process(self, x: NDArray[np.float64], checked: bool = True) -> None:
        """Run a chunk through the meter; ``checked``: its samples are known to be finite, else the
        recursion checks them (a NaN or inf sample leaves a NaN in the state of the first section,
        see :func:`_check_finite`) and a non-finite chunk raises with the meter unchanged."""
        # w (the recursion's output) filtered in place behind its kept last samples: the FIRs
        # over the whole buffer in 'valid' mode give one output per sample of w.
        h = self._w_hist.size
        ext = np.empty(h + x.size)
        ext[:h] = self._w_hist
        ext[h:] = x
        zi = self._zi.copy()
        sosfilt_inplace(self._sos, ext[h:], zi)
        if not checked and not math.isfinite(float(zi[0, 0] + zi[0, 1])):
            _check_finite(x)
        self._zi = zi
        self._w_hist = ext[-h:].copy()
        pc = np.convolve(ext[h + 1 - self._fir_c.size:], self._fir_c, 'valid')
        pa = np.convolve(ext[h + 1 - self._fir_a.size:], self._fir_a, 'valid')
        e, y = self._push_sub_blocks(np.square(pa, out=pa))
        self._push_slots(e, y, pc)
        self._push_frames(x)
        self._n += x.size

    def finish(self) -> None:
        """Flush the last band frames (the stream is taken as silent afterwards)."""
        self._process_pending()
        if not self._finished and self._n:
            self._push_frames(np.zeros(self.nfft, dtype=np.float32), every_frame=True)
        self._finished = True

    def _push_sub_blocks(self, e: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(sum of p_A^2, F mean square at the end) of each sub-block this chunk completes, Pa^2
        samples and Pa^2; the samples of the unfinished sub-block wait in the tail."""
        sub = self.sub_samples
        head = min(sub - self._tail_e.size, e.size) if self._tail_e.size else 0
        first = None
        if head:
            first = np.concatenate((self._tail_e, e[:head]))
            if first.size < sub:
                self._tail_e = first
                return np.zeros(0), np.zeros(0)
        k = (e.size - head) // sub
        end = head + k * sub
        blocks = e[head:end].reshape(k, sub)
        self._tail_e = e[end:].copy()
        if first is not None:
            blocks = np.vstack((first[None, :], blocks))
        if blocks.shape[0] == 0:
            return np.zeros(0), np.zeros(0)
        # first_order(1, 0, -a^L, u, a^L y) in place on u (the same section, the same kernel)
        y = blocks @ self._sub_weights[1]
        sosfilt_inplace(self._sub_sos, y, np.array([[self._decay_sub * self._y, 0.0]]))
        self._y = float(y[-1])
        return blocks @ self._sub_weights[0], y

    def _push_slots(self, e: NDArray, y: NDArray, c: NDArray) -> None:
        """Sub-block energies ``e`` and F ends ``y`` (:meth:`_push_sub_blocks`) and the chunk's p_C
        samples ``c`` into the 10 ms slots (slot ends are sub-block ends: both finish the same slots)."""
        m = self._subs_per_slot
        pos = self._n_sub % m
        n_done = (pos + e.size) // m
        rows = np.zeros((3, n_done))
        if e.size:
            starts = _segment_starts(pos, m, e.size)
            es, ys = np.add.reduceat(e, starts), np.maximum.reduceat(y, starts)
            es[0] += self._part[0]
            ys[0] = max(ys[0], self._part[1])
            rows[0], rows[1] = es[:n_done], ys[:n_done]
            self._part[:2] = [0.0, 0.0] if es.size == n_done else [float(es[-1]), float(ys[-1])]
        # The peak per slot from the samples (per sub-block it would cost a reduction of short rows).
        ms = self.slot_samples
        starts = _segment_starts(self._n % ms, ms, c.size)
        peak = np.maximum(np.maximum.reduceat(c, starts), -np.minimum.reduceat(c, starts))
        peak[0] = max(peak[0], self._part[2])
        rows[2] = peak[:n_done]
        self._part[2] = 0.0 if peak.size == n_done else float(peak[-1])
        self._store_slots(rows)
        self._n_sub += e.size

    def _partial_slot(self) -> NDArray[np.float64]:
        """[energy, max F mean square, max |p_C|] of the unfinished slot, its unfinished sub-block
        included (F there sample by sample, from the last sub-block end)."""
        part = np.array(self._part)
        if self._tail_e.size:
            a = self._decay
            y, _ = first_order(1.0 - a, 0.0, -a, self._tail_e, a * self._y)
            part[0] += float(np.sum(self._tail_e))
            part[1] = max(part[1], float(np.max(y)))
        return part

    def _store_slots(self, rows: NDArray) -> None:
        keep = None if self.history_s is None else int(self.history_s / SLOT_S) + 1
        need = self._n_slots + rows.shape[1]
        if keep is not None and need > 2 * keep:
            drop = self._n_slots - keep
            self._slots[:, :keep] = self._slots[:, drop:self._n_slots]
            self._first_slot += drop
            self._n_slots = keep
            need = keep + rows.shape[1]
        if need > self._slots.shape[1]:
            grown = np.zeros((3, max(need, 2 * self._slots.shape[1])))
            grown[:, :self._n_slots] = self._slots[:, :self._n_slots]
            self._slots = grown
        self._slots[:, self._n_slots:need] = rows
        self._n_slots = need

    def _push_frames(self, x: NDArray, every_frame: bool = False) -> None:
        """Append samples to the frame buffer and transform its whole frames: all of them with
        ``every_frame``, else a multiple of :data:`FRAME_BATCH` (the rest wait for the next call)."""
        # Single precision: its rounding noise lies some 140 dB under the frame's level.
        buf = np.concatenate((self._buf, x), dtype=np.float32, casting='same_kind')
        n_new = (buf.size - self.nfft) // self.hop + 1 if buf.size >= self.nfft else 0
        if not every_frame:
            n_new -= n_new % FRAME_BATCH
        if n_new > 0:
            # frame i = buf[i hop:i hop + nfft], a read-only strided view (sliding_window_view's, cheaper)
            frames = np.lib.stride_tricks.as_strided(buf, (n_new, self.nfft), (self.hop * buf.itemsize,
                                                                               buf.itemsize), writeable=False)
            edges = self._edge_floor
            for k in range(0, n_new, 8 * FRAME_BATCH):   # bounded temporary memory for long blocks
                spec = rfft_rows()(frames[k:k + 8 * FRAME_BATCH] * self._window32)[:, self._bins]
                power = (spec * spec.conj()).real   # |X|^2, single precision, summed in double
                if self._halved_bins.size:
                    power[:, self._halved_bins] *= 0.5
                # Band i: the whole bins from floor(u_i) to floor(u_i+1) - 1, plus the fractions of
                # the edge bins (C(u_i+1) - C(u_i) of the cumulative power, without the cumsum).
                inner = np.add.reduceat(power[:, :edges[-1] + 1], edges[:-1], axis=1, dtype=np.float64)
                inner[:, -1] -= power[:, edges[-1]]
                if self._any_one_bin:
                    inner[:, self._one_bin_bands] = 0.0
                frac = self._edge_frac * power[:, edges]
                rows = inner + frac[:, 1:] - frac[:, :-1]
                self._store_frames(np.multiply(rows, 2.0 / self.nfft, out=rows))
        self._buf = buf[n_new * self.hop:]

    def _store_frames(self, rows: NDArray) -> None:
        keep = None if self.history_s is None else int(self.history_s * self.sample_rate_hz / self.hop) + 1
        need = self._n_frames + rows.shape[0]
        if keep is not None and need > 2 * keep:
            drop = self._n_frames - keep
            self._frames[:keep] = self._frames[drop:self._n_frames]
            self._first_frame += drop
            self._n_frames = keep
            need = keep + rows.shape[0]
        if need > self._frames.shape[0]:
            grown = np.zeros((max(need, 2 * self._frames.shape[0]), self._frames.shape[1]))
            grown[:self._n_frames] = self._frames[:self._n_frames]
            self._frames = grown
        self._frames[self._n_frames:need] = rows
        self._n_frames = need

    def _span(self, start_s: float, end_s: float | None) -> tuple[int, int]:
        self._process_pending()
        if not self._finished:
            self._push_frames(np.zeros(0, dtype=np.float32), every_frame=True)
        fs = self.sample_rate_hz
        lo = max(self._first_slot * self.slot_samples, round(check_real('start_s', start_s, 0.0, unit='s') * fs))
        hi = self._n if end_s is None else min(self._n, round(check_real('end_s', end_s, unit='s') * fs))
        if hi <= lo:
            raise ParameterError('end_s', end_s, f'an interval overlapping the recorded 0..{self._n / fs:g} s '
                                 f'after start_s = {start_s:g} s (and inside the kept history)')
        return lo, hi

    def levels(self, start_s: float = 0.0, end_s: float | None = None) -> dict[str, Any]:
        """LAeq, LAFmax, LCpeak and band Leq over [start_s, end_s), dB in the stream's reference.

        Slot and frame boundaries resolve the interval: LAeq counts partial
        slots pro rata (slots of 10 ms), LAFmax and LCpeak every slot touched,
        band energies the frames by their window energy inside (frames of
        about 170 ms; exact over the whole stream once :meth:`finish` ran).
        """
        lo, hi = self._span(start_s, end_s)
        m = self.slot_samples
        # Only the slots and frames that touch [lo, hi): an event's levels cost O(its length).
        a = max(0, lo // m - self._first_slot)
        b = min(self._n_slots + 1, -(-hi // m) - self._first_slot)
        store = np.hstack((self._slots[:, :self._n_slots], self._partial_slot()[:, None]))[:, a:b] \
            if b > self._n_slots else self._slots[:, a:b]
        j = np.arange(self._first_slot + a, self._first_slot + a + store.shape[1])
        s_lo = j * m
        s_hi = np.minimum(s_lo + m, self._n)
        width = np.maximum(s_hi - s_lo, 1)
        overlap = np.clip(np.minimum(s_hi, hi) - np.maximum(s_lo, lo), 0, None)
        touched = overlap > 0
        energy = float(np.sum(store[0] * overlap / width))
        lafmax = float(np.max(store[1, touched]))
        peak = float(np.max(store[2, touched]))
        # Frame j covers stream samples [s_j, s_j + N), s_j = (j - 1) hop. Its energy counts by the
        # fraction of its window energy inside [lo, hi) among its window energy inside the stream
        # (outside the stream it saw zeros): exact for the whole stream, and for an interval exact
        # to the extent the sound is steady over one frame (about 170 ms).
        fa = max(0, lo // self.hop - 1 - self._first_frame)
        fb = min(self._n_frames, hi // self.hop + 2 - self._first_frame)
        s_j = (np.arange(fa, max(fa, fb)) + self._first_frame - 1) * self.hop
        cum = self._window_cum

        def w(a: NDArray, b: NDArray) -> NDArray:
            return cum[np.clip(b - s_j, 0, self.nfft)] - cum[np.clip(a - s_j, 0, self.nfft)]
        inside = w(np.full_like(s_j, lo), np.full_like(s_j, hi))
        whole = w(np.zeros_like(s_j), np.full_like(s_j, self._n))
        frac = np.divide(inside, whole, out=np.zeros_like(inside), where=whole > 0)
        # skipped samples (silence in the store) are no part of the time averaged over
        valid = hi - lo - (self._skipped(lo, hi) if self._gaps else 0)
        if valid <= 0:
            energy = lafmax = peak = 0.0
            valid = 1
        band_ms = frac @ self._frames[fa:max(fa, fb)] / valid
        return {
            'start_s': lo / self.sample_rate_hz, 'end_s': hi / self.sample_rate_hz,
            'laeq_db': _db(energy / valid), 'lafmax_db': _db(lafmax),
            'lcpeak_db': _db(peak * peak),
            'bands_leq_db': [(_db(float(v)) if ok else None) for v, ok in zip(band_ms, self.band_valid)],
        }

    def band_of(self, frequency_hz: float) -> int | None:
        """Index of the band holding ``frequency_hz``, or None outside 100 Hz-10 kHz."""
        lo, hi = third_octave_edges_hz(self.band_centres_hz)
        k = np.nonzero((frequency_hz >= lo) & (frequency_hz < hi))[0]
        return int(k[0]) if k.size else None


class EventLike(Protocol):
    """What the summary reads of an event (:class:`squeal_ros.detection.tracking.Event` has it)."""

    @property
    def start_s(self) -> float: ...
    @property
    def end_s(self) -> float: ...
    @property
    def kind(self) -> str: ...
    @property
    def frequency_hz(self) -> float: ...
    @property
    def level_db(self) -> float: ...


@dataclass(frozen=True)
class PassBySummary:
    """Levels and squeal figures of one interval (a file or a train).

    Levels are dB in :attr:`level_reference` ('dB re 20 uPa' or 'dBFS'):
    ``laeq_db`` A-weighted equivalent level; ``lafmax_db`` maximum A level with
    time weighting F; ``lcpeak_db`` C-weighted peak; ``bands_leq_db``
    unweighted (Z) Leq per one-third-octave band at ``band_nominal_hz`` (None
    above the Nyquist frequency or without energy). Durations in s; shares are
    fractions of the interval. ``tones``: dominant squeal tones, longest first
    (frequency Hz, the tone's highest level in the detector's reference,
    duration s, events). ``events``: per event start/end s, kind, frequency
    Hz, LAFmax and its one-third-octave band (nominal Hz, band Leq over the event).
    """

    label: str
    level_reference: str
    start_s: float
    end_s: float
    laeq_db: float | None
    lafmax_db: float | None
    lcpeak_db: float | None
    band_nominal_hz: tuple[float, ...]
    bands_leq_db: tuple[float | None, ...]
    squeal_duration_s: float
    squeal_share: float
    flanging_duration_s: float | None
    flanging_share: float | None
    tones: tuple[dict[str, Any], ...]
    events: tuple[dict[str, Any], ...]

    @property
    def duration_s(self) -> float:
        return self.end_s - self.start_s

    def to_dict(self) -> dict[str, Any]:
        """JSON form; levels rounded to 0.01 dB, times to 1 ms."""
        def r(v: float | None, nd: int = 2) -> float | None:
            return None if v is None or not math.isfinite(v) else round(float(v), nd)
        return {
            'label': self.label, 'level_reference': self.level_reference,
            'start_s': r(self.start_s, 3), 'end_s': r(self.end_s, 3), 'duration_s': r(self.duration_s, 3),
            'laeq_db': r(self.laeq_db), 'lafmax_db': r(self.lafmax_db), 'lcpeak_db': r(self.lcpeak_db),
            'third_octave_leq_db': {f'{f:g}': r(v) for f, v in zip(self.band_nominal_hz, self.bands_leq_db)},
            'squeal_duration_s': r(self.squeal_duration_s, 3), 'squeal_share': r(self.squeal_share, 4),
            'flanging_duration_s': r(self.flanging_duration_s, 3), 'flanging_share': r(self.flanging_share, 4),
            'tones': [{k: (r(v, 1 if k == 'frequency_hz' else 2) if isinstance(v, float) else v)
                       for k, v in t.items()} for t in self.tones],
            'events': [{k: (r(v, 3) if isinstance(v, float) else v) for k, v in e.items()} for e in self.events],
        }


def union_duration_s(spans: Iterable[tuple[float, float]], start_s: float, end_s: float) -> float:
    """Total time covered by the spans inside [start_s, end_s], s (overlaps counted once)."""
    clipped = sorted((max(a, start_s), min(b, end_s)) for a, b in spans if b > start_s and a < end_s)
    total, cur_a, cur_b = 0.0, None, None
    for a, b in clipped:
        if cur_b is None or a > cur_b:
            if cur_b is not None and cur_a is not None:
                total += cur_b - cur_a
            cur_a, cur_b = a, b
        else:
            cur_b = max(cur_b, b)
    if cur_b is not None and cur_a is not None:
        total += cur_b - cur_a
    return total


def dominant_tones(events: Sequence[EventLike], start_s: float, end_s: float, n: int = 5) -> list[dict[str, Any]]:
    """Squeal tones in the interval: events within TONE_GROUP_FRACTION of each other grouped.

    Each tone: frequency (duration-weighted mean of its events, Hz), level (the
    highest event level), duration (union of its events' spans in the
    interval, s) and number of events; the ``n`` longest, longest first.
    """
    squeal = sorted((e for e in events if e.kind == 'squeal' and e.end_s > start_s and e.start_s < end_s),
                    key=lambda e: e.frequency_hz)
    groups: list[list[EventLike]] = []
    for e in squeal:
        if groups and e.frequency_hz <= groups[-1][-1].frequency_hz * (1.0 + TONE_GROUP_FRACTION):
            groups[-1].append(e)
        else:
            groups.append([e])
    tones = []
    for g in groups:
        w = np.array([max(min(e.end_s, end_s) - max(e.start_s, start_s), 1e-6) for e in g])
        tones.append({'frequency_hz': float(np.sum(w * [e.frequency_hz for e in g]) / np.sum(w)),
                      'level_db': float(max(e.level_db for e in g)),
                      'duration_s': union_duration_s([(e.start_s, e.end_s) for e in g], start_s, end_s),
                      'n_events': len(g)})
    tones.sort(key=lambda t: (-t['duration_s'], -t['level_db']))
    return tones[:n]


def event_levels(meter: PassByMeter, e: EventLike, start_s: float = 0.0,
                 end_s: float = math.inf) -> dict[str, Any] | None:
    """An event's LAFmax and its one-third-octave band (nominal Hz, the band's Leq over the event).

    The event's span is clipped to [start_s, end_s]; None when nothing of it is left.
    """
    try:
        ev = meter.levels(max(e.start_s, start_s), min(e.end_s, end_s, meter.duration_s))
    except ParameterError:   # an event shorter than a sample at the interval edge
        return None
    k = meter.band_of(e.frequency_hz)
    return {'start_s': float(e.start_s), 'end_s': float(e.end_s), 'kind': e.kind,
            'frequency_hz': float(e.frequency_hz), 'lafmax_db': ev['lafmax_db'],
            'band_hz': None if k is None else float(meter.band_nominal_hz[k]),
            'band_leq_db': None if k is None else ev['bands_leq_db'][k]}


def summarise(meter: PassByMeter, events: Sequence[EventLike], level_reference: str, label: str = 'file',
              start_s: float = 0.0, end_s: float | None = None, n_tones: int = 5,
              flanging_judged: bool = True) -> PassBySummary:
    """The :class:`PassBySummary` of [start_s, end_s) of the metered stream (end None: all of it).

    ``flanging_judged`` False (the detector could not judge flanging: :attr:`Detector.flanging_judged`,
    8 kHz audio): the flanging duration and share are None, not 0.
    """
    lv = meter.levels(start_s, end_s)
    a, b = lv['start_s'], lv['end_s']
    inside = [e for e in events if e.end_s > a and e.start_s < b]
    per_event = [d for d in (event_levels(meter, e, a, b) for e in inside) if d is not None]
    dur = b - a
    squeal = union_duration_s([(e.start_s, e.end_s) for e in inside if e.kind == 'squeal'], a, b)
    flanging = union_duration_s([(e.start_s, e.end_s) for e in inside if e.kind == 'flanging'], a, b)
    return PassBySummary(
        label=label, level_reference=level_reference, start_s=a, end_s=b,
        laeq_db=lv['laeq_db'], lafmax_db=lv['lafmax_db'], lcpeak_db=lv['lcpeak_db'],
        band_nominal_hz=tuple(float(f) for f in meter.band_nominal_hz), bands_leq_db=tuple(lv['bands_leq_db']),
        squeal_duration_s=squeal, squeal_share=squeal / dur,
        flanging_duration_s=flanging if flanging_judged else None,
        flanging_share=flanging / dur if flanging_judged else None, tones=tuple(dominant_tones(inside, a, b, n_tones)),
        events=tuple(per_event))


#: Columns of the CSV summary (one row per file or train); bands follow as L_<nominal Hz>.
SUMMARY_COLUMNS = ('label', 'level_reference', 'start_s', 'end_s', 'duration_s', 'laeq_db', 'lafmax_db',
                   'lcpeak_db', 'squeal_duration_s', 'squeal_share', 'flanging_duration_s', 'flanging_share',
                   'tones')


def summary_csv_rows(summaries: Sequence[PassBySummary]) -> list[list[Any]]:
    """Header and one row per summary: the scalar figures, the tones, the band Leq spectrum."""
    if not summaries:
        return [list(SUMMARY_COLUMNS)]
    bands = summaries[0].band_nominal_hz
    rows: list[list[Any]] = [list(SUMMARY_COLUMNS) + [f'Leq_{f:g}Hz' for f in bands]]
    for s in summaries:
        d = s.to_dict()
        tones = ' '.join(f'{t["frequency_hz"]:.1f}Hz@{t["level_db"]:.1f}dB/{t["duration_s"]:.2f}s' for t in d['tones'])
        rows.append([('' if d[c] is None else d[c]) for c in SUMMARY_COLUMNS[:-1]] + [tones]
                    + [('' if v is None else v) for v in d['third_octave_leq_db'].values()])
    return rows


def flanging_text(s: PassBySummary, decimals: int = 1, share: bool = True) -> str:
    """'flanging 1.2 s (3.4 %)' (without the share: 'flanging 1.2 s'), or 'flanging not judged' where
    the sample rate left flanging too little band."""
    if s.flanging_duration_s is None or s.flanging_share is None:
        return 'flanging not judged' + (' (sample rate)' if share else '')
    text = f'flanging {s.flanging_duration_s:.{decimals}f} s'
    return f'{text} ({100 * s.flanging_share:.1f} %)' if share else text


def format_summary(s: PassBySummary) -> str:
    """The printed table of one summary (levels with their reference and weighting).

    Values are formatted from the unrounded figures (no double rounding against the JSON).
    """
    ref = s.level_reference

    def f(v: float | None) -> str:
        return '-' if v is None else f'{v:.1f}'
    lines = [f'pass-by summary [{s.label}] {s.start_s:.2f}-{s.end_s:.2f} s, levels in {ref}:',
             f'  LAeq {f(s.laeq_db)}  LAFmax {f(s.lafmax_db)}  LCpeak {f(s.lcpeak_db)}  '
             f'(A/C weighted, F = 125 ms)',
             f'  squeal {s.squeal_duration_s:.2f} s ({100 * s.squeal_share:.1f} %), '
             + flanging_text(s, 2)]
    if s.tones:
        lines.append('  dominant squeal tones: ' + ', '.join(
            f'{t["frequency_hz"]:.0f} Hz at {t["level_db"]:.1f} ({t["duration_s"]:.1f} s)' for t in s.tones))
    lines.append(f'  one-third-octave Leq (Z) [{ref}]:')
    items = list(zip(s.band_nominal_hz, s.bands_leq_db))
    for i in range(0, len(items), 7):
        lines.append('   ' + ''.join(f'{k:>7g}' for k, _ in items[i:i + 7]))
        lines.append('   ' + ''.join(f'{f(v):>7}' for _, v in items[i:i + 7]))
    return '\n'.join(lines)
