"""MSNN input features z_k = [SINR to the host AP, movement direction, speed] (MODEL.md §8.1).

* SINR: the clipped SINR from the UE to its host AP, dB.
* theta: the unsigned angle in [0, pi] between the movement (velocity) and the line from
  the UE to its host AP, both in the floor plane. The paper writes [0, 2 pi]; left and right
  of that line are alike for the distance, so the authors' arccos range [0, pi] is used
  (MODEL.md §9.5). At zero speed, or right under the AP, the angle is undefined and pi / 2
  (neither towards nor away) is used.
* speed: |velocity|, m/s.
"""

import math

import numpy as np

#: Names of the three features, in input order.
FEATURES = ('sinr_db', 'theta_rad', 'speed_mps')
#: Angle used where the direction is undefined (no movement, or right under the AP), rad.
UNDEFINED_THETA_RAD = 0.5 * np.pi
#: Below this 2-D length a vector counts as zero, metres (or m/s).
_EPS = 1e-12


def movement_angle(positions: np.ndarray, velocities: np.ndarray,
                   ap_xy: np.ndarray) -> np.ndarray:
    """(N,) unsigned angle in [0, pi] between each velocity and the UE->AP line (2-D).

    Args:
        positions: (N, 2) UE positions, metres.
        velocities: (N, 2) UE velocities, m/s.
        ap_xy: (N, 2) or (N, 3) position of each UE's AP (only x, y are used), metres.
    """
    to_ap = np.asarray(ap_xy, dtype=float)[:, :2] - np.asarray(positions, dtype=float)
    vel = np.asarray(velocities, dtype=float)
    norm = np.hypot(vel[:, 0], vel[:, 1]) * np.hypot(to_ap[:, 0], to_ap[:, 1])
    dot = np.einsum('ij,ij->i', vel, to_ap)
    defined = norm > _EPS
    cos = np.divide(dot, norm, out=np.zeros_like(dot), where=defined)
    return np.where(defined, np.arccos(np.clip(cos, -1.0, 1.0)), UNDEFINED_THETA_RAD)


def movement_angle_one(x: float, y: float, vx: float, vy: float, ap_x: float,
                       ap_y: float) -> float:
    """:func:`movement_angle` of one UE in plain floats (the per-UE decision path)."""
    dx, dy = ap_x - x, ap_y - y
    norm = math.hypot(vx, vy) * math.hypot(dx, dy)
    if norm <= _EPS:
        return UNDEFINED_THETA_RAD
    return math.acos(min(1.0, max(-1.0, (vx * dx + vy * dy) / norm)))


def msnn_features(sinr_db: np.ndarray, positions: np.ndarray, velocities: np.ndarray,
                  hosts: np.ndarray, ap_xy: np.ndarray) -> np.ndarray:
    """(N, 3) features [SINR to host dB, theta rad, speed m/s] of UEs with given hosts.

    Args:
        sinr_db: (N, A) clipped SINR of each UE to every AP, dB.
        positions: (N, 2) metres.
        velocities: (N, 2) m/s.
        hosts: (N,) host AP index of each UE (0-based).
        ap_xy: (A, 2) or (A, 3) AP positions, metres.
    """
    hosts = np.asarray(hosts, dtype=np.int64)
    sinr_db = np.asarray(sinr_db, dtype=float)
    vel = np.asarray(velocities, dtype=float)
    out = np.empty((len(hosts), 3))
    out[:, 0] = sinr_db[np.arange(len(hosts)), hosts]
    out[:, 1] = movement_angle(positions, vel, np.asarray(ap_xy, dtype=float)[hosts])
    out[:, 2] = np.hypot(vel[:, 0], vel[:, 1])
    return out
