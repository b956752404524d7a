"""GT: same decisions as the numpy baseline, never below SSS, converges, seeded, guarded."""

import numpy as np
import pytest

from hlwnet_ros.errors import ConfigError
from hlwnet_ros.network.allocation import mean_satisfaction
from hlwnet_ros.physics.capacity import capacity_mbps
from hlwnet_ros.physics.channel import make_channel
from hlwnet_ros.policies import game_theory_reference as ref
from hlwnet_ros.policies.base import Observation, PolicyContext
from hlwnet_ros.policies.game_theory import (
    GtPolicy, ji2024_gt_runtime_s, solve_gt, solve_gt_detailed)
from hlwnet_ros.policies.sss import sss_hosts
from hlwnet_ros.scenario import PRESETS
from hlwnet_ros.traffic import draw_rates

SC = PRESETS['ji2024']
POOL_SIZE = 400


@pytest.fixture(scope='module')
def pool():
    """Exact ji2024 SINR at a pool of uniform positions; snapshots sample UEs from it."""
    xy = np.random.default_rng(99).uniform(0.0, 10.0, (POOL_SIZE, 2))
    return make_channel(SC, mode='exact').sinr_db(xy)


def _snapshot(pool, n_ues, rng):
    sinr = pool[rng.choice(POOL_SIZE, n_ues, replace=False)]
    return capacity_mbps(sinr, SC), sinr, draw_rates(SC, n_ues, rng)


def _both(cap, sinr, rates, seed, **kw):
    fast = solve_gt_detailed(cap, sinr, rates, np.random.default_rng(seed), **kw)
    slow = ref.solve_gt_reference_detailed(cap, sinr, rates, np.random.default_rng(seed), **kw)
    return fast, slow


@pytest.mark.parametrize('seed', range(6))
@pytest.mark.parametrize('n_ues, n_candidates', [(10, 5), (30, 5), (60, 5), (25, 17)])
def test_same_decisions_as_the_reference(pool, seed, n_ues, n_candidates):
    rng = np.random.default_rng([seed, n_ues])
    cap, sinr, rates = _snapshot(pool, n_ues, rng)
    fast, slow = _both(cap, sinr, rates, seed, n_candidates=n_candidates)
    np.testing.assert_array_equal(fast.assoc, slow.assoc)
    assert (fast.passes, fast.mutations, fast.moves, fast.stop) == \
        (slow.passes, slow.mutations, slow.moves, slow.stop)
    assert fast.mean_satisfaction == pytest.approx(slow.mean_satisfaction, abs=1e-12)


def test_random_stream_consumed_identically(pool):
    cap, sinr, rates = _snapshot(pool, 40, np.random.default_rng(1))
    rng_fast, rng_slow = np.random.default_rng(7), np.random.default_rng(7)
    solve_gt(cap, sinr, rates, rng_fast)
    ref.solve_gt_reference(cap, sinr, rates, rng_slow)
    assert rng_fast.random() == rng_slow.random()


def test_never_below_sss_over_100_snapshots_and_converges(pool):
    rng = np.random.default_rng(2024)
    gains = []
    for k in range(100):
        n_ues = int(rng.integers(10, 101))
        cap, sinr, rates = _snapshot(pool, n_ues, rng)
        result = solve_gt_detailed(cap, sinr, rates, np.random.default_rng(k),
                                   n_candidates=SC.gt_candidates)
        sss = mean_satisfaction(sss_hosts(sinr), cap, rates, SC)
        gt = mean_satisfaction(result.assoc, cap, rates, SC)
        assert gt >= sss - 1e-12
        assert gt == pytest.approx(result.mean_satisfaction, abs=1e-12)
        assert result.stop in ('nash', 'target') and result.passes < SC.gt_max_rounds
        gains.append(gt - sss)
    assert np.mean(gains) > 0.2  # GT balances load far better than SSS (WiFi overload)


@pytest.mark.parametrize('seed', [0, 1, 2])
def test_deterministic_by_seed(pool, seed):
    cap, sinr, rates = _snapshot(pool, 50, np.random.default_rng(seed))
    first = solve_gt(cap, sinr, rates, np.random.default_rng(seed))
    again = solve_gt(cap, sinr, rates, np.random.default_rng(seed))
    np.testing.assert_array_equal(first, again)


def test_different_seeds_explore_differently(pool):
    cap, sinr, rates = _snapshot(pool, 60, np.random.default_rng(5))
    results = {tuple(solve_gt(cap, sinr, rates, np.random.default_rng(s))) for s in range(8)}
    assert len(results) > 1


def test_all_equal_satisfaction_stops_instead_of_looping():
    # three UEs, each alone on its own AP at satisfaction 0.5: no UE can mutate (the
    # authors' loop would never end)
    sinr = np.full((3, 3), -20.0)
    sinr[np.arange(3), np.arange(3)] = 10.0
    cap = np.where(sinr > 0, 50.0, 0.1)
    rates = np.full(3, 100.0)
    for solver in (solve_gt_detailed, ref.solve_gt_reference_detailed):
        result = solver(cap, sinr, rates, np.random.default_rng(0))
        assert result.stop == 'no-mutation' and result.passes == 1
        np.testing.assert_array_equal(result.assoc, [0, 1, 2])


def test_max_rounds_and_target_stop_rules(pool):
    cap, sinr, rates = _snapshot(pool, 80, np.random.default_rng(3))
    fast, slow = _both(cap, sinr, rates, 3, max_rounds=1)
    assert fast.stop == slow.stop == 'max-rounds' and fast.passes == 1
    np.testing.assert_array_equal(fast.assoc, slow.assoc)
    fast, slow = _both(cap, sinr, rates, 3, target_satisfaction=0.0)
    assert fast.stop == slow.stop == 'target' and fast.passes == 1


def test_candidates_are_clamped_and_ordered(pool):
    cap, sinr, rates = _snapshot(pool, 20, np.random.default_rng(4))
    all_aps = solve_gt(cap, sinr, rates, np.random.default_rng(0), n_candidates=17)
    clamped = solve_gt(cap, sinr, rates, np.random.default_rng(0), n_candidates=99)
    np.testing.assert_array_equal(all_aps, clamped)
    cands = ref.candidate_aps(np.array([[1.0, 3.0, 3.0, -2.0]]), 3)
    np.testing.assert_array_equal(cands, [[1, 2, 0]])
    # with one candidate a UE can only stay on its strongest AP
    only_sss = solve_gt(cap, sinr, rates, np.random.default_rng(0), n_candidates=1)
    np.testing.assert_array_equal(only_sss, sss_hosts(sinr))


@pytest.mark.parametrize('kwargs, match', [
    ({'n_candidates': 0}, 'gt_candidates'),
    ({'max_rounds': 0}, 'gt_max_rounds'),
    ({'target_satisfaction': 1.5}, 'gt_target_satisfaction'),
])
def test_bad_parameters_are_config_errors(kwargs, match):
    sinr = np.zeros((2, 3))
    with pytest.raises(ConfigError, match=match):
        solve_gt(np.ones((2, 3)), sinr, np.ones(2), np.random.default_rng(0), **kwargs)


def test_bad_inputs_are_config_errors():
    rng = np.random.default_rng(0)
    with pytest.raises(ConfigError, match='shape'):
        solve_gt(np.ones((2, 3)), np.ones((2, 4)), np.ones(2), rng)
    with pytest.raises(ConfigError, match='> 0'):
        solve_gt(np.ones((2, 3)), np.ones((2, 3)), np.array([1.0, 0.0]), rng)
    assert solve_gt(np.ones((0, 3)), np.ones((0, 3)), np.ones(0), rng).shape == (0,)


def test_gt_policy_decides_for_the_asked_ues(pool):
    cap, sinr, rates = _snapshot(pool, 30, np.random.default_rng(6))
    obs = Observation(step=0, time_s=0.0, sinr_db=sinr, capacity_mbps=cap, rates_mbps=rates,
                      association=sss_hosts(sinr), positions=np.zeros((30, 2)),
                      velocities=np.zeros((30, 2)))
    policy = GtPolicy(PolicyContext(scenario=SC, n_ues=30, rng=np.random.default_rng(8),
                                    interval_s=0.5))
    ues = np.array([4, 0, 29])
    decision = policy.decide(obs, ues)
    expected = solve_gt(cap, sinr, rates, np.random.default_rng(8), n_candidates=5)
    np.testing.assert_array_equal(decision.hosts, expected[ues])
    assert decision.info['gt_stop'] in ref.STOP_REASONS and decision.info['gt_passes'] >= 1


@pytest.mark.parametrize('n_ues, seconds', [
    (10, 0.0151), (50, 0.451), (100, 1.958), (55, (0.451 + 0.636) / 2), (5, 0.0151),
    (110, 1.958 + (1.958 - 1.456)),
])
def test_ji2024_runtime_interpolates_the_authors_table(n_ues, seconds):
    assert ji2024_gt_runtime_s(n_ues) == pytest.approx(seconds)
    policy = GtPolicy(PolicyContext(scenario=SC, n_ues=n_ues, rng=np.random.default_rng(0)))
    assert policy.ji2024_runtime_s(n_ues) == pytest.approx(seconds)
