"""Tests of the data-rate requirement draw (MODEL.md §4)."""

import math

import numpy as np
import pytest
from scipy import integrate, stats

from hlwnet_ros.errors import ConfigError
from hlwnet_ros.scenario import Scenario
from hlwnet_ros.traffic import draw_rates

SC = Scenario()


def _clipped_mean(sc):
    """E[clip(X, a, b)] = a + integral_a^b P(X > x) dx for the scenario's Gamma X."""
    law = stats.gamma(sc.rate_shape, scale=sc.rate_mean_mbps / sc.rate_shape)
    tail, _ = integrate.quad(law.sf, sc.rate_min_mbps, sc.rate_max_mbps)
    return sc.rate_min_mbps + tail


def test_rates_lie_in_the_clip_range():
    rates = draw_rates(SC, 5000, np.random.default_rng(0))
    assert rates.shape == (5000,) and rates.dtype == np.float64
    assert rates.min() == SC.rate_min_mbps == 10.0
    assert rates.max() == SC.rate_max_mbps == 500.0


@pytest.mark.parametrize('sc', [SC, SC.replace(rate_shape=2.0, rate_mean_mbps=50.0)])
def test_clipped_mean_matches_the_gamma_law(sc):
    rates = draw_rates(sc, 200000, np.random.default_rng(1))
    assert abs(rates.mean() - _clipped_mean(sc)) < 0.01 * _clipped_mean(sc)


def test_default_clipped_mean_and_clip_masses():
    # Exponential(mean 100) clipped to [10, 500]: 10 + 100 (e^-0.1 - e^-5) = 99.8 Mbps.
    assert _clipped_mean(SC) == pytest.approx(10 + 100 * (math.exp(-0.1) - math.exp(-5)))
    rates = draw_rates(SC, 200000, np.random.default_rng(2))
    assert np.mean(rates == 10.0) == pytest.approx(1 - math.exp(-0.1), abs=0.003)
    assert np.mean(rates == 500.0) == pytest.approx(math.exp(-5), abs=0.001)


@pytest.mark.parametrize('seed', [0, 7, 2024])
def test_same_seed_same_rates(seed):
    a = draw_rates(SC, 100, np.random.default_rng(seed))
    np.testing.assert_array_equal(a, draw_rates(SC, 100, np.random.default_rng(seed)))
    assert not np.array_equal(a, draw_rates(SC, 100, np.random.default_rng(seed + 1)))


def test_zero_ues_give_no_rates():
    assert draw_rates(SC, 0, np.random.default_rng(0)).shape == (0,)


@pytest.mark.parametrize('n', [-1, 2.5, '10', True])
def test_bad_ue_count_is_a_config_error(n):
    with pytest.raises(ConfigError, match='--ues'):
        draw_rates(SC, n, np.random.default_rng(0))
