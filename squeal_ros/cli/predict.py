"""``squeal-predict``: squeal tones and levels of a scenario, its mobilities, sweeps and what-ifs.

Usage::

    squeal-predict SCENARIO.yaml [--speed M_PER_S] [--radius M] [--friction-modifier] [--json] [--plot FILE.png]
    squeal-predict SCENARIO.yaml --mobilities FILE.csv [--plot FILE.png]
    squeal-predict SCENARIO.yaml --sweep radius=50:1000:25 speed=2:25:1 [-o PREFIX]
    squeal-predict SCENARIO.yaml --what-if [--json]
    squeal-predict SCENARIO.yaml --calibration SITE.yaml ...   (any of the above, with a site calibration)

SCENARIO is a YAML file or the name of a preset in ``config/scenarios``.
Exit codes: 0 success, 2 bad arguments or a bad scenario (the message names
the field, the value and the allowed range).
"""
from __future__ import annotations

import argparse
import csv
import json
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from squeal_ros.cli.errors import check_output_file, check_plot_path, check_text_file
from squeal_ros.model.limit_cycle import power_balance
from squeal_ros.model.prediction import Prediction, SquealPredictor, friction_modifier_law, predict, what_if
from squeal_ros.model.scenario import Scenario, load_scenario
from squeal_ros.model.stability import linearise, loop_gain_from_mobility
from squeal_ros.runtime.calibration import apply_calibration, load_calibration
from squeal_ros.validation import ParameterError

MOBILITY_COLUMNS = ('wheel', 'rail', 'contact', 'total')
COMPONENTS = (('nn', 0, 0), ('tt', 1, 1), ('nt', 0, 1))


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog='squeal-predict', description=__doc__.split('\n\n')[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('scenario', help='scenario YAML file or preset name (config/scenarios)')
    p.add_argument('--speed', type=float, metavar='M_PER_S',
                   help='train speed, m/s: with --radius, the operating point comes from the curving model')
    p.add_argument('--radius', type=float, metavar='M', help='curve radius, m (inf for tangent track)')
    p.add_argument('--receiver', help='receiver preset (wayside, onboard) instead of the scenario\'s')
    p.add_argument('--friction-modifier', action='store_true',
                   help="use the scenario's friction-modifier law (modifier on the rail)")
    p.add_argument('--calibration', metavar='FILE.yaml', type=Path,
                   help='site calibration (squeal_ros.runtime.calibration): moves the calibrated modes to their '
                        'measured frequencies and narrows their uncertainty to the measured spread')
    p.add_argument('--json', action='store_true', help='print the result as JSON')
    p.add_argument('--plot', metavar='FILE.png', type=Path,
                   help='Nyquist contour, power balance of each tone and the spectrum at the receiver '
                        '(with --mobilities: the mobilities; with --sweep: the heat map)')
    p.add_argument('--mobilities', metavar='FILE.csv', type=Path,
                   help='write frequency and the complex wheel, rail, contact and total mobilities (nn, tt, nt)')
    p.add_argument('--f-min', type=float, default=None, metavar='HZ', help='lowest frequency of the mobility table')
    p.add_argument('--f-max', type=float, default=None, metavar='HZ', help='highest frequency of the mobility table')
    p.add_argument('--points', type=int, default=4000, help='frequencies of the mobility table (log-spaced)')
    p.add_argument('--sweep', nargs=2, metavar=('radius=A:B:STEP', 'speed=A:B:STEP'),
                   help='predicted A-weighted level over radius (m) and speed (m/s): CSV and heat map')
    p.add_argument('-o', '--output', type=Path, default=Path('squeal_sweep'),
                   help='output prefix of --sweep (PREFIX.csv, PREFIX.png unless --plot)')
    p.add_argument('--what-if', action='store_true',
                   help='change of each tone with a friction modifier, wheel damping, embedded track, contact offset')
    return p


def _fmt(x: float, spec: str) -> str:
    return 'n/a' if x is None or not math.isfinite(x) else format(x, spec)


def format_table(pred: Prediction) -> str:
    op = pred.operating_point
    lines = [f'scenario {pred.scenario}' + (' (friction modifier on)' if pred.friction_modifier_on else '')]
    if pred.curving is not None:
        cp = pred.curving
        lines.append(f'curve radius {cp.radius_m:.0f} m, speed {cp.speed_m_s:.2f} m/s: angle of attack '
                     f'{cp.angle_of_attack_rad * 1e3:.2f} mrad, inner wheel load {cp.normal_load_n / 1e3:.1f} kN')
    if op is None or pred.stability is None or pred.receiver is None:
        lines.append(pred.note or 'no operating point')
        return '\n'.join(lines)
    lines.append(f'V = {op.speed_m_s:.2f} m/s, creepage = {op.creepage * 1e3:.2f} mrad, '
                 f'N = {op.normal_load_n / 1e3:.1f} kN, lateral offset = {op.lateral_offset_m * 1e3:.1f} mm; '
                 f'mu = {pred.stability.friction.mu:.3f}, d mu/ds = {pred.stability.friction.mu_s:.3f}')
    if not pred.tones:
        lines.append('no unstable tone: the contact is linearly stable (no squeal predicted)')
        return '\n'.join(lines)
    rec = pred.receiver
    lines.append(f'levels: L_W dB re 1 pW; L_p dB re 20 uPa at the {rec.name} receiver ({rec.distance_m:g} m)')
    lines.append(f'{"f [Hz]":>9} {"mode":>9} {"Re H":>7} {"growth":>8} {"A [m/s]":>8} {"F_t [N]":>8} '
                 f'{"L_W":>6} {"L_p":>6} {"L_pA":>6} {"rank":>4} {"p":>5} {"u":>5}  harmonic of')
    for t in pred.tones:
        mode = t.mode if t.order == 1 else f'{t.mode}x{t.order}'
        lines.append(f'{t.frequency_hz:9.1f} {mode:>9} {_fmt(t.loop_gain, "7.2f"):>7} '
                     f'{_fmt(t.growth_rate_per_s, "8.1f"):>8} {_fmt(t.slip_velocity_m_s, "8.4f"):>8} '
                     f'{_fmt(t.contact_force_n, "8.1f"):>8} {_fmt(t.lw_db, "6.1f"):>6} {_fmt(t.spl_db, "6.1f"):>6} '
                     f'{_fmt(t.spl_dba, "6.1f"):>6} '
                     + (f'{t.rank:>3}{"*" if t.dominant else " "} {_fmt(t.likelihood, "5.3f"):>5} '
                        f'{t.relative_uncertainty:5.1%}  ' if t.harmonic_of is None else f'{"":>17}  ')
                     + ('' if t.harmonic_of is None else f'{t.harmonic_of:.1f} Hz')
                     + ('' if t.limit_cycle in ('stable cycle', 'harmonic of a stable cycle') else f' [{t.limit_cycle}]'))
    lines.append(f'total at the receiver: {pred.total_spl_dba():.1f} dB(A) re 20 uPa; rank and p: likelihood of '
                 f'being the tone heard (* dominant); u: relative frequency uncertainty')
    return '\n'.join(lines)


def mobility_table(scenario: Scenario, f_min: float, f_max: float, points: int):
    """Frequencies (Hz), the mobilities of each part (n, t) and H at the scenario's point."""
    f = np.geomspace(f_min, f_max, points)
    # Add the wheel resonances so that the lightly damped peaks appear in the table.
    f = np.unique(np.concatenate([f, [m.frequency_hz for m in scenario.wheel.modes
                                      if f_min <= m.frequency_hz <= f_max]]))
    system = scenario.system()
    mob = system.mobilities(2 * math.pi * f)
    parts = {'wheel': mob.wheel, 'rail': mob.rail, 'contact': mob.contact, 'total': mob.total}
    h = loop_gain_from_mobility(mob.total, linearise(scenario.friction, scenario.operating_point),
                                scenario.operating_point)
    return f, parts, h


def write_mobilities(path: Path, f, parts, h) -> None:
    header = ['frequency_hz']
    for part in MOBILITY_COLUMNS:
        for comp, _, _ in COMPONENTS:
            header += [f'{part}_{comp}_re_m_per_ns', f'{part}_{comp}_im_m_per_ns']
    header += ['loop_gain_re', 'loop_gain_im']
    with open(path, 'w', newline='', encoding='utf-8') as fh:
        w = csv.writer(fh)
        w.writerow(header)
        for i, fi in enumerate(f):
            row = [f'{fi:.6f}']
            for part in MOBILITY_COLUMNS:
                for _, a, b in COMPONENTS:
                    y = parts[part][i, a, b]
                    row += [f'{y.real:.9e}', f'{y.imag:.9e}']
            row += [f'{h[i].real:.9e}', f'{h[i].imag:.9e}']
            w.writerow(row)


def _figure(size_in: tuple[float, float]) -> Any:
    """:func:`squeal_ros.cli.report.new_figure` (imported where a picture is drawn: not at start-up)."""
    from squeal_ros.cli.report import new_figure
    return new_figure(size_in)


def plot_mobilities(path: Path, scenario: Scenario, f, parts, h, pred: Prediction | None = None) -> None:
    fig = _figure((16, 5))
    axes = fig.subplots(1, 3)
    for ax, (comp, a, b) in zip(axes[:2], COMPONENTS[:2]):
        for part, style in (('wheel', '-'), ('rail', '--'), ('contact', ':'), ('total', '-')):
            y = np.abs(parts[part][:, a, b])
            if np.any(y > 0):
                ax.loglog(f, y, style, label=part, lw=0.8 if part != 'total' else 1.4)
        ax.set_xlabel('frequency [Hz]')
        ax.set_ylabel(f'|Y_{comp}| [m/(N s)]')
        ax.set_title(f'{"normal" if comp == "nn" else "tangential"} point mobility at the contact')
        ax.grid(True, which='both', alpha=0.3)
        ax.legend()
    ax = axes[2]
    if pred is not None and pred.stability is not None and pred.stability.contour is not None:
        h = pred.stability.contour  # the resonance-resolving grid of the analysis
    ax.plot(h.real, h.imag, lw=0.7)
    ax.axvline(1.0, color='k', lw=0.5, ls='--')
    ax.axhline(0.0, color='k', lw=0.5)
    n_labels = 5
    if pred is not None:
        # One cross per unstable mode (a harmonic has its fundamental's crossing); labels for the
        # most likely few only, staggered in height: a dozen crossings lie within a decade of Re H.
        fundamentals = [t for t in pred.tones if t.harmonic_of is None]
        for t in fundamentals:
            ax.plot(t.loop_gain, 0.0, 'rx')
        labelled = sorted(sorted(fundamentals, key=lambda t: t.rank)[:n_labels], key=lambda t: t.loop_gain)
        for i, t in enumerate(labelled):
            ax.annotate(f'{t.frequency_hz:.0f} Hz', (t.loop_gain, 0.0), xytext=(-30, 14 + 12 * i),
                        textcoords='offset points', fontsize=7, ha='right', va='center',
                        arrowprops={'arrowstyle': '-', 'lw': 0.6, 'color': '0.35'})
    ax.set_xlabel('Re H')
    ax.set_ylabel('Im H')
    ax.set_title(f'Nyquist contour H(omega); crosses: unstable (Re H > 1),\nthe {n_labels} most likely labelled',
                 fontsize=10)
    ax.set_xscale('symlog', linthresh=1.0)
    ax.set_yscale('symlog', linthresh=1.0)
    ax.grid(True, alpha=0.3)
    fig.suptitle(f'{scenario.name}: {scenario.wheel.name} on {scenario.rail.name}')
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def plot_prediction(path: Path, scenario: Scenario, pred: Prediction) -> None:
    """Chiello 2022's three figures: Nyquist contour, power balance per tone, spectrum at the receiver."""
    fig = _figure((17, 5))
    axes = fig.subplots(1, 3)
    ax = axes[0]
    if pred.stability is not None and pred.stability.contour is not None:
        h = pred.stability.contour
        ax.plot(h.real, h.imag, lw=0.7)
        for c in pred.stability.crossings:
            ax.plot(c.loop_gain, 0.0, 'rx' if c.unstable else 'k.', ms=6 if c.unstable else 3)
    ax.axvline(1.0, color='k', lw=0.5, ls='--')
    ax.axhline(0.0, color='k', lw=0.5)
    ax.set_xscale('symlog', linthresh=1.0)
    ax.set_yscale('symlog', linthresh=1.0)
    ax.set_xlabel('Re H')
    ax.set_ylabel('Im H')
    ax.set_title('Nyquist contour; x: unstable crossings (Re H > 1)')
    ax.grid(True, alpha=0.3)
    ax = axes[1]
    if pred.operating_point is not None and pred.cycles:
        op = pred.operating_point
        system = scenario.system(op)
        law = scenario.friction
        if pred.friction_modifier_on:
            law = friction_modifier_law(scenario, op.normal_load_n)
        amps = np.geomspace(1e-4, 0.5, 200)
        for cyc in pred.cycles:
            w_inj, w_dis = power_balance(system, law, op, cyc.omega, amps)
            line, = ax.loglog(amps, w_inj / amps**2, lw=1, label=f'{cyc.frequency_hz:.0f} Hz {cyc.mode}')
            ax.loglog(amps, w_dis / amps**2, ls='--', lw=0.8, color=line.get_color())
            if cyc.exists:
                ax.plot(cyc.slip_velocity_m_s, cyc.power_w / cyc.slip_velocity_m_s**2, 'o', color=line.get_color())
        ax.legend(fontsize=6, ncol=2)
    ax.set_xlabel('slip velocity amplitude A [m/s]')
    ax.set_ylabel('power / A^2 [W s^2/m^2]: injected (solid), dissipated (dashed)')
    ax.set_title('power balance of each unstable tone; o: limit cycle')
    ax.grid(True, which='both', alpha=0.3)
    ax = axes[2]
    fund = [t for t in pred.tones if t.order == 1 and math.isfinite(t.spl_db)]
    harm = [t for t in pred.tones if t.order > 1 and math.isfinite(t.spl_db)]
    if fund:
        ax.stem([t.frequency_hz for t in fund], [t.spl_dba for t in fund], linefmt='C3-', markerfmt='C3o',
                basefmt=' ', label='fundamentals, dB(A)')
    if harm:
        ax.stem([t.frequency_hz for t in harm], [t.spl_dba for t in harm], linefmt='C0-', markerfmt='C0.',
                basefmt=' ', label='harmonics, dB(A)')
    ax.set_xscale('log')
    ax.set_xlabel('frequency [Hz]')
    rec = pred.receiver
    ax.set_ylabel('L_pA [dB(A) re 20 uPa]')
    ax.set_title(f'predicted spectrum at the receiver ({rec.name}, {rec.distance_m:g} m)' if rec else 'spectrum')
    ax.grid(True, which='both', alpha=0.3)
    if fund or harm:
        ax.legend(fontsize=8)
        ax.set_ylim(bottom=max(0.0, min(t.spl_dba for t in fund + harm) - 10))
    fig.suptitle(f'{scenario.name}: {scenario.wheel.name} on {scenario.rail.name}'
                 + (' (friction modifier)' if pred.friction_modifier_on else ''))
    fig.tight_layout()
    fig.savefig(path, dpi=110)


#: Largest mobility table (--points): 1e5 log-spaced lines over 100 Hz-10 kHz are 0.005 % apart, a
#: 43 MB CSV written in about 5 s and 150 MB of memory; 1e8 ran this machine out of memory.
MAX_POINTS = 100_000
#: Largest sweep grid (radii x speeds): a prediction takes about 10 ms, so 1e5 points are some 17
#: minutes; a grid of 1e10 would not have fitted in memory.
MAX_SWEEP_POINTS = 100_000


def parse_range(text: str, name: str) -> np.ndarray:
    """'radius=50:1000:25' -> array of values (end included when on the step)."""
    key, _, spec = text.partition('=')
    if key != name:
        raise ParameterError('--sweep', text, f'{name}=START:STOP:STEP')
    try:
        start, stop, step = (float(x) for x in spec.split(':'))
    except ValueError:
        raise ParameterError('--sweep', text, f'{name}=START:STOP:STEP with numbers') from None
    if not (all(map(math.isfinite, (start, stop, step))) and step > 0 and stop >= start):
        raise ParameterError('--sweep', text, 'finite numbers with STEP > 0 and STOP >= START')
    n = (stop - start) / step + 1.0
    if not n <= MAX_SWEEP_POINTS:
        raise ParameterError('--sweep', text, f'at most {MAX_SWEEP_POINTS} values ({n:.3g} asked for: a larger STEP)')
    return np.arange(start, stop + step * 1e-9, step)


def run_sweep(predictor: SquealPredictor, radii: np.ndarray, speeds: np.ndarray, fm: bool) -> np.ndarray:
    """Total A-weighted level at the receiver (0 where stable) over radius x speed, dB(A) re 20 uPa."""
    out = np.zeros((radii.size, speeds.size))
    for i, r in enumerate(radii):
        for j, v in enumerate(speeds):
            total = predictor.predict_for(float(v), float(r), fm).total_spl_dba()
            out[i, j] = total if math.isfinite(total) else 0.0
    return out


def write_sweep(prefix: Path, plot: Path | None, scenario: Scenario, radii, speeds, levels) -> tuple[Path, Path]:
    csv_path = prefix.with_suffix('.csv')
    with open(csv_path, 'w', newline='', encoding='utf-8') as fh:
        w = csv.writer(fh)
        w.writerow(['radius_m', 'speed_m_s', 'spl_dba_total'])
        for i, r in enumerate(radii):
            for j, v in enumerate(speeds):
                w.writerow([f'{r:g}', f'{v:g}', f'{levels[i, j]:.2f}'])
    png = plot or prefix.with_suffix('.png')
    fig = _figure((8, 5.5))
    ax = fig.subplots()
    from matplotlib import colormaps
    from matplotlib.patches import Patch
    # Stable points (no squeal, 0 in the CSV) in grey, apart from the scale: on a scale from 0 dB(A)
    # the squealing points (70-115 dB(A)) would share a few shades.
    squealing = np.ma.masked_less_equal(np.asarray(levels, dtype=float), 0.0)
    cmap = colormaps['magma'].with_extremes(bad='0.85')
    lo = float(squealing.min()) if squealing.count() else 60.0
    hi = float(squealing.max()) if squealing.count() else 120.0
    mesh = ax.pcolormesh(speeds, radii, squealing, shading='auto', cmap=cmap, vmin=min(lo, hi - 10.0), vmax=hi)
    fig.colorbar(mesh, ax=ax, label='predicted squeal L_pA [dB(A) re 20 uPa]')
    ax.legend(handles=[Patch(color='0.85', label='stable: no squeal')], loc='upper right', fontsize=8)
    ax.set_xlabel('train speed [m/s]')
    ax.set_ylabel('curve radius [m]')
    ax.set_title(f'{scenario.name}: predicted squeal level (total of the tones, at the receiver)')
    fig.tight_layout()
    fig.savefig(png, dpi=110)
    return csv_path, png


def format_what_if(base: Prediction, variants) -> str:
    lines = [f'what-if for {base.scenario} (change of the A-weighted level of each tone, dB; '
             f'"removed": the tone no longer squeals)',
             f'baseline total {base.total_spl_dba():.1f} dB(A) re 20 uPa']
    modes = [t.mode for t in base.fundamentals if math.isfinite(t.spl_dba)]
    lines.append(f'{"mode":>8} ' + ' '.join(f'{v.name:>18}' for v in variants))
    for m in modes:
        cells = []
        for v in variants:
            c = v.changes_db[m]
            cells.append(f'{"removed" if c == -math.inf else f"{c:+.1f}":>18}')
        lines.append(f'{m:>8} ' + ' '.join(cells))
    cells = [f'{"all removed" if v.total_change_db == -math.inf else f"{v.total_change_db:+.1f}":>18}'
             for v in variants]
    lines.append(f'{"total":>8} ' + ' '.join(cells))
    lines.append('control-measures paper: friction modifier 10-25 dB, resilient wheel 5-6 dB, embedded track 2-3 dB')
    return '\n'.join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        check_plot_path('--plot', args.plot)
        # Where the outputs go, before a sweep or a table is computed.
        check_output_file('--plot', args.plot)
        check_output_file('--mobilities', args.mobilities)
        if args.sweep:
            check_output_file('-o/--output', args.output.with_suffix('.csv'))
        check_text_file('scenario', args.scenario)
        scenario = load_scenario(args.scenario)
        calibration = None
        if args.calibration is not None:
            calibration = load_calibration(args.calibration)
            scenario = apply_calibration(scenario, calibration)
        if (args.speed is None) != (args.radius is None):
            raise ParameterError('--speed/--radius', (args.speed, args.radius), 'both or neither')
        predictor = SquealPredictor(scenario, receiver=args.receiver, speed_resolution_m_s=0.0, radius_resolution=0.0)
        if args.sweep:
            radii = parse_range(args.sweep[0], 'radius')
            speeds = parse_range(args.sweep[1], 'speed')
            if radii.size * speeds.size > MAX_SWEEP_POINTS:
                raise ParameterError('--sweep', ' '.join(args.sweep),
                                     f'at most {MAX_SWEEP_POINTS} radius-speed points (asked: {radii.size} x '
                                     f'{speeds.size} = {radii.size * speeds.size}; about 10 ms each)')
            levels = run_sweep(predictor, radii, speeds, args.friction_modifier)
            csv_path, png = write_sweep(args.output, args.plot, scenario, radii, speeds, levels)
            print(f'sweep of {radii.size} radii x {speeds.size} speeds written to {csv_path} and {png}')
            return 0
        if args.what_if:
            base, variants = what_if(scenario, receiver=args.receiver)
            if args.json:
                print(json.dumps({'baseline': base.to_json(), 'variants': [
                    {'name': v.name, 'description': v.description,
                     'total_change_db': None if not math.isfinite(v.total_change_db) else v.total_change_db,
                     'changes_db': {m: (None if not math.isfinite(c) else c) for m, c in v.changes_db.items()},
                     'prediction': v.prediction.to_json()} for v in variants]}, indent=2))
            else:
                print(format_what_if(base, variants))
            return 0
        if args.speed is not None:
            pred = predictor.predict_for(args.speed, args.radius, args.friction_modifier)
        else:
            law = None
            if args.friction_modifier:
                law = friction_modifier_law(scenario, scenario.operating_point.normal_load_n)
            pred = predict(scenario, receiver=predictor.receiver, friction=law)
        if args.mobilities is not None:
            f_min = args.f_min if args.f_min is not None else scenario.analysis.f_min_hz
            f_max = args.f_max if args.f_max is not None else scenario.analysis.f_max_hz
            if not (0 < f_min < f_max):
                raise ParameterError('--f-min/--f-max', (f_min, f_max), '0 < f_min < f_max in Hz')
            if not 2 <= args.points <= MAX_POINTS:
                raise ParameterError('--points', args.points, f'an integer in [2, {MAX_POINTS}]')
            f, parts, h = mobility_table(scenario, f_min, f_max, args.points)
            write_mobilities(args.mobilities, f, parts, h)
            if args.plot is not None:
                plot_mobilities(args.plot, scenario, f, parts, h, pred)
        elif args.plot is not None:
            plot_prediction(args.plot, scenario, pred)
    except (ParameterError, OSError) as exc:
        print(f'squeal-predict: error: {exc}', file=sys.stderr)
        return 2
    if args.json:
        out = pred.to_json()
        if calibration is not None:
            out['calibration'] = {'file': str(args.calibration), 'trains': calibration.trains,
                                  'last_update': calibration.last_update,
                                  'applied_modes': [m.mode for m in calibration.modes if m.applied]}
        print(json.dumps(out, indent=2))
    else:
        print(format_table(pred))
        if args.mobilities is not None:
            print(f'mobilities written to {args.mobilities}' + (f', plot to {args.plot}' if args.plot else ''))
        elif args.plot is not None:
            print(f'plot written to {args.plot}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
