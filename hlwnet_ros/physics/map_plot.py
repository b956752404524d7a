"""Drawing a SINR map: best-AP SINR heatmap and strongest-signal (SSS) association map.

matplotlib is imported inside :func:`plot_map` (Agg backend), so importing this module is
cheap and needs no display.
"""

import numpy as np

from hlwnet_ros.physics.geometry import ap_positions
from hlwnet_ros.scenario import Scenario


def _draw_aps(ax, sc: Scenario) -> None:
    """Mark the LiFi APs (triangles, numbered 1..16) and the WiFi AP (star)."""
    pos = ap_positions(sc)
    ax.scatter(pos[:sc.n_lifi, 0], pos[:sc.n_lifi, 1], marker='^', s=36, c='white',
               edgecolors='black', linewidths=0.8, label='LiFi AP')
    ax.scatter(pos[sc.wifi_index, 0], pos[sc.wifi_index, 1], marker='*', s=140, c='white',
               edgecolors='black', linewidths=0.8, label='WiFi AP')
    for k in range(sc.n_lifi):
        ax.annotate(str(k + 1), pos[k, :2], textcoords='offset points', xytext=(4, 4),
                    fontsize=7, color='white')


def plot_map(sinr_map, sc: Scenario, path: str) -> None:
    """Write a two-panel PNG of ``sinr_map`` (a :class:`SinrMap` of ``sc``) to ``path``."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    extent = (0.0, sc.room_length_m, 0.0, sc.room_width_m)
    best = sinr_map.sinr_db.max(axis=2)
    assoc = sinr_map.sinr_db.argmax(axis=2)  # SSS: the strongest AP, 0-based
    fig, (ax_sinr, ax_assoc) = plt.subplots(1, 2, figsize=(12, 5), constrained_layout=True)
    im = ax_sinr.imshow(best.T, origin='lower', extent=extent, cmap='viridis')
    fig.colorbar(im, ax=ax_sinr, label='best-AP SINR (dB)')
    ax_sinr.set_title(f'Best-AP SINR, {sc.name}')
    cmap = plt.get_cmap('tab20', sc.n_aps)
    im2 = ax_assoc.imshow(assoc.T + 1, origin='lower', extent=extent, cmap=cmap,
                          vmin=0.5, vmax=sc.n_aps + 0.5, interpolation='nearest')
    bar = fig.colorbar(im2, ax=ax_assoc, label='SSS host AP (paper numbering)')
    bar.set_ticks(np.arange(1, sc.n_aps + 1))
    ax_assoc.set_title('SSS association (strongest SINR)')
    for ax in (ax_sinr, ax_assoc):
        _draw_aps(ax, sc)
        ax.set_xlabel('x (m)')
        ax.set_ylabel('y (m)')
    ax_sinr.legend(loc='upper right', fontsize=7, framealpha=0.6)
    fig.savefig(path, dpi=110)
    plt.close(fig)
