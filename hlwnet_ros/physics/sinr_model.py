"""The full per-position SINR model: LiFi SINR of every LiFi AP and WiFi SNR, in dB.

Columns follow the paper's AP order (LiFi 1..16, then WiFi). Values are *not* clipped here;
clipping to ``[sinr_min_db, sinr_max_db]`` belongs to the lookup (:mod:`channel`,
:mod:`sinr_map`), as in the authors' code.
"""

import numpy as np

from hlwnet_ros.physics.geometry import ue_points
from hlwnet_ros.physics.interference import lifi_sinr
from hlwnet_ros.physics.lifi_channel import LifiGainModel
from hlwnet_ros.physics.wifi_channel import fading_at, fading_field, wifi_snr
from hlwnet_ros.scenario import Scenario

#: Smallest linear SINR converted to dB (-300 dB), so a zero gain stays finite.
MIN_LINEAR_SINR = 1e-30


def to_db(linear: np.ndarray) -> np.ndarray:
    """10 log10 of a linear power ratio, floored at -300 dB."""
    return 10.0 * np.log10(np.maximum(linear, MIN_LINEAR_SINR))


class SinrModel:
    """Evaluates the physical channel of one scenario at arbitrary UE positions."""

    def __init__(self, sc: Scenario):
        """Precompute the LiFi AP-side terms and draw the frozen WiFi fading field."""
        self.sc = sc
        self.lifi = LifiGainModel(sc)
        self.fading = fading_field(sc)

    def sinr_linear(self, xy) -> np.ndarray:
        """(N, A) linear SINR at (N, 2) positions (clamped into the room)."""
        ue_xyz = ue_points(self.sc, xy)
        out = np.empty((len(ue_xyz), self.sc.n_aps))
        out[:, :self.sc.n_lifi] = lifi_sinr(self.sc, self.lifi.dc_gain(ue_xyz))
        h = fading_at(self.sc, self.fading, ue_xyz[:, :2])
        out[:, self.sc.wifi_index] = wifi_snr(self.sc, ue_xyz, h)
        return out

    def sinr_db(self, xy) -> np.ndarray:
        """(N, A) unclipped SINR in dB at (N, 2) positions."""
        return to_db(self.sinr_linear(xy))

    def clipped_sinr_db(self, xy) -> np.ndarray:
        """(N, A) SINR in dB clipped to ``[sinr_min_db, sinr_max_db]``."""
        return np.clip(self.sinr_db(xy), self.sc.sinr_min_db, self.sc.sinr_max_db)
