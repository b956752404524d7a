"""LiFi co-channel interference and SINR (MODEL.md §2.1).

Three choices (``Scenario.lifi_interference``):

* ``four-colour``: the authors' 4-colour frequency reuse. LiFi AP (row r, column c) of the
  ceiling grid gets colour (c + 2 r) mod 4; its interferers are the other APs of its colour.
  For the 4 x 4 grid this gives the groups {1, 7, 9, 15}, {2, 8, 10, 16}, {3, 5, 11, 13},
  {4, 6, 12, 14} (paper numbering), with the AP5 row typo of the authors' matrix fixed.
* ``full``: every other LiFi AP interferes (the paper's equation).
* ``none``: noise only.

SINR = S_k / (N_LiFi B_LiFi + sum_{i in I(k)} S_i) with S = (R_pd P_mod K_a H)^2.
"""

import numpy as np

from hlwnet_ros.physics.geometry import lifi_grid_indices
from hlwnet_ros.scenario import Scenario

#: Number of reuse colours of the authors' plan.
N_COLOURS = 4


def reuse_colours(sc: Scenario) -> np.ndarray:
    """(n_lifi,) reuse colour 0..3 of every LiFi AP under the 4-colour plan."""
    rc = lifi_grid_indices(sc)
    return (rc[:, 1] + 2 * rc[:, 0]) % N_COLOURS


def interferer_matrix(sc: Scenario) -> np.ndarray:
    """(n_lifi, n_lifi) bool; row k marks the APs that interfere with LiFi AP k."""
    n = sc.n_lifi
    if sc.lifi_interference == 'none':
        return np.zeros((n, n), dtype=bool)
    if sc.lifi_interference == 'full':
        return ~np.eye(n, dtype=bool)
    colours = reuse_colours(sc)
    return (colours[:, None] == colours[None, :]) & ~np.eye(n, dtype=bool)


def received_power(sc: Scenario, gain: np.ndarray) -> np.ndarray:
    """Electrical signal power (R_pd P_mod K_a H)^2, A^2, of gains ``gain`` (any shape)."""
    optical_w = sc.lifi_tx_power_w * sc.lifi_modulation_ka  # effective modulated power, W
    return (sc.pd_responsivity_a_per_w * optical_w * gain) ** 2


def noise_power(sc: Scenario) -> float:
    """Receiver noise power N_LiFi B_LiFi, A^2."""
    return sc.lifi_noise_psd_w_hz * sc.lifi_bandwidth_hz


def lifi_sinr(sc: Scenario, gain: np.ndarray) -> np.ndarray:
    """(N, K) linear SINR of each LiFi AP from the (N, K) DC gains at N positions."""
    power = received_power(sc, gain)
    interference = power @ interferer_matrix(sc).T.astype(float)
    return power / (noise_power(sc) + interference)
