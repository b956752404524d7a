"""Time shares (equal and PF water-filling), throughput, satisfaction and handover kinds."""

from types import SimpleNamespace

import numpy as np
import pytest
from scipy.optimize import minimize

from hlwnet_ros.errors import ConfigError
from hlwnet_ros.network import allocation, handover
from hlwnet_ros.scenario import PRESETS

EQUAL = PRESETS['ji2024']
PF = EQUAL.replace(allocation='pf')


def _problem(rng, n_ues=12, n_aps=4):
    cap = rng.uniform(5.0, 400.0, (n_ues, n_aps))
    rates = rng.uniform(10.0, 500.0, n_ues)
    assoc = rng.integers(-1, n_aps, n_ues)
    return assoc, cap, rates


def test_equal_shares_are_one_over_the_load():
    assoc = np.array([0, 0, 2, -1, 0, 2])
    cap = np.full((6, 3), 90.0)
    rho = allocation.time_shares(assoc, cap, np.full(6, 10.0), EQUAL)
    np.testing.assert_allclose(rho, [1 / 3, 1 / 3, 1 / 2, 0.0, 1 / 3, 1 / 2])
    np.testing.assert_array_equal(allocation.ap_loads(assoc, 3), [3, 0, 2])


def test_throughput_is_capped_share_of_capacity_and_zero_when_unserved():
    assoc = np.array([1, 1, -1])
    cap = np.array([[0.0, 100.0], [0.0, 300.0], [50.0, 50.0]])
    rates = np.array([20.0, 500.0, 40.0])
    thr = allocation.ue_throughput(assoc, cap, rates, EQUAL)
    np.testing.assert_allclose(thr, [20.0, 150.0, 0.0])
    sat = allocation.satisfaction(assoc, cap, rates, EQUAL)
    np.testing.assert_allclose(sat, [1.0, 0.3, 0.0])
    assert allocation.mean_satisfaction(assoc, cap, rates, EQUAL) == pytest.approx(1.3 / 3)


@pytest.mark.parametrize('sc', [EQUAL, PF], ids=['equal', 'pf'])
def test_shares_per_ap_sum_to_at_most_one(sc):
    rng = np.random.default_rng(3)
    for _ in range(50):
        assoc, cap, rates = _problem(rng, n_ues=int(rng.integers(1, 30)))
        rho = allocation.time_shares(assoc, cap, rates, sc)
        assert np.all(rho >= 0.0) and np.all(rho[assoc < 0] == 0.0)
        per_ap = np.bincount(assoc[assoc >= 0], weights=rho[assoc >= 0], minlength=4)
        assert np.all(per_ap <= 1.0 + 1e-12)
        sat = allocation.satisfaction(assoc, cap, rates, sc)
        assert np.all((sat >= 0.0) & (sat <= 1.0 + 1e-12))


def _pf_by_scipy(cap, rates):
    """Maximise sum log(rho) over 0 < rho <= R/C, sum rho = 1 (the smooth equivalent)."""
    need = np.minimum(rates / cap, 1.0)
    res = minimize(lambda x: -np.sum(np.log(x)), np.full(need.size, 1e-3),
                   jac=lambda x: -1.0 / x, method='SLSQP',
                   bounds=[(1e-9, d) for d in need],
                   constraints={'type': 'eq', 'fun': lambda x: x.sum() - 1.0},
                   options={'maxiter': 1000, 'ftol': 1e-14})
    return res.x


def _capped_log_utility(rho, cap, rates):
    return np.sum(np.log(np.minimum(rho * cap, rates)))


@pytest.mark.parametrize('seed', range(8))
def test_pf_water_filling_matches_scipy(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 7))
    cap = rng.uniform(20.0, 400.0, n)
    rates = rng.uniform(10.0, 300.0, n)
    if rates.sum() / cap.sum() < 1.0 / n:
        rates *= 3.0  # keep the AP congested so the optimum is unique
    rho = allocation.pf_shares(np.zeros(n, dtype=int), cap, rates)
    if np.sum(rates / cap) > 1.0:
        np.testing.assert_allclose(rho, _pf_by_scipy(cap, rates), atol=1e-5)
        assert rho.sum() == pytest.approx(1.0)
    # the authors' own formulation (SLSQP on log min(rho C, R), start 1/(n+1)) is no better
    res = minimize(lambda x: -_capped_log_utility(np.maximum(x, 1e-12), cap, rates),
                   np.full(n, 1.0 / (n + 1)), method='SLSQP', bounds=[(0.0, 1.0)] * n,
                   constraints={'type': 'eq', 'fun': lambda x: x.sum() - 1.0},
                   options={'maxiter': 10000, 'ftol': 1e-10})
    assert _capped_log_utility(rho, cap, rates) >= -res.fun - 1e-6


def test_pf_has_one_common_share_for_uncapped_ues():
    cap = np.array([100.0, 100.0, 100.0, 100.0])
    rates = np.array([10.0, 20.0, 200.0, 300.0])  # needs 0.1, 0.2, 2, 3 of the AP
    rho = allocation.pf_shares(np.zeros(4, dtype=int), cap, rates)
    np.testing.assert_allclose(rho, [0.1, 0.2, 0.35, 0.35])


def test_pf_gives_exact_needs_when_every_ue_fits():
    cap = np.array([100.0, 200.0])
    rates = np.array([10.0, 20.0])
    rho = allocation.pf_shares(np.array([0, 0]), cap, rates)
    np.testing.assert_allclose(rho, [0.1, 0.1])
    np.testing.assert_allclose(allocation.satisfaction(np.array([0, 0]), cap[:, None], rates,
                                                       PF), [1.0, 1.0])


def test_pf_vectorised_equals_per_ap_solution():
    rng = np.random.default_rng(11)
    assoc, cap, rates = _problem(rng, n_ues=40, n_aps=5)
    host_cap = allocation.host_capacity(assoc, cap)
    rho = allocation.pf_shares(assoc, host_cap, rates)
    for ap in range(5):
        members = np.flatnonzero(assoc == ap)
        alone = allocation.pf_shares(np.zeros(members.size, dtype=int), host_cap[members],
                                     rates[members])
        np.testing.assert_allclose(rho[members], alone, rtol=1e-12)


def test_pf_never_below_equal_share_utility():
    rng = np.random.default_rng(5)
    for _ in range(30):
        assoc, cap, rates = _problem(rng, n_ues=20, n_aps=3)
        assoc = np.abs(assoc)
        util = {}
        for name, sc in (('equal', EQUAL), ('pf', PF)):
            thr = allocation.ue_throughput(assoc, cap, rates, sc)
            util[name] = np.sum(np.log(thr))
        assert util['pf'] >= util['equal'] - 1e-9


def test_zero_capacity_host_gets_a_share_but_no_throughput():
    assoc = np.array([0, 0])
    cap = np.array([[0.0], [100.0]])
    rates = np.array([50.0, 80.0])
    rho = allocation.time_shares(assoc, cap, rates, PF)
    assert np.all(np.isfinite(rho)) and rho.sum() == pytest.approx(1.0)
    assert allocation.ue_throughput(assoc, cap, rates, PF)[0] == 0.0


def test_unknown_allocation_is_a_config_error():
    sc = SimpleNamespace(allocation='max-min')
    with pytest.raises(ConfigError, match='allocation'):
        allocation.time_shares(np.array([0]), np.ones((1, 1)), np.ones(1), sc)


def test_empty_inputs():
    assoc = np.zeros(0, dtype=int)
    for sc in (EQUAL, PF):
        assert allocation.ue_throughput(assoc, np.zeros((0, 17)), np.zeros(0), sc).shape == (0,)


@pytest.mark.parametrize('old, new, kind', [
    (-1, 3, None), (3, 3, None), (16, 16, None), (3, -1, None),
    (0, 15, 'hho'), (15, 0, 'hho'), (2, 16, 'vho'), (16, 7, 'vho'),
])
def test_classify(old, new, kind):
    assert handover.classify(old, new, EQUAL) == kind


def test_count_handovers_agrees_with_classify():
    rng = np.random.default_rng(0)
    old = rng.integers(-1, 17, 500)
    new = rng.integers(-1, 17, 500)
    kinds = [handover.classify(o, n, EQUAL) for o, n in zip(old, new)]
    assert handover.count_handovers(old, new, EQUAL) == (kinds.count('hho'), kinds.count('vho'))
    assert handover.count_handovers(old, old, EQUAL) == (0, 0)
    assert handover.count_handovers(np.full(5, -1), new[:5].clip(0), EQUAL) == (0, 0)


def test_all_served_fast_path_equals_the_general_formula():
    rng = np.random.default_rng(8)
    assoc, cap, rates = _problem(rng, n_ues=60, n_aps=17)
    assoc = np.abs(assoc)
    expected = np.minimum(allocation.equal_shares(assoc, 17)
                          * allocation.host_capacity(assoc, cap), rates)
    np.testing.assert_allclose(allocation.ue_throughput(assoc, cap, rates, EQUAL), expected,
                               rtol=1e-14)
