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
    return d


# (tool, arguments with {d} for the fixture directory, words the message must contain)
CASES = [
    ('predict', ['metro_wheel', '--plot', '{d}/out.txt'], ['--plot', 'out.txt', '.png']),
    ('predict', ['{d}/binary.yaml'], ['scenario', 'binary.yaml', 'text']),
    ('predict', ['{d}/empty.yaml'], ['mapping']),
    ('detect', ['{d}/tone.wav', '--plot', '{d}/out.txt'], ['--plot', 'out.txt', '.png']),
    ('detect', ['{d}/binary.yaml'], ['RIFF']),
    ('analyze', ['{d}/empty_dir', '-o', '{d}/out'], ['empty_dir', 'no metadata.yaml']),
    ('analyze', ['{d}/text.mcap', '-o', '{d}/out'], ['text.mcap', 'not an MCAP file']),
    ('analyze', ['{d}/empty.mcap', '-o', '{d}/out'], ['empty.mcap', 'empty file']),
    ('analyze', ['{d}/text.yaml', '-o', '{d}/out'], ['text.yaml', 'not a bag']),
    ('analyze', ['{d}/empty.yaml', '-o', '{d}/out'], ['empty.yaml', 'not a bag']),
    ('analyze', ['{d}/binary.yaml', '-o', '{d}/out'], ['binary.yaml', 'not a bag']),
    ('analyze', ['{d}/tone.wav', '-o', '{d}/out', '--scenario', '{d}/binary.yaml'], ['--scenario', 'text']),
    ('analyze', ['{d}/missing', '-o', '{d}/out'], ['missing']),
    ('analyze', ['{d}/bad_dir', '-o', '{d}/out'], ['bad_dir', 'nothing could be read', 'not an MCAP file']),
    ('demo', ['--bag', '{d}/missing', '-o', '{d}/demo'], ['--bag', 'missing', 'no such file']),
    ('demo', ['--bag', '{d}/empty_dir', '-o', '{d}/demo'], ['--bag', 'no metadata.yaml']),
    ('demo', ['--bag', '{d}/text.mcap', '-o', '{d}/demo'], ['--bag', 'not an MCAP file']),
    ('replay', ['{d}/missing'], ['missing', 'no such file']),
    ('replay', ['{d}/empty_dir'], ['no metadata.yaml']),
    ('replay', ['{d}/text.mcap'], ['not an MCAP file']),
    ('replay', ['{d}/empty.mcap'], ['empty file']),
    ('replay', ['{d}/text.yaml'], ['not a bag']),
    ('record', ['-o', '{d}/rec', '--duration', '-1', '/x'], ['duration', '-1']),
    ('synth', ['{d}/binary.yaml', '-o', '{d}/synth'], ['site', 'text']),
    ('synth', ['{d}/text.yaml', '-o', '{d}/synth'], ['site']),
    ('synth', ['no_such_site', '-o', '{d}/synth'], ['no_such_site']),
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
