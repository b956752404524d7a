"""Top-view pictures of a run drawn from its ``/hlwnet/markers`` alone (``hlwnet plot``).

:class:`MarkerState` replays the ``MarkerArray`` messages the way a 3D panel does (``ADD``
replaces the marker of the same ``(ns, id)``, ``DELETE`` removes it, ``DELETEALL`` clears
the namespace, or all, a ``lifetime`` ends it that long after its stamp); :func:`draw`
projects what is visible onto the floor plane: boxes and cylinders as their footprints,
spheres as discs, line lists as segments, texts as labels, an arrow as its shadow (an
upward one as a triangle). Nothing else of the bag is read, so the pictures show what the
panel shows, from the same messages.
"""

import math
from pathlib import Path

from hlwnet_ros.errors import ConfigError

TOPIC = '/hlwnet/markers'
DPI = 100
#: visualization_msgs/Marker type and action codes
ARROW, CUBE, SPHERE, CYLINDER, LINE_STRIP, LINE_LIST = 0, 1, 2, 3, 4, 5
TEXT_VIEW_FACING = 9
ADD, DELETE, DELETEALL = 0, 2, 3


def _ns(stamp) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


class MarkerState:
    """The markers a panel would show, after each ``MarkerArray``."""

    def __init__(self):
        self.markers = {}
        """``(ns, id) -> (marker, expiry ns or None)``."""

    def apply(self, array) -> None:
        """Apply one ``MarkerArray``."""
        for m in array.markers:
            key = (m.ns, int(m.id))
            if m.action == DELETEALL:
                self.markers = {k: v for k, v in self.markers.items()
                                if m.ns and k[0] != m.ns}
            elif m.action == DELETE:
                self.markers.pop(key, None)
            else:
                life = _ns(m.lifetime)
                self.markers[key] = (m, _ns(m.header.stamp) + life if life else None)

    def visible(self, now_ns: int) -> list:
        """The markers alive at sim time ``now_ns``, lowest first (z, then ns and id)."""
        live = [m for m, until in self.markers.values() if until is None or now_ns < until]
        return sorted(live, key=lambda m: (m.pose.position.z, m.ns, m.id))


def _rgba(m):
    return (m.color.r, m.color.g, m.color.b, m.color.a)


def _arrow_xy(q):
    """The floor-plane part of an arrow's +x axis after rotation ``q`` (a quaternion)."""
    x, y, z, w = q.x, q.y, q.z, q.w
    return 1 - 2 * (y * y + z * z), 2 * (x * y + w * z)


def draw(markers, path, title='', size_in=6.0) -> Path:
    """Draw ``markers`` (from :meth:`MarkerState.visible`) from above into ``path`` (PNG)."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle, Ellipse, Rectangle
    fig, ax = plt.subplots(figsize=(size_in, size_in), dpi=DPI)
    xs, ys = [], []
    for m in markers:
        p, s, c = m.pose.position, m.scale, _rgba(m)
        if m.type == CUBE:
            ax.add_patch(Rectangle((p.x - s.x / 2, p.y - s.y / 2), s.x, s.y, color=c, lw=0))
        elif m.type == CYLINDER:
            ax.add_patch(Ellipse((p.x, p.y), s.x, s.y, color=c, lw=0))
        elif m.type == SPHERE:
            ax.add_patch(Circle((p.x, p.y), s.x / 2, facecolor=c, edgecolor='k', lw=0.5))
        elif m.type in (LINE_LIST, LINE_STRIP):
            pts = [(q.x + p.x, q.y + p.y) for q in m.points]
            pairs = zip(pts[::2], pts[1::2]) if m.type == LINE_LIST else zip(pts, pts[1:])
            for a, b in pairs:
                ax.plot([a[0], b[0]], [a[1], b[1]], color=c, lw=max(0.5, 40 * s.x))
            xs += [q[0] for q in pts]
            ys += [q[1] for q in pts]
        elif m.type == TEXT_VIEW_FACING:
            ax.text(p.x, p.y, m.text, color=c[:3], ha='center', va='bottom',
                    fontsize=max(5.0, 28 * s.z), zorder=5,
                    bbox={'facecolor': (0.1, 0.1, 0.12, 0.6), 'lw': 0, 'pad': 1})
        elif m.type == ARROW:
            dx, dy = _arrow_xy(m.pose.orientation)
            if math.hypot(dx, dy) < 0.2:  # points up or down: its shadow is a point
                ax.plot(p.x, p.y, marker='^', ms=10, color=c, mec='k', mew=0.5, zorder=4)
            else:
                ax.arrow(p.x, p.y, dx * s.x, dy * s.x, width=s.y, color=c, zorder=4)
        xs.append(p.x)
        ys.append(p.y)
    if xs:
        pad = 0.8
        ax.set_xlim(min(xs) - pad, max(xs) + pad)
        ax.set_ylim(min(ys) - pad, max(ys) + pad)
    ax.set_aspect('equal')
    ax.set_facecolor((0.1, 0.1, 0.12))
    ax.set(xlabel='x (m)', ylabel='y (m)', title=title)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path)
    plt.close(fig)
    return path


def write_frames(bag_path, out_dir, steps=None) -> list:
    """One top-view PNG per marker frame of a bag (``frame_<sim ms>.png``); their paths.

    Args:
        bag_path: bag folder or ``.mcap``.
        out_dir: folder for the PNGs (created).
        steps: only frames at these sim times, in ms (default every frame).

    Raises:
        ConfigError: the bag has no ``/hlwnet/markers`` (run without ``--no-markers``).
    """
    from hlwnet_ros.bags.reader import BagReader
    out = Path(out_dir)
    with BagReader(bag_path) as bag:
        if TOPIC not in bag.topic_types():
            raise ConfigError(f'{bag_path} has no {TOPIC}: record the run with markers '
                              '(hlwnet run without --no-markers)')
        out.mkdir(parents=True, exist_ok=True)
        state, paths = MarkerState(), []
        for _, _, array in bag.messages([TOPIC]):
            state.apply(array)
            if not array.markers:
                continue
            now = max(_ns(m.header.stamp) for m in array.markers)
            ms = int(round(now / 1e6))
            if steps is not None and ms not in steps:
                continue
            name = out / f'frame_{ms:08d}.png'
            paths.append(draw(state.visible(now), name, title=f'{TOPIC} at t = {ms / 1e3:.2f} s'))
    return paths
