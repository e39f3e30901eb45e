"""The report spectrogram drawn as an image against matplotlib's own quad mesh of the same cells."""
import numpy as np


def _render(draw):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    fig = Figure(figsize=(6, 3), dpi=100)
    FigureCanvasAgg(fig)
    ax = fig.add_axes((0.1, 0.1, 0.8, 0.8))
    ax.set_yscale('log')
    ax.set_ylim(100, 10000)
    ax.set_xlim(0, 30)
    ax.set_axis_off()
    draw(ax)
    fig.canvas.draw()
    return np.asarray(fig.canvas.buffer_rgba())[..., :3].astype(int)


def test_spectrogram_image_equals_the_quad_mesh():
    """Log-spaced cells (as ReportSpectrogram's), random levels, a NaN and a -inf cell: the image
    sampled at pixel centres gives pcolormesh's pixels."""
    from matplotlib import colormaps
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize

    from squeal_ros.cli.report import _draw_spectrogram
    rng = np.random.default_rng(2)
    times = np.arange(40) * 0.75 + 0.375
    edges = np.geomspace(100.0, 10000.0, 25)
    freqs = np.sqrt(edges[:-1] * edges[1:])
    db = rng.uniform(20.0, 80.0, (times.size, freqs.size))
    db[3, 4], db[10, 7] = np.nan, -np.inf
    shade = ScalarMappable(Normalize(20.0, 80.0), colormaps['Greys'])
    mesh = _render(lambda ax: ax.pcolormesh(times, freqs, db.T, shading='auto', cmap='Greys', norm=shade.norm))
    image = _render(lambda ax: _draw_spectrogram(ax, times, freqs, db, shade))
    # every pixel within 2 of 255 (the two paths round the colour map differently), cell edges included
    assert np.abs(mesh - image).max() <= 2
    assert mesh.std() > 20   # the picture has the cells' contrast at all


def test_a_trace_given_once_is_held_to_the_end():
    # A curve radius set once at the start holds for the whole recording: drawn as a line to the
    # end, not as one point that a step plot never shows.
    from squeal_ros.cli.report import _held
    assert _held([(0.0, 150.0)], 60.0) == ([0.0, 60.0], [150.0, 150.0])
    assert _held([(0.0, 8.0), (30.0, 9.0)], 60.0) == ([0.0, 30.0, 60.0], [8.0, 9.0, 9.0])
    assert _held([(0.0, 8.0), (60.0, 9.0)], 60.0) == ([0.0, 60.0], [8.0, 9.0])
    assert _held([], 60.0) == ([], [])


def test_tone_lines_draw_the_pixels_of_one_line_each():
    """The line collections of the report against one Line2D per predicted tone and event run
    (ax.plot, as the report drew them before): fundamentals, harmonics, and events of the three
    colours, two of them overlapping, one squeal along its gliding tone's detections with a dropout."""
    import math

    from squeal_ros.cli.report import _draw_tone_lines
    from squeal_ros.detection.tracking import Event
    from squeal_ros.wire import PREDICTED_COLUMNS

    def table(freqs, harmonic_of):
        rows = np.full((len(freqs), len(PREDICTED_COLUMNS)), np.nan)
        rows[:, 0] = freqs
        rows[:, PREDICTED_COLUMNS.index('harmonic_of_hz')] = harmonic_of
        return rows

    nan = math.nan
    predictions = [(0.0, table([500.0, 1000.0, 2000.0], [nan, nan, 1000.0])), (12.0, table([520.0, 1040.0], [nan, 520.0])),
                   (20.0, table([], []))]
    t = [16.0 + 0.05 * k for k in range(60) if not 40 <= k < 50]   # 16-19 s, no detection in 18-18.5 s
    glide = [3000.0 - 30.0 * (v - 16.0) for v in t]
    events = [Event(2.0, 9.0, 'squeal', 1000.0, 80.0, 20.0, matched_frequency_hz=1000.0),
              Event(6.0, 14.0, 'squeal', 1000.0, 80.0, 20.0),
              Event(15.0, 28.0, 'flanging', 5000.0, 80.0, 5.0),
              Event(15.5, 19.5, 'squeal', 2950.0, 80.0, 20.0, history=(tuple(t), tuple(glide), (80.0,) * len(t),
                                                                        (False,) * len(t)))]

    def one_line_each(ax):
        for k, (t, rows) in enumerate(predictions):
            t_end = predictions[k + 1][0] if k + 1 < len(predictions) else 30.0
            for r in rows:
                harmonic = not math.isnan(r[PREDICTED_COLUMNS.index('harmonic_of_hz')])
                ax.plot([t, t_end], [r[0], r[0]], color='tab:blue', lw=0.6 if harmonic else 1.2,
                        ls=':' if harmonic else '--', alpha=0.8)
        for e in events:
            color = 'tab:orange' if e.kind == 'flanging' else ('tab:red' if e.matched_frequency_hz else 'tab:purple')
            for t_run, f_run in e.tone_path(0.35, 0.025):
                ax.plot(t_run, f_run, color=color, lw=3, alpha=0.8)

    assert len(events[3].tone_path(0.35, 0.025)) == 2   # the dropout splits the glide
    lines = _render(one_line_each)
    assert (lines != 255).any(axis=2).sum() > 2000   # the lines are drawn at all
    np.testing.assert_array_equal(_render(lambda ax: _draw_tone_lines(ax, predictions, events, 30.0, 0.35, 0.025)),
                                  lines)


def test_report_loads_matplotlib_without_pyplot_and_keeps_its_property_lists():
    """import_matplotlib: the figure and the Agg canvas, no pyplot; kwdoc works again afterwards and
    the artists' set() still takes every property."""
    import subprocess
    import sys
    from pathlib import Path
    code = (
        'import sys\n'
        'from squeal_ros.cli.report import import_matplotlib\n'
        'import_matplotlib()\n'
        'assert "matplotlib.figure" in sys.modules and "matplotlib.backends.backend_agg" in sys.modules\n'
        'assert "matplotlib.pyplot" not in sys.modules\n'
        'import matplotlib.artist, matplotlib.lines\n'
        'assert "linewidth" in matplotlib.artist.kwdoc(matplotlib.lines.Line2D)\n'
        'line = matplotlib.lines.Line2D([0, 1], [0, 1])\n'
        'line.set(lw=2.5, color="r")\n'
        'assert line.get_linewidth() == 2.5 and line.get_color() == "r"\n')
    subprocess.run([sys.executable, '-c', code], check=True, cwd=Path(__file__).resolve().parents[1])
