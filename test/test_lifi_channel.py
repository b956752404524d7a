"""LiFi channel: Lambertian LoS closed forms, wall reflections, symmetries, interference."""

import math

import numpy as np
import pytest

from hlwnet_ros.physics import geometry, interference
from hlwnet_ros.physics.lifi_channel import LifiGainModel, concentrator_gain, lambertian_order
from hlwnet_ros.scenario import PRESETS

JI = PRESETS['ji2024']


@pytest.fixture(scope='module')
def model():
    return LifiGainModel(JI)


def _floor(xy):
    xy = np.atleast_2d(np.asarray(xy, dtype=float))
    return np.column_stack([xy, np.zeros(len(xy))])


def _brute_force_nlos(sc, ap, ue):
    """The authors' per-cell first-bounce sum for one AP and one UE, written out directly."""
    cells, normals, areas = geometry.wall_cells(sc)
    m = lambertian_order(sc.led_semi_angle_deg)
    d1 = np.linalg.norm(cells - ap, axis=1)
    d2 = np.linalg.norm(cells - ue, axis=1)
    cos_phi = (ap[2] - cells[:, 2]) / d1
    cos_psi = (cells[:, 2] - ue[2]) / d2
    if sc.nlos_cosines == 'x-difference':
        cos_alpha = np.abs(ap[0] - cells[:, 0]) / d1
        cos_beta = np.abs(ue[0] - cells[:, 0]) / d2
    else:
        cos_alpha = np.abs(np.sum((ap - cells) * normals, axis=1)) / d1
        cos_beta = np.abs(np.sum((ue - cells) * normals, axis=1)) / d2
    ok = ((np.arccos(cos_phi) <= math.radians(sc.led_semi_angle_deg) + 1e-12)
          & (np.arccos(cos_psi) <= math.radians(sc.pd_fov_deg) + 1e-12))
    h = ((m + 1) * sc.pd_area_m2 * sc.wall_reflectivity * areas * cos_phi ** m * cos_alpha
         * cos_beta * cos_psi * sc.concentrator_index ** 2
         / (2 * math.pi ** 2 * d1 ** 2 * d2 ** 2 * math.sin(math.radians(sc.pd_fov_deg)) ** 2))
    return float(np.sum(np.where(ok, h, 0.0)))


def test_lambertian_order_of_60_degrees_is_one():
    assert lambertian_order(60.0) == pytest.approx(1.0)
    assert lambertian_order(30.0) == pytest.approx(-math.log(2) / math.log(math.cos(math.pi / 6)))


def test_los_gain_under_an_ap_is_the_closed_form(model):
    h = 3.0  # vertical separation, m
    g = 1.5 ** 2 / math.sin(math.radians(80.0)) ** 2
    expected = 2 * 1e-4 * g / (2 * math.pi * h ** 2)  # (m+1) A g / (2 pi h^2), m = 1
    gain = model.los_gain(_floor([1.25, 1.25]))
    assert gain[0, 0] == pytest.approx(expected, rel=1e-12)
    assert concentrator_gain(JI) == pytest.approx(g)


def test_los_gain_off_axis_is_the_authors_expression(model):
    ue = np.array([2.0, 3.0, 0.0])
    d = np.linalg.norm(model.ap_xyz[0] - ue)
    # (m+1) A n^2 Z^(m+1) / (2 pi sin^2(FOV) d^(m+3)) with m = 1, Z = 3 (MODEL.md §2.1)
    expected = 2 * 1e-4 * 1.5 ** 2 * 3.0 ** 2 / (2 * math.pi * math.sin(math.radians(80)) ** 2
                                                 * d ** 4)
    assert model.los_gain(ue[None])[0, 0] == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize('angle_deg, fov_visible, semi_visible', [
    (30.0, True, True), (70.0, True, False), (85.0, False, False)])
def test_los_cutoff_fov_or_semi_angle(angle_deg, fov_visible, semi_visible):
    offset = 3.0 * math.tan(math.radians(angle_deg))
    ue = _floor([1.25 + offset / math.sqrt(2), 1.25 + offset / math.sqrt(2)])
    fov = LifiGainModel(JI.replace(los_cutoff='fov')).los_gain(ue)[0, 0]
    semi = LifiGainModel(JI.replace(los_cutoff='semi-angle')).los_gain(ue)[0, 0]
    assert (fov > 0) == fov_visible
    assert (semi > 0) == semi_visible
    if fov_visible and semi_visible:
        assert fov == pytest.approx(semi)


def test_los_decreases_away_from_the_ap(model):
    xs = np.linspace(1.25, 9.5, 40)
    gain = model.los_gain(_floor(np.column_stack([xs, np.full_like(xs, 1.25)])))[:, 0]
    visible = gain > 0
    assert np.all(np.diff(gain[visible]) < 0)


def test_nlos_is_below_los_under_every_ap(model):
    pos = geometry.lifi_positions(JI)
    ue = _floor(pos[:, :2])
    los, nlos = model.los_gain(ue), model.nlos_gain(ue)
    diag_los, diag_nlos = np.diag(los), np.diag(nlos)
    assert np.all(diag_nlos > 0)
    assert np.all(diag_nlos < diag_los)


@pytest.mark.parametrize('cosines', ['wall-normal', 'x-difference'])
@pytest.mark.parametrize('ue_xy', [(0.05, 0.05), (2.3, 7.9), (9.95, 4.45), (5.0, 5.0)])
def test_separable_nlos_equals_the_per_cell_sum(cosines, ue_xy):
    sc = JI.replace(nlos_cosines=cosines)
    model = LifiGainModel(sc)
    ue = _floor(ue_xy)
    ours = model.nlos_gain(ue)[0]
    for k in (0, 5, 14):
        ref = _brute_force_nlos(sc, model.ap_xyz[k], ue[0])
        assert ours[k] == pytest.approx(ref, rel=1e-9)


def test_cosine_variants_differ_only_on_the_y_walls():
    ue = _floor([2.0, 0.4])
    normal = LifiGainModel(JI.replace(nlos_cosines='wall-normal'))
    quirk = LifiGainModel(JI.replace(nlos_cosines='x-difference'))
    assert not np.allclose(normal.nlos_gain(ue), quirk.nlos_gain(ue))
    on_x_walls = np.isclose(normal.normals[:, 1], 0.0)
    np.testing.assert_allclose(normal.ap_to_cell[on_x_walls], quirk.ap_to_cell[on_x_walls])


def test_nlos_can_be_switched_off():
    model = LifiGainModel(JI.replace(lifi_nlos=False))
    ue = _floor([[1.0, 2.0], [7.0, 3.0]])
    assert np.all(model.nlos_gain(ue) == 0)
    np.testing.assert_array_equal(model.dc_gain(ue), model.los_gain(ue))


def test_gains_are_mirror_symmetric(model):
    rng = np.random.default_rng(3)
    xy = rng.uniform(0, 10, (25, 2))
    grid = np.arange(16).reshape(4, 4)  # [row (y), column (x)]
    mirror_x = grid[:, ::-1].ravel()
    mirror_y = grid[::-1, :].ravel()
    gain = model.dc_gain(_floor(xy))
    gx = model.dc_gain(_floor(np.column_stack([10 - xy[:, 0], xy[:, 1]])))
    gy = model.dc_gain(_floor(np.column_stack([xy[:, 0], 10 - xy[:, 1]])))
    np.testing.assert_allclose(gx[:, mirror_x], gain, rtol=1e-10)
    np.testing.assert_allclose(gy[:, mirror_y], gain, rtol=1e-10)


def test_four_colour_groups_are_the_authors_with_the_ap5_row_fixed():
    inter = interference.interferer_matrix(JI)
    rows = {k + 1: set((np.flatnonzero(inter[k]) + 1).tolist()) for k in range(16)}
    assert rows[1] == {7, 9, 15}
    assert rows[2] == {8, 10, 16}
    assert rows[5] == {3, 11, 13}
    assert rows[6] == {4, 12, 14}
    assert rows[16] == {2, 8, 10}
    assert all(len(r) == 3 for r in rows.values())
    assert np.array_equal(inter, inter.T) and not inter.diagonal().any()
    pos = geometry.lifi_positions(JI)
    k, i = np.nonzero(inter)
    assert np.linalg.norm(pos[k] - pos[i], axis=1).min() >= 5.0 - 1e-9


def test_interference_options():
    full = interference.interferer_matrix(JI.replace(lifi_interference='full'))
    none = interference.interferer_matrix(JI.replace(lifi_interference='none'))
    assert full.sum() == 16 * 15 and not full.diagonal().any()
    assert not none.any()


def test_sinr_without_interference_is_the_authors_snr(model):
    sc = JI.replace(lifi_interference='none')
    gain = model.dc_gain(_floor([3.0, 4.0]))
    snr = interference.lifi_sinr(sc, gain)
    expected = (0.53 * 3.0 * 0.8 * gain) ** 2 / (1e-21 * 20e6)
    np.testing.assert_allclose(snr, expected, rtol=1e-12)


def test_more_interference_means_lower_sinr(model):
    gain = model.dc_gain(_floor(np.random.default_rng(0).uniform(0, 10, (50, 2))))
    s = {mode: interference.lifi_sinr(JI.replace(lifi_interference=mode), gain)
         for mode in ('none', 'four-colour', 'full')}
    assert np.all(s['four-colour'] <= s['none'])
    assert np.all(s['full'] <= s['four-colour'])
