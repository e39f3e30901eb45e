"""Tests of the squeal-predict command (squeal_ros.cli.predict)."""
import csv
import json
import math

import numpy as np
import pytest

from squeal_ros.cli import predict as predict_cli
from squeal_ros.model.scenario import load_scenario


def run(capsys, *args):
    code = predict_cli.main(list(args))
    out, err = capsys.readouterr()
    return code, out, err


def test_json_lists_unstable_tones(capsys):
    code, out, _ = run(capsys, 'metro_wheel', '--json')
    assert code == 0
    result = json.loads(out)
    op = result['operating_point']
    assert op['speed_m_s'] == pytest.approx(8.333) and op['creepage'] == pytest.approx(0.011)
    tones = result['tones']
    fundamentals = [t for t in tones if t['harmonic_of'] is None]
    assert len(fundamentals) >= 3
    for t in tones:
        assert set(t) >= {'frequency_hz', 'mode', 'loop_gain', 'growth_rate_per_s', 'slip_velocity_m_s',
                          'contact_force_n', 'lw_db', 'spl_db', 'spl_dba', 'harmonic_of'}
    for t in fundamentals:
        assert t['loop_gain'] > 1.0
    freqs = [t['frequency_hz'] for t in tones]
    assert freqs == sorted(freqs)
    modes = {t['mode']: t['frequency_hz'] for t in fundamentals}
    # 0-nodal-circle axial modes of the metro wheel are among the tones, near their natural frequencies
    assert abs(modes['(4,0)'] - 2008.0) < 20.0


def test_table_output(capsys):
    code, out, _ = run(capsys, 'metro_wheel')
    assert code == 0
    assert 'Re H' in out and '(4,0)' in out and 'total at the receiver' in out


def test_mobilities_csv_and_plot(capsys, tmp_path):
    csv_path, png = tmp_path / 'mob.csv', tmp_path / 'mob.png'
    code, _, _ = run(capsys, 'metro_wheel', '--mobilities', str(csv_path), '--plot', str(png), '--points', '500')
    assert code == 0
    assert png.stat().st_size > 10000
    rows = list(csv.DictReader(open(csv_path, encoding='utf-8')))
    assert len(rows) >= 500
    f = np.array([float(r['frequency_hz']) for r in rows])
    assert np.all(np.diff(f) > 0)
    # total = wheel + rail + contact, and passivity of the point mobilities
    for r in rows[::37]:
        for comp in ('nn', 'tt', 'nt'):
            for part in ('re', 'im'):
                parts = sum(float(r[f'{p}_{comp}_{part}_m_per_ns']) for p in ('wheel', 'rail', 'contact'))
                assert float(r[f'total_{comp}_{part}_m_per_ns']) == pytest.approx(parts, rel=1e-6, abs=1e-18)
        assert float(r['wheel_tt_re_m_per_ns']) >= 0 and float(r['rail_nn_re_m_per_ns']) >= 0
    # the contact spring is i omega / k_H
    sc = load_scenario('metro_wheel')
    kn, _ = sc.contact.stiffnesses(sc.operating_point.normal_load_n)
    r = rows[100]
    assert float(r['contact_nn_im_m_per_ns']) == pytest.approx(2 * math.pi * float(r['frequency_hz']) / kn, rel=1e-6)


def test_bad_scenario_field_exit_code_2(capsys, tmp_path):
    bad = tmp_path / 'bad.yaml'
    text = open(load_scenario('metro_wheel').path, encoding='utf-8').read().replace('speed_m_s: 8.333', 'speed_m_s: -1')
    bad.write_text(text)
    code, _, err = run(capsys, str(bad))
    assert code == 2
    assert 'operating_point.speed_m_s' in err and '-1' in err


def test_unknown_preset_exit_code_2(capsys):
    code, _, err = run(capsys, 'no_such_scenario')
    assert code == 2 and 'metro_wheel' in err


def test_speed_and_radius_use_curving(capsys):
    code, out, _ = run(capsys, 'metro_wheel', '--speed', '8.33', '--radius', '100', '--json')
    assert code == 0
    result = json.loads(out)
    op = result['operating_point']
    # metro bogie 2.3 m wheelbase, curving factor 1: alpha = 1.15 / R
    assert op['creepage'] == pytest.approx(1.15 / 100.0, rel=1e-6)
    assert op['curve_radius_m'] == pytest.approx(100.0, rel=0.01)
    assert result['tones']
    code, out, _ = run(capsys, 'metro_wheel', '--speed', '8.33', '--radius', 'inf', '--json')
    assert code == 0
    result = json.loads(out)
    assert result['tones'] == [] and 'tangent' in result['note']


def test_bad_speed_and_radius_exit_code_2(capsys):
    for args, field in ((('--speed', 'nan', '--radius', '100'), 'speed_m_s'),
                        (('--speed', '-3', '--radius', '100'), 'speed_m_s'),
                        (('--speed', '5', '--radius', '0'), 'radius_m'),
                        (('--speed', '5',), '--speed/--radius')):
        code, _, err = run(capsys, 'metro_wheel', *args)
        assert code == 2 and field in err


def test_prediction_plot(capsys, tmp_path):
    png = tmp_path / 'p.png'
    code, out, _ = run(capsys, 'metro_wheel', '--plot', str(png))
    assert code == 0 and png.stat().st_size > 20000
    assert 'dB re 20 uPa' in out and 'dB(A)' in out


def test_sweep_csv_and_heat_map(capsys, tmp_path):
    prefix = tmp_path / 'sweep'
    code, out, _ = run(capsys, 'metro_wheel', '--sweep', 'radius=80:400:160', 'speed=4:12:4', '-o', str(prefix))
    assert code == 0
    rows = list(csv.DictReader(open(prefix.with_suffix('.csv'), encoding='utf-8')))
    assert len(rows) == 3 * 3
    level = {(float(r['radius_m']), float(r['speed_m_s'])): float(r['spl_dba_total']) for r in rows}
    assert level[(80.0, 8.0)] > 80.0          # sharp curve squeals
    assert level[(400.0, 8.0)] == 0.0         # 2.9 mrad: adhesion region, stable (0 where stable)
    assert prefix.with_suffix('.png').stat().st_size > 10000
    code, _, err = run(capsys, 'metro_wheel', '--sweep', 'speed=1:2:1', 'radius=1:2:1')
    assert code == 2 and '--sweep' in err


def test_what_if_friction_modifier_removes_or_lowers_every_tone(capsys):
    code, out, _ = run(capsys, 'metro_wheel', '--what-if', '--json')
    assert code == 0
    result = json.loads(out)
    variants = {v['name']: v for v in result['variants']}
    assert set(variants) == {'friction_modifier', 'wheel_damping', 'embedded_track', 'contact_offset'}
    fm = variants['friction_modifier']['changes_db']
    assert fm and all(c is None or c <= -10.0 for c in fm.values())  # None: removed (control-measures: 10-25 dB)
    code, out, _ = run(capsys, 'metro_wheel', '--what-if')
    assert code == 0 and 'friction_modifier' in out and 'removed' in out


def test_pictures_leave_the_callers_matplotlib_alone(tmp_path):
    """The pictures of squeal-predict and squeal-detect are drawn without pyplot: a program that
    imports the tools (a notebook with its own backend) keeps its backend, and no pyplot figure
    manager is created (matplotlib.use('Agg') switched the backend of the whole process before)."""
    import subprocess
    import sys
    code = f'''
import sys, matplotlib
matplotlib.use('pdf')
from squeal_ros.cli import predict, detect
assert predict.main(['metro_wheel', '--plot', r'{tmp_path / "p.png"}']) == 0
assert predict.main(['metro_wheel', '--mobilities', r'{tmp_path / "m.csv"}', '--plot', r'{tmp_path / "m.png"}']) == 0
import numpy as np
from squeal_ros.detection.wavio import write_wav
write_wav(r'{tmp_path / "t.wav"}', 3000 * np.sin(2 * np.pi * 1000 * np.arange(48000) / 48000), 48000)
assert detect.main([r'{tmp_path / "t.wav"}', '--plot', r'{tmp_path / "d.png"}']) == 0
print(matplotlib.get_backend(), 'matplotlib.pyplot' in sys.modules)
'''
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split()[-2:] == ['pdf', 'False']
    for name in ('p.png', 'm.png', 'd.png'):
        assert (tmp_path / name).read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
