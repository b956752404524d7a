"""LiFi optical channel DC gain: Lambertian line of sight plus first-order wall reflections.

MODEL.md §2.1. Every LED faces straight down and every photodiode straight up, so the LoS
irradiance angle phi equals the incidence angle psi:

    H_LoS = (m+1) A / (2 pi d^2) cos^m(phi) T_s g cos(psi),     g = n^2 / sin^2(FOV)

and each wall cell of area dA adds

    dH = (m+1) A rho dA / (2 pi^2 d1^2 d2^2) cos^m(phi) cos(alpha) cos(beta) T_s g cos(psi)

when phi <= Phi_1/2 (LED side) and psi <= FOV (receiver side). The cut-offs and cosines split
into an AP-to-cell factor a and a cell-to-UE factor b, so the NLoS gain of every AP at every
UE is a matrix product ``b @ a`` over the wall cells (one per wall, summed).
"""

import math

import numpy as np

from hlwnet_ros.physics.geometry import lifi_positions, wall_cells
from hlwnet_ros.physics.nlos_kernel import wall_to_ue
from hlwnet_ros.scenario import Scenario

#: Cosine slack on the angular cut-offs so a cell exactly on the cone edge counts.
_COS_TOL = 1e-12

#: Floor on squared distances, m^2, so a UE on top of a cell or LED gives no 0/0.
_MIN_DIST2_M2 = 1e-12

#: Most (wall cell x UE) entries held at once by the NLoS product (float64: 32 MB).
_CHUNK_ENTRIES = 4_000_000


def lambertian_order(semi_angle_deg: float) -> float:
    """Lambertian order m = -ln 2 / ln cos(Phi_1/2) (m = 1 for 60 degrees)."""
    return -math.log(2.0) / math.log(math.cos(math.radians(semi_angle_deg)))


def concentrator_gain(sc: Scenario) -> float:
    """Optical concentrator gain g = n^2 / sin^2(FOV) (inside the field of view)."""
    return sc.concentrator_index ** 2 / math.sin(math.radians(sc.pd_fov_deg)) ** 2


class LifiGainModel:
    """DC channel gains of the LiFi APs of a scenario at photodiode positions.

    The AP-to-wall-cell factors are computed once here; each call then only needs the
    cell-to-UE factors of the asked positions.
    """

    def __init__(self, sc: Scenario):
        """Precompute the LED and wall-cell terms of ``sc``."""
        self.sc = sc
        self.ap_xyz = lifi_positions(sc)
        self.order = lambertian_order(sc.led_semi_angle_deg)
        self.cos_semi_angle = math.cos(math.radians(sc.led_semi_angle_deg))
        self.cos_fov = math.cos(math.radians(sc.pd_fov_deg))
        self.rx_gain = sc.optical_filter_gain * concentrator_gain(sc)
        if sc.lifi_nlos:
            self.cells, self.normals, areas = wall_cells(sc)
            self.ap_to_cell = self._ap_to_cell_factor(areas)
            self.walls = self._wall_blocks()
        else:
            self.cells = self.normals = self.ap_to_cell = None
            self.walls = []

    def los_gain(self, ue_xyz: np.ndarray) -> np.ndarray:
        """(N, K) line-of-sight gain of every LiFi AP at each (N, 3) photodiode position."""
        delta = self.ap_xyz[None, :, :] - ue_xyz[:, None, :]
        d2 = np.maximum(np.einsum('nkc,nkc->nk', delta, delta), _MIN_DIST2_M2)
        d = np.sqrt(d2)
        cos_angle = delta[..., 2] / d  # phi = psi: LED down, PD up
        cos_cut = self.cos_fov if self.sc.los_cutoff == 'fov' else self.cos_semi_angle
        visible = (cos_angle > 0.0) & (cos_angle >= cos_cut - _COS_TOL)
        cos_pos = np.where(visible, cos_angle, 0.0)
        gain = ((self.order + 1.0) * self.sc.pd_area_m2 / (2.0 * math.pi * d2)
                * cos_pos ** self.order * self.rx_gain * cos_pos)
        return np.where(visible, gain, 0.0)

    def nlos_gain(self, ue_xyz: np.ndarray) -> np.ndarray:
        """(N, K) first-order wall-reflection gain of every LiFi AP at each position."""
        n_ue = len(ue_xyz)
        out = np.zeros((n_ue, len(self.ap_xyz)))
        if self.ap_to_cell is None or n_ue == 0:
            return out
        scale = ((self.order + 1.0) * self.sc.pd_area_m2 * self.sc.wall_reflectivity
                 * self.rx_gain / (2.0 * math.pi ** 2))
        chunk = max(1, _CHUNK_ENTRIES // len(self.cells))
        for start in range(0, n_ue, chunk):
            block = ue_xyz[start:start + chunk]
            for cells, axis, ap_factor in self.walls:
                out[start:start + chunk] += self._cell_to_ue_factor(block, cells, axis) @ ap_factor
        return out * scale

    def dc_gain(self, ue_xyz: np.ndarray) -> np.ndarray:
        """(N, K) total gain H = H_LoS + H_NLoS."""
        return self.los_gain(ue_xyz) + self.nlos_gain(ue_xyz)

    # --- the two separable halves of the wall integral --------------------------------
    def _wall_cosine_numerator(self, dx: np.ndarray, dy: np.ndarray) -> np.ndarray:
        """|(point - cell) . normal| for every pair: the wall cosine times the distance.

        The walls are vertical, so only the x and y differences enter. The authors' code
        takes the x-difference on all four walls (``nlos_cosines='x-difference'``, §2.1).
        """
        if self.sc.nlos_cosines == 'x-difference':
            return np.abs(dx)
        return np.abs(dx * self.normals[:, 0] + dy * self.normals[:, 1])

    def _ap_to_cell_factor(self, areas: np.ndarray) -> np.ndarray:
        """(W, K) cos^m(phi) cos(alpha) dA / d1^2, zero outside the LED semi-angle."""
        dx = self.ap_xyz[:, None, 0] - self.cells[None, :, 0]
        dy = self.ap_xyz[:, None, 1] - self.cells[None, :, 1]
        dz = self.ap_xyz[:, None, 2] - self.cells[None, :, 2]  # > 0: cell below the LED
        d1sq = np.maximum(dx * dx + dy * dy + dz * dz, _MIN_DIST2_M2)
        d1 = np.sqrt(d1sq)
        cos_phi = dz / d1
        lit = (cos_phi > 0.0) & (cos_phi >= self.cos_semi_angle - _COS_TOL)
        cos_alpha = self._wall_cosine_numerator(dx, dy) / d1
        factor = np.where(lit, np.abs(cos_phi) ** self.order * cos_alpha / d1sq, 0.0)
        return (factor * areas[None, :]).T

    def _wall_blocks(self) -> list:
        """``[(cells (Wb, 3), normal axis, AP factor (Wb, K)), ...]``, one entry per wall."""
        axis = np.where(np.abs(self.normals[:, 0]) > 0.5, 0, 1)
        if self.sc.nlos_cosines == 'x-difference':
            axis = np.zeros_like(axis)  # the authors' x-difference on every wall
        starts = np.flatnonzero(np.diff(self.normals, axis=0).any(axis=1)) + 1
        bounds = [0, *starts.tolist(), len(self.cells)]
        return [(self.cells[a:b], int(axis[a]), self.ap_to_cell[a:b])
                for a, b in zip(bounds, bounds[1:])]

    def _cell_to_ue_factor(self, ue_xyz: np.ndarray, cells: np.ndarray, axis: int):
        """(N, Wb) cos(beta) cos(psi) / d2^2 for the cells of one wall, zero outside the FOV.

        ``axis`` is the coordinate along the wall normal (0 = x, 1 = y); the compiled kernel
        is :func:`hlwnet_ros.physics.nlos_kernel.wall_to_ue_factor`.
        """
        cos_cut = max(self.cos_fov - _COS_TOL, 0.0)
        return wall_to_ue(ue_xyz, cells, axis, cos_cut * cos_cut, _MIN_DIST2_M2)
