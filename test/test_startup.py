"""Start-up of every console script: importing its module loads no heavy library.

scipy's sub-packages (scipy.signal parses its docstrings at import, about 1 s; scipy.interpolate,
scipy.stats, scipy.special about 0.3 to 0.5 s each) and matplotlib are imported inside the
functions that use them, so a command answers ``--help`` or a bad argument in well under 0.5 s
(the wall-time target is measured by bench/bench_startup.py, not asserted here). Each module is
imported in a fresh interpreter and its ``sys.modules`` inspected.
"""
from __future__ import annotations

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
