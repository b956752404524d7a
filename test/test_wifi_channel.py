"""WiFi channel: path-loss closed forms, frozen fading, SNR monotone in distance."""

import math

import numpy as np
import pytest

from hlwnet_ros.physics import wifi_channel
from hlwnet_ros.scenario import PRESETS

JI = PRESETS['ji2024']


def _fs(d):
    return 20 * math.log10(d) + 20 * math.log10(2.4e9) + 20 - 147.5


@pytest.mark.parametrize('d', [0.5, 1.0, 2.9, 3.0])
def test_path_loss_before_the_breakpoint(d):
    assert wifi_channel.path_loss_db(JI, np.array([d]))[0] == pytest.approx(_fs(d) + 3.0)


@pytest.mark.parametrize('d', [3.01, 5.0, 7.1])
def test_path_loss_beyond_the_breakpoint(d):
    expected = _fs(d) + 35 * math.log10(d / 3.0) + 5.0
    assert wifi_channel.path_loss_db(JI, np.array([d]))[0] == pytest.approx(expected)


def test_path_loss_grows_with_distance():
    d = np.linspace(0.5, 8.0, 300)
    assert np.all(np.diff(wifi_channel.path_loss_db(JI, d)) > 0)


def test_snr_without_fading_is_monotone_in_distance():
    sc = JI.replace(wifi_fading='none')
    r = np.linspace(0.0, 5.0, 200)
    ue = np.column_stack([5.0 + r, np.full_like(r, 5.0), np.zeros_like(r)])
    snr = wifi_channel.wifi_snr(sc, ue, np.zeros(len(r), dtype=complex))
    assert np.all(np.diff(snr) < 0)


def test_snr_closed_form_without_fading():
    sc = JI.replace(wifi_fading='none')
    ue = np.array([[9.0, 8.0, 0.0]])
    d = math.sqrt(16 + 9 + 0.25)  # beyond the 3 m breakpoint
    loss = _fs(d) + 35 * math.log10(d / 3.0) + 5.0
    # 20 dBm - loss - (-174 dBm/Hz + 10 log10(20 MHz))
    expected_db = 20.0 - loss - (-174.0 + 10 * math.log10(20e6))
    snr = wifi_channel.wifi_snr(sc, ue, np.zeros(1, dtype=complex))
    assert 10 * math.log10(snr[0]) == pytest.approx(expected_db)


def test_channel_power_of_the_ricean_and_rayleigh_parts():
    h = np.array([0.3 + 0.4j])
    far = wifi_channel.channel_power(JI, np.array([5.0]), h)
    assert far[0] == pytest.approx(0.25)  # K = 0: |h|^2
    near_d = 2.0
    theta = math.acos(0.5 / near_d)
    expected = abs(math.sqrt(0.5) * complex(math.cos(theta), math.sin(theta))
                   + math.sqrt(0.5) * h[0]) ** 2
    near = wifi_channel.channel_power(JI, np.array([near_d]), h)
    assert near[0] == pytest.approx(expected)


@pytest.mark.parametrize('seed', [0, 2024, 99])
def test_fading_field_is_deterministic_per_seed(seed):
    sc = JI.replace(wifi_fading_seed=seed)
    a, b = wifi_channel.fading_field(sc), wifi_channel.fading_field(sc)
    np.testing.assert_array_equal(a, b)
    other = wifi_channel.fading_field(sc.replace(wifi_fading_seed=seed + 1))
    assert not np.array_equal(a, other)


def test_uniform_fading_matches_the_authors_statistics():
    h = wifi_channel.fading_field(JI)
    assert h.shape == (100, 100)
    assert h.real.min() >= 0 and h.real.max() <= 1 / math.sqrt(2)
    assert h.imag.min() >= 0 and h.imag.max() <= 1 / math.sqrt(2)
    # E[(u1^2 + u2^2) / 2] = 1/3 for u ~ U(0, 1) (MODEL.md §2.2)
    assert np.mean(np.abs(h) ** 2) == pytest.approx(1 / 3, abs=0.01)


def test_rayleigh_and_no_fading():
    ray = wifi_channel.fading_field(JI.replace(wifi_fading='rayleigh'))
    assert ray.real.min() < 0
    assert np.mean(np.abs(ray) ** 2) == pytest.approx(1.0, abs=0.05)
    none = JI.replace(wifi_fading='none')
    assert not wifi_channel.fading_field(none).any()
    power = wifi_channel.channel_power(none, np.array([1.0, 6.0]), np.array([0.9j, 0.1]))
    np.testing.assert_array_equal(power, 1.0)


def test_fading_at_uses_the_cell_of_the_position():
    h = wifi_channel.fading_field(JI)
    got = wifi_channel.fading_at(JI, h, np.array([[0.01, 0.02], [3.33, 7.77], [12.0, -1.0]]))
    np.testing.assert_array_equal(got, [h[0, 0], h[33, 77], h[99, 0]])
