"""Reading and writing WAV files (RIFF WAVE) for the detector and its tests.

Supported: integer PCM of 8 (unsigned), 16, 24 and 32 bits, IEEE float of
32 and 64 bits, plain ``WAVE_FORMAT_PCM`` / ``WAVE_FORMAT_IEEE_FLOAT`` and
``WAVE_FORMAT_EXTENSIBLE`` headers, any number of channels. The parser is
written out here (rather than the stdlib ``wave``, which reads integer PCM
only) so that every malformed file gets an error naming what is wrong:
:class:`WavError`, a :class:`ParameterError` with field ``wav``.

Samples come back as float64 *in the file's units*: integer files keep their
integer values (e.g. -32768..32767 for 16 bit) so that a sensitivity in Pa
per unit applies directly, float files their values (usually full scale 1).

No ROS imports.
"""
from __future__ import annotations

import os
import struct
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from squeal_ros.validation import ParameterError, check_choice, check_int, check_real

_PCM = 0x0001
_FLOAT = 0x0003
_EXTENSIBLE = 0xFFFE
# Sub-format GUIDs of WAVE_FORMAT_EXTENSIBLE: the format code then this tail.
_GUID_TAIL = b'\x00\x00\x00\x00\x10\x00\x80\x00\x00\xaa\x00\x38\x9b\x71'


class WavError(ParameterError):
    """A WAV file is empty, truncated, malformed or of an unsupported format."""

    def __init__(self, path: str | os.PathLike, problem: str, allowed: str = 'a RIFF WAVE file') -> None:
        super().__init__('wav', os.fspath(path), allowed, problem)
        self.problem = problem


@dataclass(frozen=True)
class WavAudio:
    """Audio read from a WAV file.

    Attributes:
        samples: float64 samples in file units; 1-D for one chosen channel,
            (n_frames, n_channels) when all channels were asked for.
        sample_rate_hz: sample rate, Hz.
        bits: bits per sample (container size: 24 for packed 24-bit).
        format: 'int' (PCM) or 'float' (IEEE float).
        full_scale: largest positive value of the format in file units
            (2^(bits-1) - 1 for int, 1.0 for float), for clipping checks.
        n_channels: channels in the file.
    """

    samples: NDArray[np.float64]
    sample_rate_hz: float
    bits: int
    format: str
    full_scale: float
    n_channels: int

    @property
    def duration_s(self) -> float:
        """Length of the recording, s."""
        return self.samples.shape[0] / self.sample_rate_hz


def _chunks(data: bytes):
    """(chunk id, payload start, declared size) of every chunk after the RIFF header."""
    pos = 12
    while pos + 8 <= len(data):
        cid, size = struct.unpack_from('<4sI', data, pos)
        yield cid, pos + 8, size
        pos += 8 + size + (size & 1)  # chunks are padded to even length


def read_wav(path: str | os.PathLike, channel: int | None = 0) -> WavAudio:
    """Read a WAV file.

    Args:
        path: file to read.
        channel: channel index to return (0-based), or None for all
            channels as a 2-D array.

    Raises:
        WavError: missing, empty, truncated, malformed or unsupported file
            (the message names the problem), or a channel out of range.
    """
    try:
        with open(path, 'rb') as fh:
            data = fh.read()
    except OSError as exc:
        raise WavError(path, f'cannot be opened: {exc.strerror or exc}') from exc
    if not data:
        raise WavError(path, 'the file is empty (0 bytes)')
    if len(data) < 12 or data[:4] not in (b'RIFF', b'RF64') or data[8:12] != b'WAVE':
        raise WavError(path, f'no RIFF/WAVE header (first bytes {data[:12]!r})')
    if data[:4] == b'RF64':
        raise WavError(path, 'RF64 (WAV larger than 4 GB) is not supported', 'a RIFF WAVE file < 4 GB')

    fmt = None
    payload = None
    for cid, start, size in _chunks(data):
        if cid == b'fmt ':
            if size < 16 or start + size > len(data):
                raise WavError(path, f'fmt chunk of {size} bytes is too short or truncated')
            fmt = data[start:start + size]
        elif cid == b'data':
            if fmt is None:
                raise WavError(path, 'data chunk before the fmt chunk')
            available = len(data) - start
            if size > available:
                raise WavError(path, f'truncated: data chunk declares {size} bytes, '
                                     f'the file holds {available}')
            payload = data[start:start + size]
            break
    if fmt is None:
        raise WavError(path, 'no fmt chunk')
    if payload is None:
        raise WavError(path, 'no data chunk')

    code, n_ch, rate, _, block_align, bits = struct.unpack_from('<HHIIHH', fmt, 0)
    if code == _EXTENSIBLE:
        if len(fmt) < 40:
            raise WavError(path, f'WAVE_FORMAT_EXTENSIBLE fmt chunk of {len(fmt)} bytes (40 needed)')
        # wValidBitsPerSample (offset 18) is not used: values stay in container
        # units (a 20-bit recording in a 24-bit container reads as 24-bit).
        guid = fmt[24:40]
        if guid[2:] != _GUID_TAIL:
            raise WavError(path, f'unknown WAVE_FORMAT_EXTENSIBLE sub-format {guid.hex()}',
                           'PCM or IEEE float sub-format')
        code = struct.unpack_from('<H', guid, 0)[0]
    if n_ch < 1:
        raise WavError(path, f'{n_ch} channels in the fmt chunk', 'at least 1 channel')
    if rate < 1:
        raise WavError(path, f'sample rate {rate} Hz in the fmt chunk', 'a positive sample rate')
    supported = {(_PCM, 8), (_PCM, 16), (_PCM, 24), (_PCM, 32), (_FLOAT, 32), (_FLOAT, 64)}
    if (code, bits) not in supported:
        kind = {_PCM: 'integer PCM', _FLOAT: 'IEEE float'}.get(code, f'format code 0x{code:04x}')
        raise WavError(path, f'{kind} with {bits} bits per sample is not supported',
                       '8/16/24/32-bit integer PCM or 32/64-bit float')
    width = bits // 8
    if block_align != width * n_ch:
        raise WavError(path, f'block align {block_align} bytes does not match {n_ch} channels '
                             f'of {bits} bits ({width * n_ch} bytes)')
    if len(payload) == 0:
        raise WavError(path, 'the data chunk holds no samples')
    n_frames = len(payload) // block_align
    if n_frames * block_align != len(payload):
        raise WavError(path, f'truncated: data chunk of {len(payload)} bytes is not a whole '
                             f'number of {block_align}-byte frames')

    raw = np.frombuffer(payload, dtype=np.uint8)
    if code == _FLOAT:
        values = np.frombuffer(payload, dtype='<f4' if bits == 32 else '<f8').astype(np.float64)
        full_scale = 1.0
        fmt_name = 'float'
    else:
        fmt_name = 'int'
        full_scale = float(2 ** (bits - 1) - 1)
        if bits == 8:
            values = raw.astype(np.float64) - 128.0  # 8-bit WAV is unsigned, offset 128
        elif bits == 24:
            b = raw.reshape(-1, 3).astype(np.int32)
            v = b[:, 0] | (b[:, 1] << 8) | (b[:, 2] << 16)
            values = np.where(v >= 1 << 23, v - (1 << 24), v).astype(np.float64)
        else:
            values = np.frombuffer(payload, dtype='<i2' if bits == 16 else '<i4').astype(np.float64)
    frames = values.reshape(n_frames, n_ch)
    if channel is None:
        samples = frames
    else:
        ch = check_int('channel', channel, 0)
        if ch >= n_ch:
            raise WavError(path, f'channel {ch} asked for, the file has {n_ch}',
                           f'a channel index in [0, {n_ch - 1}]')
        samples = np.ascontiguousarray(frames[:, ch])
    return WavAudio(samples, float(rate), bits, fmt_name, full_scale, n_ch)


def write_wav(path: str | os.PathLike, samples: ArrayLike, sample_rate_hz: float, bits: int = 16,
              format: str = 'int', extensible: bool = False) -> None:
    """Write a WAV file.

    Args:
        path: file to write.
        samples: 1-D (one channel) or (n_frames, n_channels) values in file
            units: integers of the format's range for 'int' (rounded, clipped),
            floats for 'float'.
        sample_rate_hz: sample rate, Hz (a positive integer value).
        bits: 8, 16, 24 or 32 for 'int'; 32 or 64 for 'float'.
        format: 'int' or 'float'.
        extensible: write a WAVE_FORMAT_EXTENSIBLE header.
    """
    check_choice('format', format, ('int', 'float'))
    allowed = (8, 16, 24, 32) if format == 'int' else (32, 64)
    if bits not in allowed:
        raise ParameterError('bits', bits, 'one of ' + ', '.join(map(str, allowed)))
    rate = check_real('sample_rate_hz', sample_rate_hz, 1.0, 2.0**32 - 1, unit='Hz')
    if rate != int(rate):
        raise ParameterError('sample_rate_hz', sample_rate_hz, 'a whole number of Hz')
    x = np.asarray(samples, dtype=np.float64)
    if x.ndim == 1:
        x = x[:, None]
    if x.ndim != 2 or x.shape[1] < 1:
        raise ParameterError('samples.shape', x.shape, '(n,) or (n, n_channels)')
    if not np.isfinite(x).all():
        raise ParameterError('samples', 'non-finite values', 'finite values')
    n_ch = x.shape[1]
    if format == 'float':
        payload = x.astype('<f4' if bits == 32 else '<f8').tobytes()
        code = _FLOAT
    else:
        code = _PCM
        lo, hi = -(2 ** (bits - 1)), 2 ** (bits - 1) - 1
        v = np.clip(np.round(x), lo, hi).astype(np.int64)
        if bits == 8:
            payload = (v + 128).astype(np.uint8).tobytes()
        elif bits == 24:
            u = (v & 0xFFFFFF).astype(np.uint32).reshape(-1)
            payload = np.stack((u & 0xFF, (u >> 8) & 0xFF, (u >> 16) & 0xFF), axis=1).astype(np.uint8).tobytes()
        else:
            payload = v.astype('<i2' if bits == 16 else '<i4').tobytes()
    width = bits // 8
    block = width * n_ch
    if extensible:
        fmt = struct.pack('<HHIIHHHHI', _EXTENSIBLE, n_ch, int(rate), int(rate) * block, block, bits,
                          22, bits, 0) + struct.pack('<H', code) + _GUID_TAIL
    else:
        fmt = struct.pack('<HHIIHH', code, n_ch, int(rate), int(rate) * block, block, bits)
    body = b'WAVE' + b'fmt ' + struct.pack('<I', len(fmt)) + fmt
    body += b'data' + struct.pack('<I', len(payload)) + payload + (b'\x00' if len(payload) & 1 else b'')
    with open(path, 'wb') as fh:
        fh.write(b'RIFF' + struct.pack('<I', len(body)) + body)
