"""Compiled hot loop of the NLoS integral: the wall-cell-to-UE factor of one wall.

The map build evaluates this factor for 10,000 positions x 12,000 wall cells; a fused loop
touches each entry once, where the numpy expression needs about a dozen passes.
"""

import numba
import numpy as np


@numba.njit(cache=True, nogil=True)
def wall_to_ue_factor(ue_xyz, cells, normal_axis, cos_cut_sq, min_dist2, out):
    """Fill ``out`` (N, Wb) with cos(beta) cos(psi) / d^2 for the cells of one wall.

    Written without square roots: cos(beta) cos(psi) / d^2 = |d_normal| dz / d^4, and the
    field-of-view test psi <= FOV as dz > 0 and dz^2 >= cos^2(FOV) d^2.

    Args:
        ue_xyz: (N, 3) photodiode positions (facing up), metres.
        cells: (Wb, 3) wall-cell centres, metres.
        normal_axis: coordinate used for cos(beta): 0 = x, 1 = y.
        cos_cut_sq: cos^2 of the receiver field of view.
        min_dist2: floor on squared distances, m^2.
        out: (N, Wb) float64 result buffer.

    Returns:
        ``out``.
    """
    n_ue, n_cell = out.shape
    for i in range(n_ue):
        ux, uy, uz = ue_xyz[i, 0], ue_xyz[i, 1], ue_xyz[i, 2]
        for c in range(n_cell):
            dx = ux - cells[c, 0]
            dy = uy - cells[c, 1]
            dz = cells[c, 2] - uz  # > 0: cell above the photodiode
            d2 = max(dx * dx + dy * dy + dz * dz, min_dist2)
            if dz <= 0.0 or dz * dz < cos_cut_sq * d2:
                out[i, c] = 0.0
            else:
                normal = abs(dx) if normal_axis == 0 else abs(dy)
                out[i, c] = normal * dz / (d2 * d2)
    return out


def wall_to_ue(ue_xyz: np.ndarray, cells: np.ndarray, normal_axis: int,
               cos_cut_sq: float, min_dist2: float) -> np.ndarray:
    """(N, Wb) factor of :func:`wall_to_ue_factor` in a new array (contiguous float64)."""
    ue_xyz = np.ascontiguousarray(ue_xyz, dtype=np.float64)
    cells = np.ascontiguousarray(cells, dtype=np.float64)
    out = np.empty((len(ue_xyz), len(cells)))
    return wall_to_ue_factor(ue_xyz, cells, int(normal_axis), float(cos_cut_sq),
                             float(min_dist2), out)
