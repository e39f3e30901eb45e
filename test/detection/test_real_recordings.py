"""The detector on real pass-by recordings (../shared/recordings beside the repository), scored
against their labels (labels.json there; see its README for provenance and licence).

The recordings are not part of the repository (CC BY-SA, kept beside it): these tests skip when
the folder is absent. Targets: squeal found in >= 90 % of the labelled squeal time with its
dominant frequency within 1 %, one event per squeal episode (median >= 1 s on kreischen.wav),
squeal called flanging <= 5 %, flanging called squeal <= 2 %, no-squeal time called squeal <= 2 %,
flanging found in >= 70 % of the labelled flanging time.
"""
from pathlib import Path

import numpy as np
import pytest
from scipy.signal import welch

from squeal_ros.cli import detect as detect_cli
from squeal_ros.detection.scoring import load_labels, score_events
from squeal_ros.detection.wavio import read_wav

FOLDER = Path(__file__).resolve().parents[2].parent / 'shared' / 'recordings'
pytestmark = pytest.mark.skipif(not (FOLDER / 'labels.json').is_file(),
                                reason=f'real recordings absent: {FOLDER}/labels.json not found')

_CACHE: dict = {}


def result(name: str) -> dict:
    """squeal-detect's result for one recording (run once per test session)."""
    if name not in _CACHE:
        path = FOLDER / name
        if not path.is_file():
            pytest.skip(f'{path} absent')
        _CACHE[name] = detect_cli.analyse(detect_cli.build_parser().parse_args([str(path)]))
    return _CACHE[name]


def score(name: str):
    r = result(name)
    return score_events(r['events'], load_labels(FOLDER / 'labels.json')[name], r['duration_s'])


def test_kreischen_squeal_found_in_few_long_events_and_not_called_flanging():
    s = score('kreischen.wav')
    assert s.squeal_found >= 0.90, s
    assert s.median_squeal_s >= 1.0, s
    assert s.squeal_called_flanging <= 0.05, s


def test_kreischen_dominant_frequency_within_one_percent_of_an_independent_spectrum():
    # The event's dominant tone carries the most energy over the episode: it is the highest peak
    # of the episode's averaged spectrum (Welch, 16384-point Hann segments, 2.9 Hz bins, an
    # analysis independent of the detector's), within 1 % (the tone glides by about 3 %).
    r = result('kreischen.wav')
    wav = read_wav(FOLDER / 'kreischen.wav')
    fs = wav.sample_rate_hz
    events = [e for e in r['events'] if e['kind'] == 'squeal' and e['duration_s'] >= 1.0]
    assert events
    for e in events:
        x = wav.samples[int(e['start_s'] * fs):int(e['end_s'] * fs)].astype(float)
        f, p = welch(x, fs, nperseg=16384)
        band = (f >= 400.0) & (f <= 10000.0)
        peak = f[band][np.argmax(p[band])]
        assert abs(e['frequency_hz'] - peak) <= 0.01 * peak, (e, peak)


def test_zischen_flanging_is_never_squeal():
    s = score('zischen.wav')
    assert s.flanging_called_squeal <= 0.02, s
    assert s.false_squeal <= 0.02, s
    assert s.n_flanging_events >= 1


def test_zischen_flanging_found():
    assert score('zischen.wav').flanging_found >= 0.70


@pytest.mark.parametrize('name', ['SR157.wav', 'zug_m0104_mic6.wav'])
def test_pass_bys_without_squeal_have_no_false_squeal(name):
    s = score(name)
    assert s.false_squeal <= 0.02, s
    # no squeal event outside the time the labels leave unscored (zug's 7.8-8.7 s holds a 746 Hz tone
    # prominent for four frames: an event since 0.2 s is four frames at its 49.988 ms hop too)
    unscored = load_labels(FOLDER / 'labels.json')[name]['unscored']
    squeal = [e for e in result(name)['events'] if e['kind'] == 'squeal']
    assert all(any(a <= e['start_s'] and e['end_s'] <= b for a, b in unscored) for e in squeal), squeal


def test_real_recording_at_32768_hz_does_not_depend_on_the_block_size():
    path = FOLDER / 'zug_m0104_mic6.wav'
    if not path.is_file():
        pytest.skip(f'{path} absent')
    reference = result('zug_m0104_mic6.wav')['events']
    assert any(e['kind'] == 'flanging' for e in reference)
    old = detect_cli.BLOCK_S
    try:
        detect_cli.BLOCK_S = 0.1
        other = detect_cli.analyse(detect_cli.build_parser().parse_args([str(path)]))['events']
    finally:
        detect_cli.BLOCK_S = old
    assert other == reference


def resampled_score(name: str, rate: int, tmp_path: Path):
    """Score of the recording resampled to ``rate`` (polyphase, Kaiser window) and written as 24-bit PCM."""
    from fractions import Fraction

    from scipy.signal import resample_poly

    from squeal_ros.detection.wavio import write_wav
    path = FOLDER / name
    if not path.is_file():
        pytest.skip(f'{path} absent')
    wav = read_wav(path)
    ratio = Fraction(rate, int(wav.sample_rate_hz)).limit_denominator(1000)
    y = resample_poly(wav.samples.astype(float), ratio.numerator, ratio.denominator) / wav.full_scale
    out = tmp_path / f'{rate}_{name}'
    write_wav(out, y * (2 ** 23 - 1), rate, bits=24)
    r = detect_cli.analyse(detect_cli.build_parser().parse_args([str(out)]))
    assert r['sample_rate_hz'] == rate
    return score_events(r['events'], load_labels(FOLDER / 'labels.json')[name], r['duration_s'])


@pytest.mark.parametrize('rate', [8000, 16000, 22050, 44100, 96000])
@pytest.mark.parametrize('name', ['SR157.wav', 'zug_m0104_mic6.wav', 'zischen.wav'])
def test_no_false_squeal_at_other_sample_rates(name, rate, tmp_path):
    s = resampled_score(name, rate, tmp_path)
    assert s.false_squeal <= 0.02, s


@pytest.mark.parametrize('rate', [11025, 16000, 22050, 32768, 44100, 96000])
def test_kreischen_at_other_sample_rates_as_at_48_khz(rate, tmp_path):
    # The analysis frames last 0.171 s at every rate (FFT lengths with the factors 2, 3, 5, 7 only), so a
    # squeal with its frequency modulation is resolved alike whatever the recorder's rate. At 16 kHz the
    # tones above 7.2 kHz (critical band beyond Nyquist) are lost; in kreischen.wav they never stand
    # alone: 98.0 % of the labelled frames hold a detected tone below 7.2 kHz at 48 kHz (98.6 % any
    # tone), so the target applies to the whole labelled time.
    s = resampled_score('kreischen.wav', rate, tmp_path)
    assert s.squeal_found >= 0.90 and s.median_squeal_s >= 1.0 and s.squeal_called_flanging <= 0.05, s


def test_kreischen_at_8_khz_keeps_the_squeal_below_its_nyquist(tmp_path):
    # At 8 kHz a tone can be judged up to 3.68 kHz (its critical band ends at Nyquist): 89.1 % of the
    # labelled frames hold a detected tone below that at 48 kHz; in the rest the squeal lies at
    # 3.8-5.4 kHz, beyond an 8 kHz recording. The tones at 3.2-3.4 kHz are a carrier with sidebands
    # that only the band rule passes, with the 4 kHz band as its upper neighbour, half of it above
    # Nyquist (StreamingSpectrum.band_partial): 78.4 % found in 6 events without that band.
    s = resampled_score('kreischen.wav', 8000, tmp_path)
    assert s.squeal_found >= 0.86 and s.n_squeal_events <= 3 and s.median_squeal_s >= 1.0, s
    assert s.squeal_called_flanging <= 0.05, s


@pytest.mark.parametrize('offset_ms', [12.5, 25.0, 37.5])
def test_kreischen_does_not_depend_on_where_the_frames_fall(offset_ms, tmp_path):
    # The same recording started a fraction of a hop later: the frames fall elsewhere on the squeal.
    # Where the tone wanders within a frame only the band rule sees it, and the episode must hold
    # across such stretches wherever the frames fall (when the candidate search dropped them: 86-97 %
    # found, depending on the offset).
    from squeal_ros.detection.wavio import write_wav
    path = FOLDER / 'kreischen.wav'
    if not path.is_file():
        pytest.skip(f'{path} absent')
    wav = read_wav(path)
    skip = int(round(offset_ms * 1e-3 * wav.sample_rate_hz))
    out = tmp_path / f'offset_{skip}.wav'
    write_wav(out, wav.samples[skip:].astype(float) / wav.full_scale * (2 ** 23 - 1), wav.sample_rate_hz, bits=24)
    r = detect_cli.analyse(detect_cli.build_parser().parse_args([str(out)]))
    shift = skip / wav.sample_rate_hz    # back on the original file's clock, that of the labels
    events = [dict(e, start_s=e['start_s'] + shift, end_s=e['end_s'] + shift) for e in r['events']]
    s = score_events(events, load_labels(FOLDER / 'labels.json')['kreischen.wav'], r['duration_s'] + shift)
    assert s.squeal_found >= 0.90 and s.median_squeal_s >= 1.0 and s.squeal_called_flanging <= 0.05, s


@pytest.mark.parametrize('rate', [11025, 16000, 22050, 44100, 96000])
def test_zischen_flanging_found_at_other_sample_rates(rate, tmp_path):
    s = resampled_score('zischen.wav', rate, tmp_path)
    assert s.flanging_found >= 0.70 and s.flanging_called_squeal <= 0.02, s


def test_kreischen_is_no_struck_tone_and_matches_tones_at_its_own_frequencies(tmp_path):
    # Real squeal is a limit cycle, not a struck resonator: with predicted tones at the frequencies
    # of its own events (dominant and partner tones; no speed), every squeal event is matched and
    # none is refused as a struck tone, and the squeal still asks for friction modifier.
    import json
    path = FOLDER / 'kreischen.wav'
    events = [e for e in result('kreischen.wav')['events'] if e['kind'] == 'squeal']
    assert events
    freqs = sorted({f for e in events for f in (e['frequency_hz'], *e['partner_tones_hz'])})
    tones = tmp_path / 'tones.json'
    tones.write_text(json.dumps({'tones': [{'frequency_hz': f, 'mode': f'k{i}'} for i, f in enumerate(freqs)]}))
    r = detect_cli.analyse(detect_cli.build_parser().parse_args([str(path), '--predicted', str(tones)]))
    matched = [e for e in r['events'] if e['kind'] == 'squeal']
    assert len(matched) == len(events)
    assert all(e['matched_label'] is not None and 'struck' not in (e['source_note'] or '') for e in matched)
    assert r['requests']
    s = score_events(r['events'], load_labels(FOLDER / 'labels.json')['kreischen.wav'], r['duration_s'])
    assert s.squeal_found >= 0.90, s


def _through(name: str, gain_db, tmp_path: Path):
    """Score of the recording heard through a response of magnitude ``gain_db(f)``, dB (zero phase)."""
    from squeal_ros.detection.wavio import write_wav
    path = FOLDER / name
    if not path.is_file():
        pytest.skip(f'{path} absent')
    wav = read_wav(path)
    x = wav.samples.astype(float) / wav.full_scale
    f = np.fft.rfftfreq(x.size, 1.0 / wav.sample_rate_hz)
    y = np.fft.irfft(np.fft.rfft(x) * 10.0 ** (gain_db(f) / 20.0), x.size)
    out = tmp_path / f'through_{name}'
    write_wav(out, y, wav.sample_rate_hz, bits=32, format='float')
    r = detect_cli.analyse(detect_cli.build_parser().parse_args([str(out)]))
    return score_events(r['events'], load_labels(FOLDER / 'labels.json')[name], r['duration_s'])


@pytest.mark.parametrize('tilt_db_per_octave', [-3.0, 3.0])
def test_zischen_flanging_found_through_a_tilted_microphone_response(tilt_db_per_octave, tmp_path):
    # A microphone (or its windscreen, or the recorder) whose response tilts by 3 dB per octave moves
    # the high/low ratio by about 8 dB: the absolute bounds of a flat microphone found none of
    # zischen's flanging behind -3 dB per octave; the rise over the site's rolling noise is the same.
    s = _through('zischen.wav', lambda f: tilt_db_per_octave * np.log2(np.maximum(f, 20.0) / 1000.0), tmp_path)
    assert s.flanging_found >= 0.70 and s.flanging_called_squeal <= 0.02, s
    k = _through('kreischen.wav', lambda f: tilt_db_per_octave * np.log2(np.maximum(f, 20.0) / 1000.0), tmp_path)
    assert k.squeal_found >= 0.90 and k.squeal_called_flanging <= 0.05, k
