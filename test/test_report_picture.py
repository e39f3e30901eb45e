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
