"""Room geometry: the AP layout in the paper's numbering, AP types, map grids and wall cells.

Indices are 0-based in the paper's order (MODEL.md §1): LiFi APs 1..16 become 0..15, laid
out row-major from the corner nearest the origin along x (for ji2024: (1.25, 1.25),
(3.75, 1.25), ...), and the WiFi AP (paper AP 17) is last, ``scenario.wifi_index``.
"""

import numpy as np

from hlwnet_ros.scenario import Scenario

#: AP types (MODEL.md §1.1): I centre (Area A), II edge (Area B), III corners (Area C),
#: IV WiFi.
TYPE_CENTRE, TYPE_EDGE, TYPE_CORNER, TYPE_WIFI = 1, 2, 3, 4

#: Numerals used when printing AP types.
TYPE_NAMES = {TYPE_CENTRE: 'I', TYPE_EDGE: 'II', TYPE_CORNER: 'III', TYPE_WIFI: 'IV'}


def lifi_grid_indices(sc: Scenario) -> np.ndarray:
    """(n_lifi, 2) integer (row, column) of each LiFi AP; row counts along y, column along x."""
    k = np.arange(sc.n_lifi)
    return np.stack([k // sc.lifi_grid, k % sc.lifi_grid], axis=1)


def lifi_positions(sc: Scenario) -> np.ndarray:
    """(n_lifi, 3) LiFi AP positions in metres: a square ceiling grid centred in the room."""
    span = (sc.lifi_grid - 1) * sc.lifi_spacing_m
    x0 = 0.5 * (sc.room_length_m - span)
    y0 = 0.5 * (sc.room_width_m - span)
    rc = lifi_grid_indices(sc)
    xs = x0 + rc[:, 1] * sc.lifi_spacing_m
    ys = y0 + rc[:, 0] * sc.lifi_spacing_m
    zs = np.full(sc.n_lifi, float(sc.lifi_height_m))
    return np.stack([xs, ys, zs], axis=1)


def wifi_position(sc: Scenario) -> np.ndarray:
    """(3,) WiFi AP position in metres."""
    return np.array([sc.wifi_x_m, sc.wifi_y_m, sc.wifi_height_m], dtype=float)


def ap_positions(sc: Scenario) -> np.ndarray:
    """(A, 3) positions of every AP in metres: LiFi 0..n_lifi-1, then the WiFi AP."""
    return np.vstack([lifi_positions(sc), wifi_position(sc)[None, :]])


def ap_types(sc: Scenario) -> np.ndarray:
    """(A,) AP type of every AP, ints 1..4 (I centre, II edge, III corner, IV WiFi).

    A LiFi AP on the outer ring of the grid is an edge AP when one of its grid coordinates
    is on the border and a corner AP when both are; for ji2024 this gives the paper's Type I
    = {6, 7, 10, 11}, Type III = {1, 4, 13, 16}, Type II = the other eight.
    """
    rc = lifi_grid_indices(sc)
    on_border = (rc == 0) | (rc == sc.lifi_grid - 1)
    n_border = on_border.sum(axis=1)
    lifi = np.choose(n_border, [TYPE_CENTRE, TYPE_EDGE, TYPE_CORNER])
    return np.append(lifi, TYPE_WIFI).astype(np.int64)


def is_lifi(sc: Scenario) -> np.ndarray:
    """(A,) True for the LiFi APs, False for the WiFi AP."""
    return np.arange(sc.n_aps) < sc.n_lifi


def axis_cells(length_m: float, resolution_m: float) -> int:
    """Number of map cells of side ``resolution_m`` covering ``length_m`` (at least one)."""
    return max(1, int(np.ceil(length_m / resolution_m - 1e-9)))


def grid_centres(sc: Scenario, resolution_m: float = None):
    """Cell centres ``(x (nx,), y (ny,))`` of the SINR map, metres: 0.05, 0.15, ... for 0.1.

    A last cell that sticks out of the room has its centre clamped onto the wall.
    """
    res = sc.channel_resolution_m if resolution_m is None else resolution_m
    xs = (np.arange(axis_cells(sc.room_length_m, res)) + 0.5) * res
    ys = (np.arange(axis_cells(sc.room_width_m, res)) + 0.5) * res
    return np.minimum(xs, sc.room_length_m), np.minimum(ys, sc.room_width_m)


def clamp_to_room(sc: Scenario, xy) -> np.ndarray:
    """(N, 2) float copy of ``xy`` with every position clamped into the room."""
    xy = np.array(xy, dtype=float).reshape(-1, 2)
    xy[:, 0] = np.clip(xy[:, 0], 0.0, sc.room_length_m)
    xy[:, 1] = np.clip(xy[:, 1], 0.0, sc.room_width_m)
    return xy


def nearest_cells(xy, room_size_m: tuple, resolution_m: float, n_cells: tuple):
    """Map cell ``(ix (N,), iy (N,))`` holding each (N, 2) position, clamped into the room.

    Args:
        xy: (N, 2) positions, metres.
        room_size_m: ``(length, width)`` of the room, metres.
        resolution_m: cell side, metres.
        n_cells: ``(nx, ny)`` cells along x and y.
    """
    # maximum/minimum rather than np.clip: the engine calls this every step, and np.clip
    # costs several times more on small arrays
    inside = np.minimum(np.maximum(np.asarray(xy, dtype=float).reshape(-1, 2), 0.0),
                        room_size_m)
    cells = np.floor(inside / resolution_m).astype(np.int64)  # >= 0
    np.minimum(cells, (n_cells[0] - 1, n_cells[1] - 1), out=cells)
    return cells[:, 0], cells[:, 1]


def cell_indices(sc: Scenario, xy, resolution_m: float = None):
    """Nearest map cell ``(ix (N,), iy (N,))`` of each position (clamped into the room)."""
    res = sc.channel_resolution_m if resolution_m is None else resolution_m
    n_cells = (axis_cells(sc.room_length_m, res), axis_cells(sc.room_width_m, res))
    return nearest_cells(xy, (sc.room_length_m, sc.room_width_m), res, n_cells)


def ue_points(sc: Scenario, xy) -> np.ndarray:
    """(N, 3) photodiode positions: the clamped (x, y) at the UE height."""
    xy = clamp_to_room(sc, xy)
    return np.column_stack([xy, np.full(len(xy), float(sc.ue_height_m))])


def _wall_axis(length_m: float, mesh_m: float) -> np.ndarray:
    """Centres of the wall cells along one wall edge (equal cells covering the whole edge)."""
    n = max(1, int(round(length_m / mesh_m)))
    return (np.arange(n) + 0.5) * (length_m / n)


def wall_cells(sc: Scenario):
    """The four walls meshed into reflecting cells (floor and ceiling do not reflect).

    Returns:
        ``(points, normals, areas)``: (W, 3) cell centres in metres, (W, 3) unit normals
        pointing into the room, and (W,) cell areas in square metres. Walls are ordered
        x = 0, y = 0, x = L, y = W.
    """
    L, W, H = sc.room_length_m, sc.room_width_m, sc.room_height_m
    zs = _wall_axis(H, sc.wall_mesh_m)
    dz = H / len(zs)
    parts = []
    for fixed_axis, fixed_value, run_length, inward in (
            (0, 0.0, W, 1.0), (1, 0.0, L, 1.0), (0, L, W, -1.0), (1, W, L, -1.0)):
        runs = _wall_axis(run_length, sc.wall_mesh_m)
        run_grid, z_grid = np.meshgrid(runs, zs, indexing='ij')
        pts = np.empty((run_grid.size, 3))
        pts[:, fixed_axis] = fixed_value
        pts[:, 1 - fixed_axis] = run_grid.ravel()
        pts[:, 2] = z_grid.ravel()
        normal = np.zeros(3)
        normal[fixed_axis] = inward
        area = (run_length / len(runs)) * dz
        parts.append((pts, np.tile(normal, (len(pts), 1)), np.full(len(pts), area)))
    points, normals, areas = (np.concatenate(p) for p in zip(*parts))
    return points, normals, areas
