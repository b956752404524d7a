"""MSNN label criteria (MODEL.md §8.2) on hand-made traces with known answers."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from hlwnet_ros.learning import msnn_labels
from hlwnet_ros.network.allocation import ue_throughput
from hlwnet_ros.scenario import PRESETS

S = 200  # grid points: T = 0.01 .. 2.00 s


def _flat(value=100.0, n=S):
    return np.full((1, n), value)


# --- paper criterion: interval averages --------------------------------------------------
def test_paper_equal_arms_give_the_cap():
    assert msnn_labels.paper_labels(_flat(), _flat()).tolist() == [2.0]


def test_paper_outage_from_step_m0():
    # Stale throughput 100 until step 50, then 0; ideal 100 throughout. The average over M
    # steps is 100 * 50 / M >= 95 while M <= 52.6, so T* = 0.52 s (M = 52).
    stale = _flat()
    stale[:, 50:] = 0.0
    for rule in ('max', 'first'):
        assert msnn_labels.paper_labels(stale, _flat(), rule=rule).tolist() == [0.52]


def test_paper_max_and_first_differ_on_a_recovering_dip():
    # Two 80 Mbps steps right after t0: the average is below 95 % for M = 2..7 and
    # back above from M = 8 on (100 M - 40 >= 95 M).
    stale = _flat()
    stale[:, 1:3] = 80.0
    assert msnn_labels.paper_labels(stale, _flat(), rule='max').tolist() == [2.0]
    assert msnn_labels.paper_labels(stale, _flat(), rule='first').tolist() == [0.01]


def test_paper_compares_against_the_ideal_average_not_t0():
    # Both arms fall by half at step 10: the ideal falls too, so nothing is lost.
    stale, ideal = _flat(), _flat()
    stale[:, 10:] = 50.0
    ideal[:, 10:] = 50.0
    assert msnn_labels.paper_labels(stale, ideal).tolist() == [2.0]
    # The stale arm falls to 0 at step 100 while the ideal arm rises to 200: for M > 100,
    # 10000 >= 0.95 (10000 + 200 (M - 100)) holds up to M = 102.
    stale, ideal = _flat(), _flat()
    stale[:, 100:] = 0.0
    ideal[:, 100:] = 200.0
    m = np.arange(1, S + 1)
    avg_stale = np.minimum(m, 100) * 100.0 / m
    avg_ideal = (np.minimum(m, 100) * 100.0 + np.maximum(m - 100, 0) * 200.0) / m
    expected = m[avg_stale >= 0.95 * avg_ideal].max() * 0.01
    assert msnn_labels.paper_labels(stale, ideal).tolist() == [pytest.approx(expected)]
    assert expected == pytest.approx(1.02)


def test_paper_degradation_parameter():
    stale = _flat()
    stale[:, 50:] = 0.0  # 100 * 50 / M >= 90 while M <= 55.5
    assert msnn_labels.paper_labels(stale, _flat(), degradation=0.10).tolist() == [0.55]


def test_paper_rejects_mismatched_arms():
    with pytest.raises(ValueError):
        msnn_labels.paper_labels(np.ones((2, 5)), np.ones((2, 6)))


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(1.0, 200.0), min_size=S, max_size=S),
       st.lists(st.floats(1.0, 200.0), min_size=S, max_size=S),
       st.floats(0.1, 0.99), st.sampled_from(['max', 'first']))
def test_paper_labels_are_on_the_grid_and_monotone(stale, ideal, shrink, rule):
    stale, ideal = np.array([stale]), np.array([ideal])
    label = msnn_labels.paper_labels(stale, ideal, rule=rule)[0]
    assert 0.01 <= label <= 2.0
    assert abs(label * 100 - round(label * 100)) < 1e-6
    # A uniformly worse stale arm can only shorten the label.
    assert msnn_labels.paper_labels(shrink * stale, ideal, rule=rule)[0] <= label
    # A stale arm at least as good as the ideal one everywhere gets the cap.
    assert msnn_labels.paper_labels(np.maximum(stale, ideal), ideal, rule=rule)[0] == 2.0


# --- ji2024 criterion: instantaneous, everyone held --------------------------------------
def test_ji2024_authors_example():
    # MODEL.md §8.2: Ideal 76.32, first value < 72.50 at T = 0.63 -> label 0.62.
    held = np.full((1, S + 1), 76.32)
    held[0, 63] = 72.0
    assert msnn_labels.ji2024_labels(held).tolist() == [0.62]


def test_ji2024_edge_cases():
    held = np.full((4, S + 1), 100.0)
    held[0, 1] = 10.0          # a drop at 10 ms only: the search starts at 20 ms
    held[1, 2] = 94.9          # first checked point fails -> 0.01
    held[2, S] = 94.9          # fails at the very last point -> 1.99
    held[3, 5:] = 95.0         # exactly 95 % is allowed
    assert msnn_labels.ji2024_labels(held).tolist() == [2.0, 0.01, 1.99, 2.0]


def test_ji2024_instantaneous_not_averaged():
    # One bad step at 1.00 s ends the interval even though the average stays high.
    held = np.full((1, S + 1), 100.0)
    held[0, 100] = 50.0
    assert msnn_labels.ji2024_labels(held).tolist() == [0.99]


# --- arms from an ideal association ------------------------------------------------------
def test_paper_arms_hand_made():
    # Two APs, two UEs. UE 0 sits on AP 0 at t0, its ideal host is AP 1 from step 1 on,
    # where UE 1 also is. Capacities: every link 100 Mbps, rates 1000 (never capped).
    cap = np.full((3, 2, 2), 100.0)
    hosts = np.array([[0, 1], [1, 1], [1, 1]])
    stale, ideal = msnn_labels.paper_arms(cap, np.array([1000.0, 1000.0]), hosts,
                                          np.array([0, 1]))
    # UE 0: ideal = alone on AP 0, then sharing AP 1; stale = alone on AP 0 throughout.
    assert ideal[0].tolist() == [100.0, 50.0, 50.0]
    assert stale[0].tolist() == [100.0, 100.0, 100.0]
    # UE 1 never moves: both arms share AP 1 with UE 0 from step 1.
    assert ideal[1].tolist() == [100.0, 50.0, 50.0]
    assert stale[1].tolist() == ideal[1].tolist()


@pytest.mark.parametrize('seed', [0, 1, 2])
def test_paper_arms_match_the_allocation_module(seed):
    sc = PRESETS['ji2024']
    rng = np.random.default_rng(seed)
    n_steps, n_ues, n_aps = 6, 12, sc.n_aps
    cap = rng.uniform(0.0, 400.0, (n_steps, n_ues, n_aps))
    rates = rng.uniform(10.0, 500.0, n_ues)
    hosts = rng.integers(0, n_aps, (n_steps, n_ues))
    targets = np.arange(n_ues)
    fast = msnn_labels.paper_arms(cap, rates, hosts, targets)

    def thr(assoc, c, r):
        return ue_throughput(assoc, c, r, sc)

    slow = msnn_labels.paper_arms_general(cap, rates, hosts, targets, thr)
    np.testing.assert_allclose(fast[0], slow[0], rtol=1e-12)
    np.testing.assert_allclose(fast[1], slow[1], rtol=1e-12)


def test_held_throughput_freezes_the_association():
    sc = PRESETS['ji2024']
    cap = np.full((3, 2, sc.n_aps), 100.0)
    cap[2, 0, 0] = 40.0
    held = msnn_labels.held_throughput(cap, np.array([500.0, 500.0]), np.array([0, 0]),
                                       lambda a, c, r: ue_throughput(a, c, r, sc))
    assert held.tolist() == [[50.0, 50.0, 20.0], [50.0, 50.0, 50.0]]
