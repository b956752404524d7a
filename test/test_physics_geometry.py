"""AP layout in the paper's numbering, AP types, map grids, cell lookup and wall cells."""

import numpy as np
import pytest

from hlwnet_ros.physics import geometry
from hlwnet_ros.scenario import PRESETS

JI = PRESETS['ji2024']


def test_lifi_aps_are_row_major_along_x_from_the_corner():
    pos = geometry.ap_positions(JI)
    assert pos.shape == (17, 3)
    # paper AP k -> index k - 1
    np.testing.assert_allclose(pos[0], [1.25, 1.25, 3.0])
    np.testing.assert_allclose(pos[1], [3.75, 1.25, 3.0])
    np.testing.assert_allclose(pos[3], [8.75, 1.25, 3.0])
    np.testing.assert_allclose(pos[4], [1.25, 3.75, 3.0])
    np.testing.assert_allclose(pos[15], [8.75, 8.75, 3.0])
    np.testing.assert_allclose(pos[16], [5.0, 5.0, 0.5])
    assert JI.wifi_index == 16


def test_lifi_grid_is_centred_for_other_sizes():
    sc = JI.replace(room_length_m=12.0, room_width_m=8.0, lifi_grid=3, lifi_spacing_m=2.0)
    pos = geometry.lifi_positions(sc)
    np.testing.assert_allclose(pos[:, :2].mean(axis=0), [6.0, 4.0])
    np.testing.assert_allclose(pos[0, :2], [4.0, 2.0])
    np.testing.assert_allclose(pos[1, :2], [6.0, 2.0])


def test_ap_types_match_the_paper():
    types = geometry.ap_types(JI)
    paper = {k + 1: int(t) for k, t in enumerate(types)}
    assert {k for k, t in paper.items() if t == 1} == {6, 7, 10, 11}
    assert {k for k, t in paper.items() if t == 2} == {2, 3, 5, 8, 9, 12, 14, 15}
    assert {k for k, t in paper.items() if t == 3} == {1, 4, 13, 16}
    assert {k for k, t in paper.items() if t == 4} == {17}
    assert types.dtype.kind == 'i'


def test_ap_types_of_a_three_by_three_grid():
    sc = JI.replace(lifi_grid=3)
    assert geometry.ap_types(sc).tolist() == [3, 2, 3, 2, 1, 2, 3, 2, 3, 4]


def test_is_lifi_marks_all_but_the_wifi_ap():
    flags = geometry.is_lifi(JI)
    assert flags.tolist() == [True] * 16 + [False]


def test_grid_centres_are_cell_centres():
    xs, ys = geometry.grid_centres(JI)
    assert len(xs) == len(ys) == 100
    np.testing.assert_allclose(xs[:3], [0.05, 0.15, 0.25])
    np.testing.assert_allclose(xs[-1], 9.95)


def test_grid_with_a_resolution_that_does_not_divide_the_room():
    xs, _ = geometry.grid_centres(JI, 0.3)
    assert len(xs) == 34
    assert xs[-1] == pytest.approx(10.0)  # clamped onto the wall


def test_cell_indices_pick_the_nearest_centre_and_clamp():
    xy = np.array([[0.0, 0.0], [0.149, 0.151], [9.999, 10.0], [-3.0, 42.0], [5.01, 4.99]])
    ix, iy = geometry.cell_indices(JI, xy)
    assert ix.tolist() == [0, 1, 99, 0, 50]
    assert iy.tolist() == [0, 1, 99, 99, 49]


def test_clamp_to_room_does_not_modify_the_input():
    xy = np.array([[-1.0, 11.0]])
    out = geometry.clamp_to_room(JI, xy)
    assert out.tolist() == [[0.0, 10.0]]
    assert xy.tolist() == [[-1.0, 11.0]]


def test_wall_cells_cover_the_four_walls():
    pts, normals, areas = geometry.wall_cells(JI)
    assert len(pts) == 4 * 100 * 30
    assert areas.sum() == pytest.approx(4 * 10.0 * 3.0)
    np.testing.assert_allclose(areas, 0.01)
    on_wall = ((np.isclose(pts[:, 0], 0) | np.isclose(pts[:, 0], 10))
               | (np.isclose(pts[:, 1], 0) | np.isclose(pts[:, 1], 10)))
    assert on_wall.all()
    # unit normals pointing into the room: a small step along them stays inside
    np.testing.assert_allclose(np.linalg.norm(normals, axis=1), 1.0)
    inside = pts[:, :2] + 0.01 * normals[:, :2]
    assert ((inside > 0) & (inside < 10)).all()
    assert pts[:, 2].min() == pytest.approx(0.05) and pts[:, 2].max() == pytest.approx(2.95)
