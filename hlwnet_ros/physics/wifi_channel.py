"""WiFi channel: breakpoint path loss, Ricean/Rayleigh small-scale fading, SNR (MODEL.md §2.2).

    L_FS  = 20 log10(d) + 20 log10(f) + L_wall - 147.5             (dB, d in m, f in Hz)
    L     = L_FS + X_near                           for d <= d_BP  (Ricean, K = 1)
    L     = L_FS + 35 log10(d / d_BP) + X_far       for d >  d_BP  (Rayleigh, K = 0)
    H     = sqrt(K/(K+1)) exp(j theta) + sqrt(1/(K+1)) h,   theta = acos(dz / d)
    SNR   = P_WiFi |H|^2 10^(-L/10) / (N_WiFi B_WiFi)

The fading h is drawn once per SINR-map cell from ``wifi_fading_seed`` and frozen for the
scenario (the authors' saved table, MODEL.md §2.3): ``uniform`` has U(0, 1) real and imaginary
parts over sqrt(2), ``rayleigh`` standard normal parts over sqrt(2); ``none`` uses the mean
power |H|^2 = 1 of the Ricean/Rayleigh channel.
"""

import numpy as np

from hlwnet_ros.physics.geometry import axis_cells, cell_indices, wifi_position
from hlwnet_ros.scenario import Scenario

#: Free-space constant 20 log10(4 pi / c), dB (the authors round it to 147.5).
FREE_SPACE_CONSTANT_DB = 147.5

#: Path-loss exponent beyond the breakpoint, as 10 x exponent, dB per decade.
FAR_SLOPE_DB_PER_DECADE = 35.0

#: Ricean K-factor up to the breakpoint and beyond it.
K_NEAR, K_FAR = 1.0, 0.0

#: Shortest AP-UE distance used, metres (keeps log10 finite if a UE sits on the AP).
MIN_DISTANCE_M = 1e-2


def dbm_to_w(dbm):
    """Convert dBm to watts."""
    return 10.0 ** (np.asarray(dbm, dtype=float) / 10.0) / 1000.0


def path_loss_db(sc: Scenario, d: np.ndarray) -> np.ndarray:
    """Large-scale loss L(d), dB, including the wall loss and the constant shadowing."""
    d = np.maximum(np.asarray(d, dtype=float), MIN_DISTANCE_M)
    free_space = (20.0 * np.log10(d) + 20.0 * np.log10(sc.wifi_carrier_hz)
                  + sc.wifi_wall_loss_db - FREE_SPACE_CONSTANT_DB)
    near = free_space + sc.wifi_shadowing_near_db
    beyond = np.log10(np.maximum(d, sc.wifi_breakpoint_m) / sc.wifi_breakpoint_m)
    far = free_space + FAR_SLOPE_DB_PER_DECADE * beyond + sc.wifi_shadowing_far_db
    return np.where(d <= sc.wifi_breakpoint_m, near, far)


def fading_field(sc: Scenario) -> np.ndarray:
    """(nx, ny) complex NLoS fading h, one frozen draw per map cell (zeros for ``none``).

    The cells are those of ``channel_resolution_m``; the draw uses its own generator seeded
    with ``wifi_fading_seed`` (real parts for all cells first, then imaginary parts).
    """
    nx = axis_cells(sc.room_length_m, sc.channel_resolution_m)
    ny = axis_cells(sc.room_width_m, sc.channel_resolution_m)
    if sc.wifi_fading == 'none':
        return np.zeros((nx, ny), dtype=complex)
    rng = np.random.default_rng(sc.wifi_fading_seed)
    draw = rng.random if sc.wifi_fading == 'uniform' else rng.standard_normal
    real, imag = draw((nx, ny)), draw((nx, ny))
    return (real + 1j * imag) / np.sqrt(2.0)


def fading_at(sc: Scenario, field: np.ndarray, xy) -> np.ndarray:
    """(N,) fading h of the map cell that holds each position."""
    ix, iy = cell_indices(sc, xy)
    return field[ix, iy]


def channel_power(sc: Scenario, d: np.ndarray, h: np.ndarray) -> np.ndarray:
    """Small-scale power |H|^2 at distances ``d`` with NLoS fading ``h`` (same shape)."""
    if sc.wifi_fading == 'none':
        return np.ones_like(np.asarray(d, dtype=float))
    d = np.maximum(np.asarray(d, dtype=float), MIN_DISTANCE_M)
    k = np.where(d <= sc.wifi_breakpoint_m, K_NEAR, K_FAR)
    dz = abs(sc.wifi_height_m - sc.ue_height_m)
    theta = np.arccos(np.clip(dz / d, -1.0, 1.0))  # LoS phase, as the authors' acos(0.5/d)
    h_total = np.sqrt(k / (k + 1.0)) * np.exp(1j * theta) + np.sqrt(1.0 / (k + 1.0)) * h
    return np.abs(h_total) ** 2


def wifi_snr(sc: Scenario, ue_xyz: np.ndarray, h: np.ndarray) -> np.ndarray:
    """(N,) linear SNR of the WiFi AP at (N, 3) positions with per-position fading ``h``."""
    d = np.linalg.norm(ue_xyz - wifi_position(sc)[None, :], axis=1)
    gain = channel_power(sc, d, h) * 10.0 ** (-path_loss_db(sc, d) / 10.0)
    noise_w = dbm_to_w(sc.wifi_noise_psd_dbm_hz) * sc.wifi_bandwidth_hz
    return dbm_to_w(sc.wifi_tx_power_dbm) * gain / noise_w
