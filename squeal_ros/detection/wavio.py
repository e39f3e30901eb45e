"""Reading and writing WAV files (RIFF WAVE; RF64, FLAC, Ogg and MP3 read through soundfile).

Files are read in blocks (:class:`AudioStream`), so memory does not grow with
the length of the recording. Supported: integer PCM of 8 (unsigned), 16, 24 and 32 bits, IEEE float of
32 and 64 bits, plain ``WAVE_FORMAT_PCM`` / ``WAVE_FORMAT_IEEE_FLOAT`` and
``WAVE_FORMAT_EXTENSIBLE`` headers, any number of channels. The parser is
written out here (rather than the stdlib ``wave``, which reads integer PCM
only) so that every malformed file gets an error naming what is wrong:
:class:`WavError`, a :class:`ParameterError` with field ``wav``.

Samples come back as float64 *in the file's units*: integer files keep their
integer values (e.g. -32768..32767 for 16 bit) so that a sensitivity in Pa
per unit applies directly, float files their values (usually full scale 1).

Lossy files (Ogg Vorbis or Opus, MP3: recordings from phones and public archives) are decoded by
libsndfile to float, full scale 1, and read as float files are (format 'float', 32 bits): the
coder keeps the loud tones of squeal but removes what its psychoacoustic model finds masked and
low-passes the high band at low bit rates (an MP3 at 128 kbit/s typically above 16 kHz), so a
lossy file is a weaker basis for the flanging rule and for levels than the original.

No ROS imports.
"""
from __future__ import annotations

import math
import os
import struct
from collections.abc import Iterator
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from squeal_ros.validation import ParameterError, check_choice, check_int, check_real

_PCM = 0x0001
_FLOAT = 0x0003
_EXTENSIBLE = 0xFFFE
# Sub-format GUIDs of WAVE_FORMAT_EXTENSIBLE: the format code then this tail.
_GUID_TAIL = b'\x00\x00\x00\x00\x10\x00\x80\x00\x00\xaa\x00\x38\x9b\x71'


#: What :class:`AudioStream` reads, as the errors name it.
READABLE = 'a WAV (RIFF WAVE or RF64), FLAC, Ogg (Vorbis, Opus, FLAC) or MP3 file'


def container_of(head: bytes) -> str | None:
    """The container a file's first 12 bytes announce: 'wav', 'rf64', 'flac', 'ogg', 'mp3' or None.

    An MP3 file starts with an ID3v2 tag or directly with an MPEG audio frame (11 sync bits set)."""
    if head[:4] == b'RIFF' and head[8:12] == b'WAVE':
        return 'wav'
    if head[:4] == b'RF64' and head[8:12] == b'WAVE':
        return 'rf64'
    if head[:4] == b'fLaC':
        return 'flac'
    if head[:4] == b'OggS':
        return 'ogg'
    if head[:3] == b'ID3' or (len(head) >= 2 and head[0] == 0xFF and head[1] & 0xE0 == 0xE0):
        return 'mp3'
    return None


#: Names of the containers in messages, by :func:`container_of`'s answer.
CONTAINER_NAMES = {'wav': 'WAV', 'rf64': 'RF64', 'flac': 'FLAC', 'ogg': 'Ogg', 'mp3': 'MP3'}


class WavError(ParameterError):
    """An audio file (WAV, RF64, FLAC, Ogg or MP3) is empty, truncated, malformed or of an unsupported
    format; its field is ``audio`` whatever the container (the name is the WAV reader's, kept)."""

    def __init__(self, path: str | os.PathLike, problem: str, allowed: str = READABLE) -> None:
        super().__init__('audio', os.fspath(path), allowed, problem)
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
            (2^(bits-1) - 1 for int, 1.0 for float): the dBFS reference; a
            clipping threshold for integer files only (see :func:`level_calibration`).
        n_channels: channels in the file.
        damage: what was wrong with a file read all the same (cut off: its whole frames present
            were read), None for a sound file; see :attr:`WavInfo.damage`.
    """

    samples: NDArray[np.float64]
    sample_rate_hz: float
    bits: int
    format: str
    full_scale: float
    n_channels: int
    damage: str | None = None

    @property
    def duration_s(self) -> float:
        """Length of the recording, s."""
        return self.samples.shape[0] / self.sample_rate_hz


@dataclass(frozen=True)
class WavInfo:
    """Format of an audio file (what :class:`AudioStream` reads).

    Attributes: as :class:`WavAudio`, plus ``n_frames`` (frames in the file)
    and ``container`` ('wav', 'rf64', 'flac', 'ogg' or 'mp3').
    ``damage``: a file cut off (a recorder losing power, a copy interrupted, a streamed WAV whose
    header sizes were never written) is read up to its last whole frame, and this says what was
    wrong; None for a sound file. A FLAC file's header declares its length, so its damage shows
    only where decoding fails: :attr:`AudioStream.info` then holds the frames read.
    """

    sample_rate_hz: float
    bits: int
    format: str
    full_scale: float
    n_channels: int
    n_frames: int
    container: str
    damage: str | None = None

    @property
    def duration_s(self) -> float:
        """Length of the recording, s."""
        return self.n_frames / self.sample_rate_hz


class AudioStream:
    """A WAV, RF64, FLAC, Ogg or MP3 file read block by block (bounded memory).

    RIFF WAVE files are parsed here (every malformed header gets an error
    naming the problem); RF64 (WAV beyond 4 GB, written by sound level meters),
    FLAC, Ogg (Vorbis, Opus or FLAC) and MP3 go through ``soundfile`` (libsndfile),
    recognised by their first bytes, not their names. Values are float64 in
    file units for every container (integer formats keep their integer values;
    lossy ones are decoded to float, full scale 1: see the module notes).

    Args:
        path: file to read.
        channel: channel index (0-based) or None for all channels.

    Use as a context manager, or call :meth:`close`.
    """

    def __init__(self, path: str | os.PathLike, channel: int | None = 0) -> None:
        self.path = path
        self._fh: Any = None
        self._sf: Any = None
        try:
            self._fh = open(path, 'rb')
            size = os.fstat(self._fh.fileno()).st_size
            head = self._fh.read(12)
        except OSError as exc:
            self.close()
            raise WavError(path, f'cannot be opened: {exc.strerror or exc}') from exc
        try:
            if size == 0:
                raise WavError(path, 'the file is empty (0 bytes)')
            container = container_of(head)
            if container is None:
                raise WavError(path, f'no RIFF/WAVE, RF64, FLAC, Ogg or MP3 header (first bytes {head!r})')
            if container == 'wav':
                self.info = self._parse_riff(size)
            else:
                self.info = self._open_soundfile(container)
            n_ch = self.info.n_channels
            if channel is not None:
                ch = check_int('channel', channel, 0)
                if ch >= n_ch:
                    raise WavError(path, f'channel {ch} asked for, the file has {n_ch}',
                                   f'a channel index in [0, {n_ch - 1}]')
            self.channel = channel
            self._done = 0
        except BaseException:
            self.close()
            raise

    def __enter__(self) -> AudioStream:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Release the file."""
        if self._sf is not None:
            self._sf.close()
            self._sf = None
        if self._fh is not None:
            self._fh.close()
            self._fh = None

    def _open_soundfile(self, container: str) -> WavInfo:
        import soundfile  # libsndfile: loaded only for the containers it reads

        kind = CONTAINER_NAMES[container]
        try:
            sf = soundfile.SoundFile(self._fh.name)
        except (RuntimeError, soundfile.LibsndfileError) as exc:
            raise WavError(self.path, f'{kind} file that libsndfile cannot read: {exc}',
                           'a readable ' + READABLE.removeprefix('a ')) from exc
        # The lossy coders decode to float, full scale 1 (libsndfile's float reading of them).
        subtypes = {'PCM_S8': (8, 'int'), 'PCM_U8': (8, 'int'), 'PCM_16': (16, 'int'), 'PCM_24': (24, 'int'),
                    'PCM_32': (32, 'int'), 'FLOAT': (32, 'float'), 'DOUBLE': (64, 'float'),
                    'VORBIS': (32, 'float'), 'OPUS': (32, 'float'), 'MPEG_LAYER_I': (32, 'float'),
                    'MPEG_LAYER_II': (32, 'float'), 'MPEG_LAYER_III': (32, 'float')}
        if sf.subtype not in subtypes:
            sf.close()
            raise WavError(self.path, f'{kind} sub-format {sf.subtype} is not supported',
                           '8/16/24/32-bit integer PCM, 32/64-bit float, Vorbis, Opus or MPEG audio')
        if sf.frames == 0:
            sf.close()
            raise WavError(self.path, f'libsndfile finds no samples in the {kind} stream (empty, or cut off: '
                                      'a truncated Ogg file loses the end page that gives its length)')
        self._sf = sf
        bits, fmt = subtypes[sf.subtype]
        # libsndfile scales integers by 2^-(bits-1) when reading floats: multiply back to file units.
        self._sf_scale = float(2 ** (bits - 1)) if fmt == 'int' else 1.0
        full = float(2 ** (bits - 1) - 1) if fmt == 'int' else 1.0
        return WavInfo(float(sf.samplerate), bits, fmt, full, sf.channels, sf.frames, container)

    def _parse_riff(self, size: int) -> WavInfo:
        path, fh = self.path, self._fh
        fmt = None
        pos = 12
        data_start = data_size = None
        damage: str | None = None
        while pos + 8 <= size:
            fh.seek(pos)
            cid, csize = struct.unpack('<4sI', fh.read(8))
            start = pos + 8
            if cid == b'fmt ':
                if csize < 16 or start + csize > size:
                    raise WavError(path, f'fmt chunk of {csize} bytes is too short or truncated')
                fmt = fh.read(csize)
            elif cid == b'data':
                if fmt is None:
                    raise WavError(path, 'data chunk before the fmt chunk')
                available = size - start
                if csize > available:
                    # Cut off, or streamed (a pipe cannot go back to write the sizes: 0xFFFFFFFF):
                    # the bytes present are the recording's start, read as far as they go.
                    damage = f'cut off: the data chunk declares {csize} bytes, the file holds {available}'
                    csize = available
                elif csize == 0 and available > 0:
                    # A recorder stopped before it wrote the size (it writes 0 first).
                    damage = f'the data chunk declares 0 bytes (a header never finished) and {available} follow'
                    csize = available
                data_start, data_size = start, csize
                break
            pos = start + csize + (csize & 1)  # chunks are padded to even length
        if fmt is None:
            raise WavError(path, 'no fmt chunk')
        if data_start is None or data_size is None:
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
        n_frames = data_size // block_align
        if n_frames == 0:
            raise WavError(path, 'the data chunk holds no samples' if data_size == 0 and damage is None else
                           f'the data chunk holds no whole {block_align}-byte frame ({data_size} bytes)')
        if n_frames * block_align != data_size:
            part = f'the last frame is cut off ({data_size % block_align} of {block_align} bytes)'
            damage = part if damage is None else f'{damage}, and {part}'
        if damage is not None:
            damage += f': the {n_frames} whole frames present ({n_frames / rate:.3f} s) are read'
        self._code, self._width, self._block_align = code, width, block_align
        self._data_start = data_start
        fmt_name = 'float' if code == _FLOAT else 'int'
        full_scale = 1.0 if code == _FLOAT else float(2 ** (bits - 1) - 1)
        return WavInfo(float(rate), bits, fmt_name, full_scale, n_ch, n_frames, 'wav', damage)

    def _decode(self, payload: bytes) -> NDArray[np.float64]:
        bits = self.info.bits
        if self._code == _FLOAT:
            return np.frombuffer(payload, dtype='<f4' if bits == 32 else '<f8').astype(np.float64)
        if bits == 8:
            return np.frombuffer(payload, dtype=np.uint8).astype(np.float64) - 128.0  # 8-bit WAV is unsigned
        if bits == 24:
            b = np.frombuffer(payload, dtype=np.uint8).reshape(-1, 3).astype(np.int32)
            v = b[:, 0] | (b[:, 1] << 8) | (b[:, 2] << 16)
            return np.where(v >= 1 << 23, v - (1 << 24), v).astype(np.float64)
        return np.frombuffer(payload, dtype='<i2' if bits == 16 else '<i4').astype(np.float64)

    def read(self, n_frames: int) -> NDArray[np.float64]:
        """Up to ``n_frames`` next frames (fewer at the end, empty after it), float64 in file units."""
        n = min(check_int('n_frames', n_frames, 1), self.info.n_frames - self._done)
        n_ch = self.info.n_channels
        if n <= 0:
            return np.zeros(0) if self.channel is not None else np.zeros((0, n_ch))
        if self._sf is not None:
            import soundfile
            try:
                frames = self._sf.read(n, dtype='float64', always_2d=True) * self._sf_scale
            except (RuntimeError, soundfile.LibsndfileError) as exc:
                # The header (FLAC's STREAMINFO) declares the length; a file cut off or damaged
                # after it fails only here, in the middle of the stream.
                kind = CONTAINER_NAMES[self.info.container]
                problem = (f'{kind} data cannot be decoded after frame {self._done} of '
                           f'{self.info.n_frames} (libsndfile: {exc}): the file is truncated or damaged')
                if self._done == 0:
                    raise WavError(self.path, problem) from exc
                # What was decoded stands (a recording's start): the stream ends here, and says why.
                self.info = replace(self.info, n_frames=self._done,
                                    damage=f'{problem}; the first {self._done} frames '
                                           f'({self._done / self.info.sample_rate_hz:.3f} s) are read')
                return np.zeros(0) if self.channel is not None else np.zeros((0, n_ch))
            if frames.shape[0] < n:
                # libsndfile stops early where a stream ends before its declared length. An MP3
                # stream declares none (without a Xing header its length is libsndfile's estimate
                # from the bit rate): there it is no damage.
                end = self._done + frames.shape[0]
                damage = None if self.info.container == 'mp3' else (
                    f'{CONTAINER_NAMES[self.info.container]} stream ends after frame {end} of the '
                    f'{self.info.n_frames} its header declares: the frames present are read')
                self.info = replace(self.info, n_frames=end, damage=self.info.damage or damage)
        else:
            self._fh.seek(self._data_start + self._done * self._block_align)
            frames = self._decode(self._fh.read(n * self._block_align)).reshape(n, n_ch)
        self._done += frames.shape[0]
        if self.channel is None:
            return frames
        return np.ascontiguousarray(frames[:, self.channel])

    def blocks(self, n_frames: int) -> Iterator[NDArray[np.float64]]:
        """The rest of the file in blocks of ``n_frames`` frames (the last one shorter)."""
        while True:
            x = self.read(n_frames)
            if x.shape[0] == 0:
                return
            yield x


def read_wav(path: str | os.PathLike, channel: int | None = 0) -> WavAudio:
    """Read a whole WAV (or RF64, FLAC, Ogg, MP3) file; see :class:`AudioStream` for long files.

    Args:
        path: file to read.
        channel: channel index to return (0-based), or None for all
            channels as a 2-D array.

    Raises:
        WavError: missing, empty, truncated, malformed or unsupported file
            (the message names the problem), or a channel out of range.
    """
    with AudioStream(path, channel) as stream:
        shape = (stream.info.n_frames,) if channel is not None else (stream.info.n_frames, stream.info.n_channels)
        samples = np.empty(shape)
        done = 0
        # In blocks: a FLAC file cut off keeps what decodes before the damage (one read would lose it).
        for x in stream.blocks(1 << 16):
            samples[done:done + x.shape[0]] = x
            done += x.shape[0]
        info = stream.info
    return WavAudio(samples[:done], info.sample_rate_hz, info.bits, info.format, info.full_scale, info.n_channels,
                    info.damage)


#: Level references of the outputs.
CALIBRATED = 'dB re 20 uPa'
UNCALIBRATED = 'dBFS'
#: Default minimum tone and flanging level of the detector per reference: dB re 20 uPa; dBFS.
DEFAULT_MIN_LEVEL = {CALIBRATED: 30.0, UNCALIBRATED: -100.0}


@dataclass(frozen=True)
class LevelCalibration:
    """How file units become the pressure the detector and the level meters see.

    Attributes:
        sensitivity_pa_per_unit: multiplier applied to the file values.
            Uncalibrated, it is sqrt(2) 20 uPa / full scale, so that levels
            "in dB re 20 uPa" of the scaled samples read in dBFS (0 dBFS: a
            sine whose peak is full scale, AES17).
        clip_full_scale: clipping threshold in file units, or None (no check).
        level_reference: :data:`CALIBRATED` or :data:`UNCALIBRATED`.
    """

    sensitivity_pa_per_unit: float
    clip_full_scale: float | None
    level_reference: str


def level_calibration(file_format: str, bits: int, sensitivity_pa_per_unit: float | None = None,
                      full_scale: float | None = None) -> LevelCalibration:
    """The one rule both command-line tools use for a file's levels and clipping.

    - With a sensitivity (Pa per file unit) levels are dB re 20 uPa, without
      one dBFS.
    - Full scale (file units) is what the user gives; without it, an integer
      file's is 2^(bits-1) - 1 and a float file has no clipping threshold: a
      float file holding pressure in Pa is read as it is, values beyond 1
      are not clipped. Its dBFS reference is then 1.0, the nominal float
      full scale.
    """
    check_choice('format', file_format, ('int', 'float'))
    fs_given = None if full_scale is None else check_real('--full-scale', full_scale, 0.0, lo_open=True,
                                                          unit='file units')
    nominal = float(2 ** (bits - 1) - 1) if file_format == 'int' else 1.0
    clip = fs_given if fs_given is not None else (nominal if file_format == 'int' else None)
    if sensitivity_pa_per_unit is not None:
        sens = check_real('--sensitivity', sensitivity_pa_per_unit, 0.0, lo_open=True, unit='Pa per unit')
        return LevelCalibration(sens, clip, CALIBRATED)
    ref_fs = fs_given if fs_given is not None else nominal
    return LevelCalibration(math.sqrt(2.0) * 20e-6 / ref_fs, clip, UNCALIBRATED)


def _check_output_format(sample_rate_hz: float, bits: int, format: str) -> float:
    """The sample rate of a WAV to write, after checking it (whole Hz) and the sample format."""
    check_choice('format', format, ('int', 'float'))
    allowed = (8, 16, 24, 32) if format == 'int' else (32, 64)
    if bits not in allowed:
        raise ParameterError('bits', bits, 'one of ' + ', '.join(map(str, allowed)))
    rate = check_real('sample_rate_hz', sample_rate_hz, 1.0, 2.0**32 - 1, unit='Hz')
    if rate != int(rate):
        raise ParameterError('sample_rate_hz', sample_rate_hz, 'a whole number of Hz')
    return rate


class WavWriter:
    """A WAV file written block by block (32-bit float or integer PCM), sizes patched on close.

    Args:
        path: file to write.
        sample_rate_hz: sample rate, Hz (a whole number).
        n_channels: channels.
        bits, format: as :func:`write_wav`.
    """

    def __init__(self, path: str | os.PathLike, sample_rate_hz: float, n_channels: int = 1, bits: int = 32,
                 format: str = 'float') -> None:
        rate = _check_output_format(sample_rate_hz, bits, format)
        self.n_channels = check_int('n_channels', n_channels, 1, 65535)
        self.bits, self.format = bits, format
        block = bits // 8 * self.n_channels
        fmt = struct.pack('<HHIIHH', _FLOAT if format == 'float' else _PCM, self.n_channels, int(rate),
                          int(rate) * block, block, bits)
        self._fh: Any = open(path, 'wb')
        self._fh.write(b'RIFF\0\0\0\0WAVEfmt ' + struct.pack('<I', len(fmt)) + fmt + b'data\0\0\0\0')
        self._data_pos = self._fh.tell() - 4
        self.n_frames = 0
        self._bytes = 0

    def write(self, samples: ArrayLike) -> None:
        """Append frames: 1-D for one channel or (n, n_channels), in file units."""
        x = np.asarray(samples, dtype=np.float64)
        if x.ndim == 1:
            x = x[:, None]
        if x.ndim != 2 or x.shape[1] != self.n_channels:
            raise ParameterError('samples.shape', x.shape, f'(n,) or (n, {self.n_channels})')
        if not np.isfinite(x).all():
            raise ParameterError('samples', 'non-finite values', 'finite values')
        payload = _encode(x, self.bits, self.format)
        if self._bytes + len(payload) > 0xFFFFFFFF - 64:
            raise ParameterError('wav', self._fh.name, 'a WAV file smaller than 4 GB (RIFF size field)')
        self._fh.write(payload)
        self._bytes += len(payload)
        self.n_frames += x.shape[0]

    def close(self) -> None:
        """Pad, write the chunk sizes and close."""
        if self._fh is None:
            return
        if self._bytes & 1:
            self._fh.write(b'\x00')
        end = self._fh.tell()
        self._fh.seek(4)
        self._fh.write(struct.pack('<I', end - 8))
        self._fh.seek(self._data_pos)
        self._fh.write(struct.pack('<I', self._bytes))
        self._fh.close()
        self._fh = None

    def __enter__(self) -> WavWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _encode(x: NDArray[np.float64], bits: int, format: str) -> bytes:
    if format == 'float':
        return x.astype('<f4' if bits == 32 else '<f8').tobytes()
    lo, hi = -(2 ** (bits - 1)), 2 ** (bits - 1) - 1
    v = np.clip(np.round(x), lo, hi).astype(np.int64)
    if bits == 8:
        return (v + 128).astype(np.uint8).tobytes()
    if bits == 24:
        u = (v & 0xFFFFFF).astype(np.uint32).reshape(-1)
        return np.stack((u & 0xFF, (u >> 8) & 0xFF, (u >> 16) & 0xFF), axis=1).astype(np.uint8).tobytes()
    return v.astype('<i2' if bits == 16 else '<i4').tobytes()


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
    rate = _check_output_format(sample_rate_hz, bits, format)
    x = np.asarray(samples, dtype=np.float64)
    if x.ndim == 1:
        x = x[:, None]
    if x.ndim != 2 or x.shape[1] < 1:
        raise ParameterError('samples.shape', x.shape, '(n,) or (n, n_channels)')
    if not np.isfinite(x).all():
        raise ParameterError('samples', 'non-finite values', 'finite values')
    n_ch = x.shape[1]
    payload = _encode(x, bits, format)
    code = _FLOAT if format == 'float' else _PCM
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
