"""Figures of the README (doc/*.png), computed with the package's own model.

Run: .venv/bin/python bench/figures.py
- doc/two_mode_map.png: review Table 2 two-mode wheel, constant friction: unstable contact
  angles against the friction coefficient, and over lateral position x contact angle (review Fig. 6).
- doc/lateral_offset.png: required wheel loss factor against the lateral contact offset with a
  weakly falling friction (De Beer 2003 Fig. 12 trend).
- doc/metro_mobilities.png: metro scenario mobilities and Nyquist contour (squeal-predict --mobilities --plot).
- doc/metro_prediction.png: Nyquist contour, power balance and spectrum (squeal-predict --plot).
"""
from __future__ import annotations

import math
import sys
from dataclasses import replace
from pathlib import Path

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from squeal_ros.cli import predict as predict_cli  # noqa: E402
from squeal_ros.model.friction import ConstantFriction, ShenHedrickElkins  # noqa: E402
from squeal_ros.model.mobility import ContactSystem  # noqa: E402
from squeal_ros.model.rail import Rail, load_rail  # noqa: E402
from squeal_ros.model.stability import OperatingPoint, find_crossings, stability_map  # noqa: E402
from squeal_ros.model.wheel import ModalWheel, WheelMode, load_wheel  # noqa: E402

DOC = Path(__file__).resolve().parents[1] / 'doc'
RIGID = Rail(None, None, beam='rigid')


def two_mode_figure() -> None:
    wheel = load_wheel('review_two_mode')
    op = OperatingPoint(2.78, 0.01, 10e3)
    angles = np.radians(np.arange(-90.0, 90.5, 1.0))
    mus = np.linspace(0.05, 1.0, 40)

    def build(mu, angle_rad):
        return ContactSystem(wheel, RIGID, angle_rad, 0.0, 1e9, math.inf), ConstantFriction(mu), op

    m1 = stability_map(build, {'mu': mus, 'angle_rad': angles}, 200.0, 20000.0, growth_rates=False)
    offsets = np.linspace(-0.04, 0.04, 41)

    def build2(offset_m, angle_rad):
        return (ContactSystem(wheel, RIGID, angle_rad, offset_m, 1e9, math.inf), ConstantFriction(0.6),
                replace(op, lateral_offset_m=offset_m))

    m2 = stability_map(build2, {'offset_m': offsets, 'angle_rad': angles[::2]}, 200.0, 20000.0,
                       growth_rates=False)
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5))
    ax = axes[0]
    ax.pcolormesh(np.degrees(angles), mus, m1.unstable, cmap='Reds', shading='auto')
    ax.set_xlabel('contact angle [deg]')
    ax.set_ylabel('friction coefficient mu')
    ax.set_title('review Table 2 wheel, constant friction: unstable (red)')
    ax = axes[1]
    ax.pcolormesh(np.degrees(angles[::2]), offsets * 1e3, m2.unstable, cmap='Reds', shading='auto')
    ax.set_xlabel('contact angle [deg]')
    ax.set_ylabel('lateral contact offset x [mm]')
    ax.set_title('mu = 0.6 (rotation phi_rot = axial / 0.2 m assumed)')
    fig.tight_layout()
    fig.savefig(DOC / 'two_mode_map.png', dpi=110)
    plt.close(fig)


def lateral_offset_figure() -> None:
    law = ShenHedrickElkins(0.3, 8e6, 40e3, weakening='exponential', lambda_ratio=0.95, kappa_s_per_m=0.2)
    op = OperatingPoint(5.0, 0.01, 40e3)
    rail = load_rail({'preset': 'uic60_medium'})

    def system(x, zeta):
        m = 50.0
        wheel = ModalWheel('single', (WheelMode('axial', 4, 0, 2000.0, zeta, 0.0, 1 / math.sqrt(m),
                                                5.0 / math.sqrt(m)),), 0.9)
        return ContactSystem(wheel, rail, 0.0, x, 1.1e9, 0.9e9)

    def required(x):
        def unstable(z):
            return not find_crossings(system(x, z), law, replace(op, lateral_offset_m=x),
                                      growth_rates=False).is_stable
        lo, hi = 1e-5, 0.3
        if not unstable(lo):
            return 0.0
        for _ in range(30):
            mid = math.sqrt(lo * hi)
            lo, hi = (mid, hi) if unstable(mid) else (lo, mid)
        return hi

    xs = np.linspace(-0.025, 0.025, 51)
    eta = np.array([2 * required(float(x)) for x in xs])  # loss factor = 2 zeta
    fig, ax = plt.subplots(figsize=(6.5, 4.2))
    ax.plot(xs * 1e3, eta, 'o-', ms=3)
    ax.set_xlabel('lateral contact offset x [mm] (x phi_rot phi_t > 0 to the right)')
    ax.set_ylabel('wheel loss factor needed to stop squeal')
    ax.set_title('single (4,0) mode, phi_n = x phi_rot, weakly falling friction')
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(DOC / 'lateral_offset.png', dpi=110)
    plt.close(fig)


def metro_figure() -> None:
    predict_cli.main(['metro_wheel', '--mobilities', str(DOC / 'metro_mobilities.csv'),
                      '--plot', str(DOC / 'metro_mobilities.png'), '--points', '3000'])
    (DOC / 'metro_mobilities.csv').unlink()
    predict_cli.main(['metro_wheel', '--plot', str(DOC / 'metro_prediction.png')])


def main() -> int:
    DOC.mkdir(exist_ok=True)
    two_mode_figure()
    lateral_offset_figure()
    metro_figure()
    print('figures written to', DOC)
    return 0


if __name__ == '__main__':
    sys.exit(main())
