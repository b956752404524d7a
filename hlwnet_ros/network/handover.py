"""Kinds of handover: horizontal (LiFi to LiFi) and vertical (anything involving WiFi).

A handover is a change of host AP. The initial association (old host -1) is not a
handover, and neither is losing the host (new host -1). LiFi APs are the indices
``0 .. sc.n_lifi - 1``; the WiFi AP is ``sc.wifi_index``.
"""

from typing import Optional, Tuple

import numpy as np

#: Label of a horizontal handover (LiFi -> LiFi).
HHO = 'hho'
#: Label of a vertical handover (LiFi <-> WiFi).
VHO = 'vho'


def classify(old_host: int, new_host: int, sc) -> Optional[str]:
    """Kind of the change from ``old_host`` to ``new_host`` for one UE.

    Args:
        old_host: host AP before the change (-1 = none).
        new_host: host AP after the change (-1 = none).
        sc: the :class:`~hlwnet_ros.scenario.Scenario` (for ``n_lifi``).

    Returns:
        ``'hho'`` (LiFi to LiFi), ``'vho'`` (either end is WiFi), or ``None`` when there is no
        change, or the change is an initial association or a loss of the host.
    """
    old_host, new_host = int(old_host), int(new_host)
    if old_host < 0 or new_host < 0 or old_host == new_host:
        return None
    if old_host < sc.n_lifi and new_host < sc.n_lifi:
        return HHO
    return VHO


def handover_kinds(old: np.ndarray, new: np.ndarray, sc) -> Tuple[np.ndarray, np.ndarray]:
    """Vectorised :func:`classify`: boolean masks ``(is_hho, is_vho)``, each ``(N,)``."""
    old = np.asarray(old)
    new = np.asarray(new)
    moved = (old >= 0) & (new >= 0) & (old != new)
    both_lifi = (old < sc.n_lifi) & (new < sc.n_lifi)
    return moved & both_lifi, moved & ~both_lifi


def count_handovers(old: np.ndarray, new: np.ndarray, sc) -> Tuple[int, int]:
    """Number of horizontal and vertical handovers from ``old`` to ``new`` hosts."""
    is_hho, is_vho = handover_kinds(old, new, sc)
    return int(np.count_nonzero(is_hho)), int(np.count_nonzero(is_vho))
