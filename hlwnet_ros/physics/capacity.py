"""Link capacity from SINR (MODEL.md §3, §9.1).

* ``shannon`` (the authors' code, every AP): C = B log2(1 + SINR).
* ``paper`` (LiFi only, the paper's equation for intensity modulation):
  C = (B / 2) log2(1 + e / (2 pi) SINR).

B is ``lifi_bandwidth_hz`` for the LiFi columns and ``wifi_bandwidth_hz`` for the WiFi column.
"""

import math

import numpy as np

from hlwnet_ros.scenario import Scenario

#: Bits per second in one Mbps.
BPS_PER_MBPS = 1e6

#: SINR gap e / (2 pi) of the paper's LiFi capacity bound.
PAPER_LIFI_SINR_FACTOR = math.e / (2.0 * math.pi)


def shannon_bps(bandwidth_hz, sinr_linear):
    """Shannon capacity B log2(1 + SINR), bit/s."""
    return bandwidth_hz * np.log2(1.0 + sinr_linear)


def paper_lifi_bps(bandwidth_hz, sinr_linear):
    """The paper's LiFi capacity (B / 2) log2(1 + e / (2 pi) SINR), bit/s."""
    return 0.5 * bandwidth_hz * np.log2(1.0 + PAPER_LIFI_SINR_FACTOR * sinr_linear)


def capacity_mbps(sinr_db, sc: Scenario) -> np.ndarray:
    """Capacity in Mbps of SINRs in dB whose last axis lists the APs (LiFi first, WiFi last).

    Args:
        sinr_db: array (..., A) of SINR in dB (normally already clipped), A = ``sc.n_aps``.
        sc: the scenario (bandwidths and ``lifi_capacity``).

    Returns:
        array of the same shape, Mbps.
    """
    sinr_db = np.asarray(sinr_db, dtype=float)
    if sinr_db.shape[-1] != sc.n_aps:
        raise ValueError(f'sinr_db has {sinr_db.shape[-1]} AP columns, expected {sc.n_aps}')
    sinr = 10.0 ** (sinr_db / 10.0)
    out = np.empty_like(sinr)
    lifi, wifi = sinr[..., :sc.n_lifi], sinr[..., sc.wifi_index]
    if sc.lifi_capacity == 'paper':
        out[..., :sc.n_lifi] = paper_lifi_bps(sc.lifi_bandwidth_hz, lifi)
    else:
        out[..., :sc.n_lifi] = shannon_bps(sc.lifi_bandwidth_hz, lifi)
    out[..., sc.wifi_index] = shannon_bps(sc.wifi_bandwidth_hz, wifi)
    return out / BPS_PER_MBPS
