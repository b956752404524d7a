"""``hlwnet plot``: pictures of one run, from a bag or a ``hlwnet simulate --trace`` file.

Four files in the output folder:

* ``throughput.png``: network throughput (sum over UEs) per step and its 0.1 s moving mean;
* ``association.png``: every UE's host AP over time (one row per UE, one colour per AP),
  horizontal handovers marked with triangles, vertical ones with crosses;
* ``room.png``: the room from above with the APs (LiFi by type, WiFi) and every UE's
  trajectory, each stretch coloured by the UE's host AP at the time;
* ``run.gif``: an animation of the run (UE positions, a line to each UE's host AP).

AP colours are the same in every picture. Matplotlib draws off-screen (Agg); the GIF is
written by its ``PillowWriter``.
"""

from pathlib import Path

import numpy as np

from hlwnet_ros.errors import ConfigError

NO_HOST_COLOUR = (1.0, 1.0, 1.0, 1.0)
"""Colour of 'no host AP' (white)."""
GIF_FRAMES = 60
"""Frames of the animation (evenly spaced over the run); keeps the GIF well under 1 MB."""
GIF_FPS = 10
DPI = 100
PICTURES = ('throughput.png', 'association.png', 'room.png')
"""The still pictures :func:`plot_all` writes (and ``run.gif``)."""


def load(path, trial=0):
    """A :class:`~.run_record.RunRecord` from a bag (folder/``.mcap``) or an ``.npz`` trace."""
    from hlwnet_ros.bags import run_record
    path = Path(path)
    if path.suffix == '.npz':
        return run_record.from_trace(path, trial)
    from hlwnet_ros.bags.reader import BagReader
    with BagReader(path) as bag:
        return run_record.from_bag(bag)


def _pyplot():
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    return plt


def ap_colours(n_aps):
    """(n_aps, 4) RGBA colour of each AP: the markers' identity palette (:mod:`.palette`)."""
    from hlwnet_ros.viz.palette import ap_rgba
    return np.array(ap_rgba(n_aps))


def _host_colours(record, hosts):
    colours = ap_colours(len(record.ap_types))
    hosts = np.asarray(hosts)
    out = np.tile(NO_HOST_COLOUR, hosts.shape + (1,))
    ok = hosts >= 0
    out[ok] = colours[hosts[ok]]
    return out


def plot_throughput(record, ax):
    """Network throughput over time."""
    t = record.time_s
    total = record.throughput.sum(axis=1)
    ax.plot(t, total, lw=0.6, color='0.6', label='per step')
    window = max(1, int(round(0.1 / record.step_s)))
    if len(total) >= window:
        smooth = np.convolve(total, np.ones(window) / window, mode='valid')
        ax.plot(t[window - 1:], smooth, lw=1.5, color='C0', label='0.1 s mean')
    ax.axhline(total.mean(), color='C3', lw=1, ls='--', label=f'mean {total.mean():.0f} Mbps')
    ax.set(xlabel='time (s)', ylabel='network throughput (Mbps)',
           title='Network throughput')
    ax.legend(loc='lower right', fontsize='small')


def plot_association(record, ax):
    """Per-UE host AP timeline with handovers marked."""
    rgba = _host_colours(record, record.association.T)
    t = record.time_s
    ax.imshow(rgba, aspect='auto', interpolation='nearest', origin='lower',
              extent=(t[0], t[-1] + record.step_s, -0.5, record.n_ues - 0.5))
    moves = record.association_handovers()
    for kind, marker in (('hho', '^'), ('vho', 'x')):
        pts = [(step * record.step_s, ue) for step, ue, _, _, k in moves if k == kind]
        if pts:
            xs, ys = zip(*pts)
            ax.scatter(xs, ys, marker=marker, s=18, color='k', lw=0.8,
                       label=f'{kind.upper()} ({len(pts)})')
    ax.set(xlabel='time (s)', ylabel='UE', title='Host AP of every UE (colour = AP)')
    if moves:
        ax.legend(loc='upper right', fontsize='small')
    _ap_legend(record, ax)


def _ap_legend(record, ax):
    from matplotlib.patches import Patch
    colours = ap_colours(len(record.ap_types))
    used = sorted({int(h) for h in np.unique(record.association) if h >= 0})
    handles = [Patch(color=colours[a], label=('WiFi' if not record.is_lifi[a] else f'AP {a}'))
               for a in used]
    if handles:
        ax.figure.legend(handles=handles, loc='center right', fontsize='x-small',
                         title='host AP', title_fontsize='x-small')


def _draw_room(record, ax):
    from matplotlib.patches import Rectangle
    length, width = record.room_m
    ax.add_patch(Rectangle((0, 0), length, width, fill=False, lw=1, color='k'))
    colours = ap_colours(len(record.ap_types))
    for a, (x, y, _) in enumerate(record.ap_positions):
        marker = 's' if record.is_lifi[a] else '*'
        ax.scatter([x], [y], marker=marker, s=90 if record.is_lifi[a] else 220,
                   color=colours[a], edgecolor='k', zorder=3)
        ax.annotate(str(a), (x, y), textcoords='offset points', xytext=(5, 5),
                    fontsize='x-small')
    ax.set(xlim=(-0.2, length + 0.2), ylim=(-0.2, width + 0.2), xlabel='x (m)',
           ylabel='y (m)', aspect='equal')


def plot_room(record, ax):
    """The room with AP positions and trajectories coloured by host AP."""
    from matplotlib.collections import LineCollection
    _draw_room(record, ax)
    ax.set_title('Trajectories coloured by host AP (squares LiFi, star WiFi)')
    if record.positions is None:
        return
    pos = record.positions
    for ue in range(record.n_ues):
        seg = np.stack([pos[:-1, ue], pos[1:, ue]], axis=1)
        ok = np.isfinite(seg).all(axis=(1, 2))
        colours = _host_colours(record, record.association[1:, ue])[ok]
        ax.add_collection(LineCollection(seg[ok], colors=colours, linewidths=1.2))
        ax.scatter(pos[-1, ue, 0], pos[-1, ue, 1], s=10, color='k', zorder=4)


def animate(record, path, frames=GIF_FRAMES, fps=GIF_FPS):
    """Write an animated GIF of the run to ``path``."""
    plt = _pyplot()
    from matplotlib.animation import FuncAnimation, PillowWriter
    if record.positions is None:
        raise ConfigError(f'{record.source}: no positions recorded; cannot animate the run')
    fig, ax = plt.subplots(figsize=(4.2, 4.2), dpi=60)
    _draw_room(record, ax)
    idx = np.unique(np.linspace(0, len(record.steps) - 1, frames).astype(int))
    dots = ax.scatter([], [], s=25, zorder=5, edgecolor='k', lw=0.5)
    links = [ax.plot([], [], lw=0.6)[0] for _ in range(record.n_ues)]
    title = ax.set_title('')

    def draw(k):
        step = idx[k]
        xy = record.positions[step]
        hosts = record.association[step]
        colours = _host_colours(record, hosts)
        dots.set_offsets(xy)
        dots.set_facecolor(colours)
        for ue, line in enumerate(links):
            if hosts[ue] >= 0:
                ap = record.ap_positions[hosts[ue]]
                line.set_data([xy[ue, 0], ap[0]], [xy[ue, 1], ap[1]])
                line.set_color(colours[ue])
            else:
                line.set_data([], [])
        title.set_text(f't = {record.time_s[step]:.2f} s')
        return [dots, title, *links]

    anim = FuncAnimation(fig, draw, frames=len(idx), blit=False)
    anim.save(str(path), writer=PillowWriter(fps=fps))
    plt.close(fig)
    return Path(path)


def plot_all(source, out_dir, gif=True, trial=0, frames=GIF_FRAMES, overwrite=False):
    """Write every picture of ``source`` (bag or trace) into ``out_dir``; returns the paths.

    Args:
        source: a bag folder, an ``.mcap`` file or an ``.npz`` trace.
        out_dir: output folder (created); other files in it are left alone.
        gif: also write ``run.gif``.
        trial: which trial of a trace.
        frames: frames of the GIF.
        overwrite: replace pictures of an earlier plot in ``out_dir``.

    Raises:
        ConfigError: a picture exists already (without ``overwrite``), or ``out_dir`` cannot
            be written.
    """
    if not isinstance(frames, int) or not 2 <= frames <= 1000:
        raise ConfigError(f'--frames must be an integer in [2, 1000]; got {frames!r}')
    from hlwnet_ros.output_folder import check_files_free
    out = Path(out_dir)
    names = list(PICTURES) + (['run.gif'] if gif else [])
    check_files_free([out / n for n in names], overwrite=overwrite)  # before any work
    record = load(source, trial)  # a bad source fails before matplotlib is imported
    plt = _pyplot()
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError(f'--out {out_dir}: cannot write there ({exc.strerror or exc})') \
            from None
    written = []
    for name, draw, size in (('throughput.png', plot_throughput, (7, 3.2)),
                             ('association.png', plot_association, (7.6, 4.2)),
                             ('room.png', plot_room, (6, 6))):
        fig, ax = plt.subplots(figsize=size, dpi=DPI)
        draw(record, ax)
        if name == 'association.png':
            fig.subplots_adjust(right=0.84)
        else:
            fig.tight_layout()
        fig.savefig(out / name)
        plt.close(fig)
        written.append(out / name)
    if gif and record.positions is not None:
        written.append(animate(record, out / 'run.gif', frames=frames))
    return written
