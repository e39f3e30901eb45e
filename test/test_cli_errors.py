"""Every command-line tool on bad input: one line on stderr, exit code 2, never a traceback.

Each tool runs as a user runs it (``python -m squeal_ros.cli.X``, a fresh interpreter). Then
``squeal-replay --loop`` is stopped by SIGTERM 25 times, each within a few seconds: its signal
handler only sets a flag and the waits are woken through ``signal.set_wakeup_fd``, where a
handler that set a ``threading.Event`` the main thread was waiting on could deadlock.
"""
from __future__ import annotations

import os
import random
import select
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from squeal_ros.bags import BagWriter
from squeal_ros.bags import messages as M
from squeal_ros.detection.wavio import write_wav

ROOT = Path(__file__).resolve().parents[1]
DOMAIN_BASE = int(os.environ.get('SQUEAL_TEST_DOMAIN_BASE', 170))


def _env(domain: int = DOMAIN_BASE) -> dict:
    return dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
                PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get('PYTHONPATH', ''))


@pytest.fixture(scope='module')
def bad(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp('bad')
    (d / 'empty_dir').mkdir()
    (d / 'bad_dir').mkdir()
    (d / 'bad_dir' / 'metadata.yaml').write_text('rosbag2_bagfile_information: [\n')
    (d / 'bad_dir' / 'bad_dir.mcap').write_text('junk\n')
    (d / 'text.mcap').write_text('hello, not a bag\n')
    (d / 'empty.mcap').write_bytes(b'')
    (d / 'text.yaml').write_text('just: [a, text\n')
    (d / 'empty.yaml').write_text('')
    # The first bytes of an ELF executable: what a user gets by giving the wrong file.
    (d / 'binary.yaml').write_bytes(b'\x7fELF\x02\x01\x01\x00' + bytes(range(256)) * 4)
    fs = 24000
    t = np.arange(fs) / fs
    write_wav(d / 'tone.wav', 0.1 * np.sin(2 * np.pi * 1000 * t), fs)
    # A FLAC recording cut off within its first second (its header declares the whole length): nothing
    # decodes (one cut later keeps what does, with a warning: test_wavio).
    import soundfile
    soundfile.write(d / 'whole.flac', 0.1 * np.sin(2 * np.pi * 1000 * np.arange(3 * fs) / fs), fs, subtype='PCM_16')
    data = (d / 'whole.flac').read_bytes()
    (d / 'cut.flac').write_bytes(data[:len(data) // 6])
    # A site whose scenario is a number (a YAML slip): it raised TypeError from pathlib.
    site = (ROOT / 'config' / 'synth' / 'onboard_run.yaml').read_text().replace('scenario: metro_wheel', 'scenario: 5')
    (d / 'site_number.yaml').write_text(site)
    return d


# (tool, arguments with {d} for the fixture directory, words the message must contain)
CASES = [
    ('predict', ['metro_wheel', '--plot', '{d}/out.txt'], ['--plot', 'out.txt', '.png']),
    ('predict', ['{d}/binary.yaml'], ['scenario', 'binary.yaml', 'text']),
    # Sizes that ran the machine out of memory (1e8 mobility lines; a grid of 1.9e6 x 5001 points).
    ('predict', ['metro_wheel', '--points', '100000000', '--mobilities', '{d}/m.csv'], ['--points', '100000']),
    ('predict', ['metro_wheel', '--sweep', 'radius=100:2000:0.001', 'speed=5:10:0.001', '-o', '{d}/sw'],
     ['--sweep', 'at most 100000 values']),
    ('predict', ['metro_wheel', '--sweep', 'radius=100:2000:1', 'speed=5:10:0.01', '-o', '{d}/sw'],
     ['1901 x 501 = 952401']),
    ('predict', ['metro_wheel', '--sweep', 'radius=100:inf:1', 'speed=5:10:1', '-o', '{d}/sw'], ['finite']),
    ('predict', ['{d}/empty.yaml'], ['mapping']),
    ('detect', ['{d}/tone.wav', '--plot', '{d}/out.txt'], ['--plot', 'out.txt', '.png']),
    ('detect', ['{d}/binary.yaml'], ['RIFF']),
    ('detect', ['{d}/cut.flac'], ['cut.flac', 'FLAC data cannot be decoded after frame 0', 'truncated or damaged']),
    ('analyze', ['{d}/cut.flac', '-o', '{d}/out'], ['cut.flac', 'truncated or damaged']),
    ('analyze', ['{d}/empty_dir', '-o', '{d}/out'], ['empty_dir', 'no metadata.yaml']),
    ('analyze', ['{d}/text.mcap', '-o', '{d}/out'], ['text.mcap', 'not an MCAP file']),
    ('analyze', ['{d}/empty.mcap', '-o', '{d}/out'], ['empty.mcap', 'empty file']),
    ('analyze', ['{d}/text.yaml', '-o', '{d}/out'], ['text.yaml', 'not a bag']),
    ('analyze', ['{d}/empty.yaml', '-o', '{d}/out'], ['empty.yaml', 'not a bag']),
    ('analyze', ['{d}/binary.yaml', '-o', '{d}/out'], ['binary.yaml', 'not a bag']),
    ('analyze', ['{d}/tone.wav', '-o', '{d}/out', '--scenario', '{d}/binary.yaml'], ['--scenario', 'text']),
    ('analyze', ['{d}/missing', '-o', '{d}/out'], ['missing']),
    # Outputs that cannot be written, refused before the analysis (a traceback after it before).
    ('analyze', ['{d}/tone.wav', '-o', '{d}/tone.wav'], ['-o/--output', 'tone.wav is a file']),
    ('analyze', ['{d}/tone.wav', '-o', '{d}/out', '--csv', '{d}/no_folder/s.csv'], ['--csv', 'no folder']),
    ('analyze', ['{d}/tone.wav', '-o', '{d}/out', '--csv', '{d}/empty_dir'], ['--csv', 'this is a folder']),
    ('analyze', ['{d}/tone.wav', '-o', '{d}/out', '--sample-rate', '1000'], ['--sample-rate', 'a bag as INPUT']),
    ('detect', ['{d}/tone.wav', '--csv', '{d}/no_folder/s.csv'], ['--csv', 'no folder']),
    ('predict', ['metro_wheel', '--mobilities', '{d}/no_folder/m.csv'], ['--mobilities', 'no folder']),
    ('analyze', ['{d}/bad_dir', '-o', '{d}/out'], ['bad_dir', 'nothing could be read', 'not an MCAP file']),
    ('demo', ['--bag', '{d}/missing', '-o', '{d}/demo'], ['--bag', 'missing', 'no such file']),
    # Both started the nodes before failing (the replay refused rate 0; domain 300 has no ports).
    ('demo', ['--rate', '0', '-o', '{d}/demo'], ['--rate', '(0, 100]']),
    ('demo', ['--domain-id', '300', '-o', '{d}/demo'], ['--domain-id', '300', '[0, 232]']),
    ('demo', ['--bag', '{d}/empty_dir', '-o', '{d}/demo'], ['--bag', 'no metadata.yaml']),
    ('demo', ['--bag', '{d}/text.mcap', '-o', '{d}/demo'], ['--bag', 'not an MCAP file']),
    ('replay', ['{d}/missing'], ['missing', 'no such file']),
    ('replay', ['{d}/empty_dir'], ['no metadata.yaml']),
    ('replay', ['{d}/text.mcap'], ['not an MCAP file']),
    ('replay', ['{d}/empty.mcap'], ['empty file']),
    ('replay', ['{d}/text.yaml'], ['not a bag']),
    ('record', ['-o', '{d}/rec', '--duration', '-1', '/x'], ['duration', '-1']),
    ('record', ['-o', '{d}/tone.wav/rec', '--duration', '1', '/x'], ['output', 'tone.wav is a file, not a folder']),
    ('synth', ['onboard_run', '-o', '{d}/tone.wav/bag'], ['-o/--output', 'tone.wav is a file, not a folder']),
    ('demo', ['-o', '{d}/tone.wav'], ['-o/--output', 'tone.wav is a file']),
    ('record', ['-o', '{d}/rec', '--duration', '1', '/mic/audio', '/2nd/x'], ['topics[1]', "'/2nd/x'", 'number']),
    ('synth', ['{d}/binary.yaml', '-o', '{d}/synth'], ['site', 'text']),
    ('synth', ['{d}/text.yaml', '-o', '{d}/synth'], ['site']),
    ('synth', ['no_such_site', '-o', '{d}/synth'], ['no_such_site']),
    ('synth', ['{d}/site_number.yaml', '-o', '{d}/synth'], ['site.scenario', '5', 'preset name']),
]


def test_every_tool_reports_bad_input_in_one_line(bad):
    # All at once: each is a fresh interpreter that spends most of its time importing.
    procs = []
    for tool, args, words in CASES:
        argv = [sys.executable, '-m', f'squeal_ros.cli.{tool}', *[a.format(d=bad) for a in args]]
        procs.append((tool, argv, words, subprocess.Popen(argv, cwd=str(ROOT), env=_env(), text=True,
                                                          stdout=subprocess.PIPE, stderr=subprocess.PIPE)))
    failures = []
    for tool, argv, words, proc in procs:
        out, err = proc.communicate(timeout=120)
        lines = [line for line in err.splitlines() if line.strip()]
        ok = (proc.returncode == 2 and len(lines) == 1 and 'Traceback' not in out + err
              and lines[0].startswith(f'squeal-{tool}: error: ') and all(w in lines[0] for w in words))
        if not ok:
            failures.append(f'{" ".join(argv[2:])}: rc={proc.returncode} stderr={err!r}')
    assert failures == []


def _loop_bag(path: Path) -> Path:
    with BagWriter(path) as w:
        for k in range(100):
            w.write_message('/cli_errors/level', 1_700_000_000_000_000_000 + k * 10_000_000, M.float64(float(k)))
    return path


def _read_line(proc: subprocess.Popen, timeout_s: float) -> str:
    stream = proc.stderr
    assert stream is not None
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        ready, _, _ = select.select([stream], [], [], 0.1)
        if ready:
            return stream.readline()
        if proc.poll() is not None:
            break
    return ''


def test_replay_loop_stops_on_every_sigterm(tmp_path):
    bag = _loop_bag(tmp_path / 'loop')
    rng = random.Random(25)
    stopped_s = []
    for _batch in range(5):
        procs = [subprocess.Popen([sys.executable, '-m', 'squeal_ros.cli.replay', str(bag), '--loop', '--delay', '0',
                                   '--rate', '4'], cwd=str(ROOT), env=_env(DOMAIN_BASE + 1 + k), text=True,
                                  stdout=subprocess.DEVNULL, stderr=subprocess.PIPE) for k in range(5)]
        try:
            for proc in procs:
                line = _read_line(proc, 60.0)
                assert 'playing' in line, line
            for proc in procs:
                # Anywhere in the playback: inside a wait, a publish or between two.
                time.sleep(rng.uniform(0.0, 0.15))
                t0 = time.monotonic()
                proc.send_signal(signal.SIGTERM)
                rest = proc.communicate(timeout=10)[1]
                stopped_s.append(time.monotonic() - t0)
                assert proc.returncode == 0, rest
                assert '(interrupted)' in rest and 'Traceback' not in rest, rest
        finally:
            for proc in procs:
                if proc.poll() is None:
                    proc.kill()
                    proc.wait()
    assert len(stopped_s) == 25
    print(f'SIGTERM to exit over 25 looping replays: median {sorted(stopped_s)[12]:.3f} s, max {max(stopped_s):.3f} s')
    assert max(stopped_s) < 5.0, stopped_s
