"""Start-up of every console script: importing its module loads no heavy library.

scipy's sub-packages (scipy.fft and scipy.special, which scipy.fft imports, 0.2-0.27 s) and matplotlib
are imported inside the functions that use them, so a command answers ``--help`` or a bad argument
in well under 0.5 s (the wall-time target is measured by bench/bench_startup.py, not asserted
here). Each module is imported in a fresh interpreter and its ``sys.modules`` inspected.

The run-time paths themselves (squeal-analyze, -detect, -predict, the meter, the nodes' cores)
import none of :data:`SLOW_SCIPY` (scipy.signal alone costs 0.4-0.7 s: it imports scipy.stats,
scipy.interpolate, scipy.optimize, scipy.linalg, scipy.sparse): checked by running them.
"""
from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: Top-level packages that may only be imported where used.
HEAVY = ('scipy', 'matplotlib')


def _entry_modules() -> list[str]:
    """Modules of the console scripts declared in setup.py (``'name = module:main'``)."""
    text = (ROOT / 'setup.py').read_text(encoding='utf-8')
    return sorted(set(re.findall(r"'[\w-]+ = ([\w.]+):main'", text)))


def test_entry_points_are_found():
    modules = _entry_modules()
    assert 'squeal_ros.cli.predict' in modules and 'squeal_ros.nodes.predictor_node' in modules
    assert len(modules) >= 10


@pytest.mark.parametrize('module', _entry_modules())
def test_command_imports_no_heavy_library(module):
    probe = (f'import sys, {module}\n'
             f'print("\\n".join(sorted(m for m in sys.modules if m.split(".")[0] in {HEAVY!r})))')
    out = subprocess.run([sys.executable, '-c', probe], cwd=ROOT, capture_output=True, text=True)
    assert out.returncode == 0, f'importing {module} failed: {out.stderr.strip()[-500:]}'
    loaded = out.stdout.split()
    assert loaded == [], f'importing {module} loads {", ".join(loaded[:8])}: import them where used'


#: scipy sub-packages that the run-time paths must not import (0.3 to 0.7 s each at start-up; the
#: recursions, windows, interpolation and root finding they were used for are done without them).
SLOW_SCIPY = ('scipy.signal', 'scipy.optimize', 'scipy.interpolate', 'scipy.stats', 'scipy.linalg')

_RUNTIME_PROBE = '''
import json, sys
import numpy as np
from pathlib import Path
tmp = Path(sys.argv[1])
from squeal_ros.cli import analyze, detect, predict
from squeal_ros.detection.audio import AudioConditioner, AudioConfig
from squeal_ros.detection.passby import PassByMeter
from squeal_ros.runtime.calibration import ModeCalibration
import squeal_ros.nodes.detector_node, squeal_ros.nodes.predictor_node
assert analyze.main([str(tmp / 'bag'), '-o', str(tmp / 'out'), '--calibration', str(tmp / 'site.yaml')]) == 0
assert predict.main(['metro_wheel', '--speed', '8.33', '--radius', '100', '--json']) == 0
assert detect.main([str(tmp / 'squeal.wav'), '--speed', '8.33', '--json']) == 0
x = np.random.default_rng(0).standard_normal(48000)
meter = PassByMeter(48000.0)
meter.push(x)
meter.levels()
AudioConditioner(AudioConfig(sample_rate_hz=48000.0, highpass_hz=2.0)).push(x)
ModeCalibration('(4,0)', 2000.0, 1950.0, 0.975, 0.004, 5, 6, True).uncertainty
print('LOADED ' + json.dumps(sorted(m for m in sys.modules if m.startswith('scipy.') and m.count('.') == 1)))
'''


def test_runtime_paths_import_no_slow_scipy_package(tmp_path):
    """squeal-analyze (with a site calibration), squeal-predict, squeal-detect, the pass-by meter, the
    DC high-pass and the nodes' modules, run in a fresh interpreter: none of SLOW_SCIPY is imported."""
    import numpy as np

    from squeal_ros.bags import messages
    from squeal_ros.bags.writer import BagWriter
    from squeal_ros.detection.wavio import write_wav

    fs = 48000.0
    t = np.arange(int(6 * fs)) / fs
    x = 2.0 * np.sin(2 * np.pi * 1171.6 * t) * ((t > 1.0) & (t < 5.0)) + 0.05 * np.random.default_rng(1).standard_normal(t.size)
    write_wav(tmp_path / 'squeal.wav', x / 20.0, fs)
    with BagWriter(tmp_path / 'bag', custom_data={'squeal_ros.sample_rate_hz': '48000'}) as bag:
        bag.add_topic('/mic/audio', 'std_msgs/msg/Float32MultiArray')
        bag.add_topic('/train/speed', 'std_msgs/msg/Float64')
        bag.add_topic('/track/curve_radius', 'std_msgs/msg/Float64')
        bag.write_message('/track/curve_radius', 0, messages.float64(100.0))
        for k in range(60):
            t_ns = int((k + 1) * 0.1e9)
            bag.write_message('/mic/audio', t_ns, messages.float32_multi_array(x[k * 4800:(k + 1) * 4800].astype(np.float32)))
            bag.write_message('/train/speed', t_ns, messages.float64(8.33))
    out = subprocess.run([sys.executable, '-c', _RUNTIME_PROBE, str(tmp_path)], cwd=ROOT, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr[-1500:]
    loaded = json.loads(out.stdout.split('LOADED ', 1)[1])
    assert 'scipy.fft' in loaded and 'scipy.special' in loaded   # the probe did reach the numerics
    assert not set(loaded) & set(SLOW_SCIPY), f'the run-time paths import {sorted(set(loaded) & set(SLOW_SCIPY))}'
