"""Tests of squeal_ros.detection.wavio: round trips, scipy cross-checks, clear errors."""
from __future__ import annotations

import struct

import numpy as np
import pytest
from scipy.io import wavfile

from squeal_ros.detection.audio import AudioConditioner, AudioConfig
from squeal_ros.detection.wavio import (
    CALIBRATED,
    UNCALIBRATED,
    AudioStream,
    WavError,
    WavWriter,
    level_calibration,
    read_wav,
    write_wav,
)
from squeal_ros.validation import ParameterError

FS = 48000


def _int_signal(bits, n=1000, n_ch=1, seed=0):
    rng = np.random.default_rng(seed)
    lo, hi = -(2 ** (bits - 1)), 2 ** (bits - 1) - 1
    x = rng.integers(lo, hi, size=(n, n_ch), endpoint=True).astype(float)
    x[0, :] = lo  # the extremes must survive
    x[1, :] = hi
    return x[:, 0] if n_ch == 1 else x


@pytest.mark.parametrize('extensible', [False, True])
@pytest.mark.parametrize('bits', [8, 16, 24, 32])
def test_int_round_trip(tmp_path, bits, extensible):
    x = _int_signal(bits, n_ch=3)
    path = tmp_path / f'i{bits}.wav'
    write_wav(path, x, FS, bits=bits, extensible=extensible)
    wav = read_wav(path, channel=None)
    np.testing.assert_array_equal(wav.samples, x)
    assert (wav.bits, wav.format, wav.n_channels, wav.sample_rate_hz) == (bits, 'int', 3, FS)
    assert wav.full_scale == 2 ** (bits - 1) - 1
    assert wav.duration_s == pytest.approx(1000 / FS)
    mono = read_wav(path, channel=2)
    np.testing.assert_array_equal(mono.samples, x[:, 2])
    assert mono.samples.ndim == 1 and mono.samples.flags.c_contiguous


@pytest.mark.parametrize('extensible', [False, True])
@pytest.mark.parametrize('bits', [32, 64])
def test_float_round_trip(tmp_path, bits, extensible):
    x = np.random.default_rng(1).uniform(-1.0, 1.0, (500, 2))
    path = tmp_path / f'f{bits}.wav'
    write_wav(path, x, 44100, bits=bits, format='float', extensible=extensible)
    wav = read_wav(path, channel=1)
    expected = x[:, 1].astype(np.float32).astype(float) if bits == 32 else x[:, 1]
    np.testing.assert_array_equal(wav.samples, expected)
    assert (wav.bits, wav.format, wav.full_scale, wav.sample_rate_hz) == (bits, 'float', 1.0, 44100.0)


@pytest.mark.parametrize('dtype', [np.int16, np.int32, np.float32, np.uint8])
def test_files_written_by_scipy_read_back(tmp_path, dtype):
    """Independent writer: scipy.io.wavfile."""
    rng = np.random.default_rng(2)
    if np.dtype(dtype).kind == 'f':
        x = rng.uniform(-1, 1, (300, 2)).astype(dtype)
        expected = x.astype(float)
    else:
        info = np.iinfo(dtype)
        x = rng.integers(info.min, info.max, (300, 2), endpoint=True).astype(dtype)
        expected = x.astype(float) - (128.0 if dtype == np.uint8 else 0.0)
    path = tmp_path / 'scipy.wav'
    wavfile.write(path, 22050, x)
    wav = read_wav(path, channel=None)
    np.testing.assert_array_equal(wav.samples, expected)
    assert wav.sample_rate_hz == 22050.0


@pytest.mark.parametrize('bits,dtype', [(16, np.int16), (32, np.int32)])
def test_files_written_here_read_by_scipy(tmp_path, bits, dtype):
    x = _int_signal(bits, n=400, n_ch=2, seed=3)
    path = tmp_path / 'ours.wav'
    write_wav(path, x, FS, bits=bits)
    rate, data = wavfile.read(path)
    assert rate == FS and data.dtype == dtype
    np.testing.assert_array_equal(data, x.astype(dtype))


def test_24_bit_byte_layout(tmp_path):
    """24-bit PCM is little-endian two's complement: -2 -> FE FF FF, 0x123456 -> 56 34 12."""
    path = tmp_path / 'b24.wav'
    write_wav(path, [-2.0, float(0x123456)], 8000, bits=24)
    raw = path.read_bytes()
    assert raw[-6:] == bytes([0xFE, 0xFF, 0xFF, 0x56, 0x34, 0x12])
    np.testing.assert_array_equal(read_wav(path).samples, [-2.0, 0x123456])


def test_int_write_rounds_and_clips(tmp_path):
    path = tmp_path / 'clip.wav'
    write_wav(path, [1.4, -1.6, 40000.0, -40000.0], FS, bits=16)
    np.testing.assert_array_equal(read_wav(path).samples, [1.0, -2.0, 32767.0, -32768.0])


def test_unknown_chunks_and_odd_padding_are_skipped(tmp_path):
    fmt = struct.pack('<HHIIHH', 1, 1, 8000, 16000, 2, 16)
    junk = b'LIST' + struct.pack('<I', 3) + b'abc' + b'\x00'  # odd size, padded
    data = b'data' + struct.pack('<I', 4) + struct.pack('<hh', -5, 7)
    body = b'WAVE' + junk + b'fmt ' + struct.pack('<I', 16) + fmt + data
    path = tmp_path / 'junk.wav'
    path.write_bytes(b'RIFF' + struct.pack('<I', len(body)) + body)
    np.testing.assert_array_equal(read_wav(path).samples, [-5.0, 7.0])


def _good_file(tmp_path, n=100):
    path = tmp_path / 'good.wav'
    write_wav(path, np.arange(n, dtype=float), FS, bits=16)
    return path, path.read_bytes()


@pytest.mark.parametrize('make,fragment', [
    (lambda raw: b'', 'empty'),
    (lambda raw: raw[:36], 'no data chunk'),
    (lambda raw: raw[:20], 'too short or truncated'),
    (lambda raw: b'hello world, not a wav file', 'no RIFF/WAVE, RF64, FLAC, Ogg or MP3 header'),
    (lambda raw: raw[:20] + struct.pack('<H', 7) + raw[22:], 'format code 0x0007'),          # mu-law
    (lambda raw: raw[:34] + struct.pack('<H', 12) + raw[36:], 'integer PCM with 12 bits'),
    (lambda raw: raw[:22] + struct.pack('<H', 0) + raw[24:], '0 channels'),
    (lambda raw: raw[:32] + struct.pack('<H', 4) + raw[34:], 'block align'),
    (lambda raw: raw[:40] + struct.pack('<I', 0), 'holds no samples'),
    (lambda raw: b'RF64' + raw[4:30], 'RF64 file that libsndfile cannot read'),
    (lambda raw: b'fLaC' + raw[4:30], 'FLAC file that libsndfile cannot read'),
    (lambda raw: b'OggS' + raw[4:30], 'Ogg file that libsndfile cannot read'),
    (lambda raw: b'ID3' + raw[3:30], 'MP3 file that libsndfile cannot read'),
])
def test_bad_files_give_clear_errors(tmp_path, make, fragment):
    _, raw = _good_file(tmp_path)
    path = tmp_path / 'bad.wav'
    path.write_bytes(make(raw))
    with pytest.raises(WavError) as err:
        read_wav(path)
    assert fragment in str(err.value)
    assert isinstance(err.value, ParameterError) and err.value.field == 'audio'
    assert str(path) in str(err.value)


def test_missing_file_and_bad_channel(tmp_path):
    with pytest.raises(WavError, match='cannot be opened'):
        read_wav(tmp_path / 'nope.wav')
    path, _ = _good_file(tmp_path)
    with pytest.raises(WavError, match=r'channel 1 asked for, the file has 1'):
        read_wav(path, channel=1)
    with pytest.raises(ParameterError):
        read_wav(path, channel=-1)


def test_write_errors(tmp_path):
    with pytest.raises(ParameterError):
        write_wav(tmp_path / 'x.wav', [0.0], FS, bits=12)
    with pytest.raises(ParameterError):
        write_wav(tmp_path / 'x.wav', [0.0], FS, bits=16, format='float')
    with pytest.raises(ParameterError):
        write_wav(tmp_path / 'x.wav', [np.nan], FS)
    with pytest.raises(ParameterError):
        write_wav(tmp_path / 'x.wav', [0.0], 44100.5)


def test_full_scale_feeds_clipping_check(tmp_path):
    """A WAV at full scale is flagged as clipped by the conditioner using WavAudio.full_scale."""
    x = np.zeros(4800)
    x[100:110] = 32767.0
    x[200:205] = -32768.0
    path = tmp_path / 'clipped.wav'
    write_wav(path, x, FS, bits=16)
    wav = read_wav(path)
    cond = AudioConditioner(AudioConfig(wav.sample_rate_hz, sensitivity_pa_per_unit=1e-4,
                                        full_scale=wav.full_scale))
    _, report = cond.push(wav.samples)
    assert report.clipped and report.issues[0].count == 15


@pytest.mark.parametrize('container,subtype,bits', [('RF64', 'PCM_24', 24), ('RF64', 'FLOAT', 32),
                                                     ('FLAC', 'PCM_16', 16), ('FLAC', 'PCM_24', 24)])
def test_rf64_and_flac_through_soundfile_keep_file_units(tmp_path, container, subtype, bits):
    """Independent writer: libsndfile. Integer files read back as their integer values."""
    import soundfile
    x = _int_signal(bits if subtype.startswith('PCM') else 16, n=3000, n_ch=2, seed=5)
    if subtype == 'FLOAT':
        x = x / 32768.0 * 3.5   # float file of pressure in Pa, beyond 1.0
    path = tmp_path / f'x.{container.lower()}'
    soundfile.write(path, x if subtype == 'FLOAT' else (x / 2 ** (bits - 1)), 32768, subtype=subtype,
                    format=container)
    wav = read_wav(path, channel=1)
    expected = x[:, 1].astype(np.float32).astype(float) if subtype == 'FLOAT' else x[:, 1]
    np.testing.assert_array_equal(wav.samples, expected)
    assert (wav.bits, wav.format, wav.sample_rate_hz, wav.n_channels) == (
        bits, 'float' if subtype == 'FLOAT' else 'int', 32768.0, 2)
    with AudioStream(path, channel=None) as st:
        assert st.info.container == container.lower() and st.info.n_frames == 3000
        blocks = list(st.blocks(1000 - 7))
    assert [b.shape[0] for b in blocks] == [993, 993, 993, 21]
    np.testing.assert_array_equal(np.vstack(blocks)[:, 1], expected)


def test_blocks_equal_the_whole_file_and_writer_round_trip(tmp_path):
    x = _int_signal(24, n=10001, n_ch=3, seed=9)
    path = tmp_path / 'big.wav'
    with WavWriter(path, FS, n_channels=3, bits=24, format='int') as w:
        for i in range(0, 10001, 4096):
            w.write(x[i:i + 4096])
    whole = read_wav(path, channel=None)
    np.testing.assert_array_equal(whole.samples, x)
    assert wavfile.read(path)[1].shape == (10001, 3)   # scipy reads the header we patched
    with AudioStream(path, channel=2) as st:
        got = np.concatenate(list(st.blocks(777)))
    np.testing.assert_array_equal(got, x[:, 2])
    f = tmp_path / 'f.wav'
    with WavWriter(f, 24000) as w:
        w.write(np.array([0.5, -3.25, 12.0]))
    np.testing.assert_array_equal(read_wav(f).samples, [0.5, -3.25, 12.0])
    with pytest.raises(ParameterError, match='samples.shape'):
        WavWriter(tmp_path / 'g.wav', 24000, n_channels=2).write(np.zeros(3))


def test_level_calibration_rule():
    """dB re 20 uPa with a sensitivity, dBFS without; float files are not clipped unless told."""
    c = level_calibration('float', 32)
    assert c.level_reference == UNCALIBRATED and c.clip_full_scale is None
    assert c.sensitivity_pa_per_unit == pytest.approx(np.sqrt(2) * 20e-6)
    c = level_calibration('float', 32, sensitivity_pa_per_unit=1.0)
    assert (c.level_reference, c.clip_full_scale, c.sensitivity_pa_per_unit) == (CALIBRATED, None, 1.0)
    c = level_calibration('float', 32, 1.0, full_scale=200.0)
    assert c.clip_full_scale == 200.0
    c = level_calibration('int', 16)
    assert c.clip_full_scale == 32767 and c.sensitivity_pa_per_unit == pytest.approx(np.sqrt(2) * 20e-6 / 32767)
    assert level_calibration('int', 24, full_scale=1000.0).sensitivity_pa_per_unit == pytest.approx(
        np.sqrt(2) * 20e-6 / 1000.0)
    with pytest.raises(ParameterError, match='--full-scale'):
        level_calibration('int', 16, full_scale=0.0)


@pytest.mark.parametrize('fmt,subtype,suffix', [('OGG', 'VORBIS', 'ogg'), ('OGG', 'OPUS', 'opus'),
                                                ('MP3', 'MPEG_LAYER_III', 'mp3')])
def test_lossy_files_decode_to_float_full_scale_one(tmp_path, fmt, subtype, suffix):
    """Ogg Vorbis and Opus and MP3, written by libsndfile's encoders and read here by content (the
    name says nothing: the files are called .dat): the decoded float stays in time with the
    original (no coder delay left), a 3 kHz tone at -20 dBFS keeps its amplitude within 0.3 dB and
    its frequency, and squeal-detect's analysis finds it as one squeal event."""
    import soundfile

    from squeal_ros.cli import detect as detect_cli
    fs, f0 = 48000, 3000.0
    rng = np.random.default_rng(3)
    n = 3 * fs
    t = np.arange(n) / fs
    tone = np.where((t >= 0.5) & (t < 2.5), 0.1 * np.sin(2 * np.pi * f0 * t), 0.0)
    x = tone + 0.003 * rng.standard_normal(n)
    path = tmp_path / 'rec.dat'
    soundfile.write(path, x, fs, format=fmt, subtype=subtype)
    wav = read_wav(path)
    assert (wav.format, wav.bits, wav.full_scale, wav.sample_rate_hz) == ('float', 32, 1.0, fs)
    with AudioStream(path) as st:
        assert st.info.container == ('mp3' if fmt == 'MP3' else 'ogg')
    y = wav.samples
    assert abs(y.size - n) <= 0.01 * n
    seg = slice(fs, 2 * fs)   # inside the tone: lag and amplitude against the original
    lags = np.arange(-200, 201)
    lag = lags[np.argmax([np.dot(x[seg], y[seg.start + k:seg.stop + k]) for k in lags])]
    assert lag == 0
    amp = np.sqrt(2.0 * np.mean(y[seg] ** 2))
    assert 20.0 * np.log10(amp / 0.1) == pytest.approx(0.0, abs=0.3)
    result = detect_cli.analyse(detect_cli.build_parser().parse_args([str(path)]))
    squeal = [e for e in result['events'] if e['kind'] == 'squeal']
    assert len(squeal) == 1 and squeal[0]['frequency_hz'] == pytest.approx(f0, abs=2.0)
    assert squeal[0]['start_s'] == pytest.approx(0.5, abs=0.1) and squeal[0]['end_s'] == pytest.approx(2.5, abs=0.1)
    # -20 dBFS peak: a sine of amplitude 0.1 is -20 dB re full scale (AES17, as the WAV files)
    assert squeal[0]['level_db'] == pytest.approx(-20.0, abs=0.5)


@pytest.mark.parametrize('cut,n,what', [
    (lambda raw: raw[:-1], 99, ['cut off: the data chunk declares 200 bytes, the file holds 199',
                                'the last frame is cut off (1 of 2 bytes)', 'the 99 whole frames present']),
    (lambda raw: raw[:-50], 75, ['declares 200 bytes, the file holds 150', 'the 75 whole frames present']),
    # a recorder that stopped before writing the size (0), a WAV streamed through a pipe (0xFFFFFFFF)
    (lambda raw: raw[:40] + struct.pack('<I', 0) + raw[44:], 100, ['declares 0 bytes (a header never finished)']),
    (lambda raw: raw[:40] + struct.pack('<I', 0xFFFFFFFF) + raw[44:], 100, ['declares 4294967295 bytes']),
])
def test_wav_cut_off_is_read_to_its_last_whole_frame(tmp_path, cut, n, what):
    """A WAV file cut off (a recorder losing power, a copy interrupted) or whose data size was never
    written is read as far as its whole frames go, and ``damage`` says what was wrong: the samples
    are the first n of the file's 100, exactly."""
    _, raw = _good_file(tmp_path)
    path = tmp_path / 'cut.wav'
    path.write_bytes(cut(raw))
    wav = read_wav(path)
    np.testing.assert_array_equal(wav.samples, np.arange(n, dtype=float))
    assert wav.damage is not None and all(w in wav.damage for w in what), wav.damage
    with AudioStream(path) as stream:
        assert stream.info.n_frames == n and stream.info.damage == wav.damage
    assert read_wav(tmp_path / 'good.wav').damage is None


@pytest.mark.parametrize('keep', [0.5, 0.02])
def test_flac_cut_off_keeps_what_decodes_and_ogg_is_refused(tmp_path, keep):
    """A FLAC file cut half-way declares its whole length; its decoder fails where the data end. The
    blocks decoded before stand (a recording's start, exactly the original's samples) and the
    stream says where it ended; cut within its first block, it is refused by name (field
    ``audio``), not with libsndfile's exception. An Ogg file cut off loses the page that gives its
    length: refused by name."""
    import soundfile
    fs = 48000
    x = np.round(3000.0 * np.sin(2 * np.pi * 1000.0 * np.arange(3 * fs) / fs))
    files = {}
    for fmt, subtype in (('FLAC', 'PCM_16'), ('OGG', 'VORBIS')):
        whole = tmp_path / f'whole_{fmt}.dat'
        soundfile.write(whole, x / 32768.0, fs, format=fmt, subtype=subtype)
        data = whole.read_bytes()
        files[fmt] = tmp_path / f'cut_{fmt}.dat'
        files[fmt].write_bytes(data[:int(keep * len(data))])
    if keep > 0.1:
        with AudioStream(files['FLAC']) as stream:
            got = np.concatenate(list(stream.blocks(4800)))
            info = stream.info
        assert 0 < got.size < x.size and got.size % 4800 == 0 and info.n_frames == got.size
        np.testing.assert_array_equal(got, x[:got.size])
        assert 'FLAC data cannot be decoded after frame' in info.damage and 'truncated or damaged' in info.damage
        wav = read_wav(files['FLAC'])
        np.testing.assert_array_equal(wav.samples, x[:wav.samples.size])
        assert wav.damage is not None
    else:
        with pytest.raises(WavError) as err:
            read_wav(files['FLAC'])
        assert err.value.field == 'audio' and str(files['FLAC']) in str(err.value)
        assert 'that libsndfile cannot read' in str(err.value) or 'after frame 0 of' in str(err.value)
    with pytest.raises(WavError) as err:
        read_wav(files['OGG'])
    assert err.value.field == 'audio' and str(err.value).startswith('audio = ')
    assert ('no samples in the Ogg stream' if keep > 0.1 else 'that libsndfile cannot read') in str(err.value)
