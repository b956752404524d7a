"""Capacity: the Shannon formula (the authors' code) and the paper's LiFi formula."""

import math

import numpy as np
import pytest

from hlwnet_ros.physics.capacity import capacity_mbps
from hlwnet_ros.scenario import PRESETS

JI, PAPER = PRESETS['ji2024'], PRESETS['paper']


def test_shannon_for_every_ap():
    sinr_db = np.array([[0.0] * 16 + [30.0]])
    cap = capacity_mbps(sinr_db, JI)
    np.testing.assert_allclose(cap[0, :16], 20.0)  # 20 MHz * log2(2)
    assert cap[0, 16] == pytest.approx(20.0 * math.log2(1 + 1000.0))


def test_paper_lifi_formula_and_shannon_wifi():
    sinr_db = np.full((1, 17), 20.0)
    cap = capacity_mbps(sinr_db, PAPER)
    lifi = 10.0 * math.log2(1 + math.e / (2 * math.pi) * 100.0)  # (B/2) log2(1 + e/2pi g)
    np.testing.assert_allclose(cap[0, :16], lifi)
    assert cap[0, 16] == pytest.approx(20.0 * math.log2(101.0))


def test_bandwidths_come_from_the_scenario():
    sc = JI.replace(lifi_bandwidth_hz=40e6, wifi_bandwidth_hz=50e6)
    cap = capacity_mbps(np.zeros((2, 17)), sc)
    np.testing.assert_allclose(cap[:, :16], 40.0)
    np.testing.assert_allclose(cap[:, 16], 50.0)


def test_paper_lifi_is_below_shannon_and_both_increase():
    sinr_db = np.linspace(-20, 70, 50)[:, None].repeat(17, axis=1)
    shannon, paper = capacity_mbps(sinr_db, JI), capacity_mbps(sinr_db, PAPER)
    assert np.all(paper[:, :16] < shannon[:, :16])
    np.testing.assert_allclose(paper[:, 16], shannon[:, 16])
    assert np.all(np.diff(shannon, axis=0) > 0) and np.all(np.diff(paper, axis=0) > 0)


def test_any_leading_shape_is_accepted():
    grid = np.random.default_rng(1).uniform(-20, 70, (4, 5, 17))
    cap = capacity_mbps(grid, JI)
    assert cap.shape == (4, 5, 17)
    np.testing.assert_allclose(cap[2, 3], capacity_mbps(grid[2, 3][None], JI)[0])


def test_wrong_number_of_columns_is_rejected():
    with pytest.raises(ValueError, match='17'):
        capacity_mbps(np.zeros((3, 16)), JI)
