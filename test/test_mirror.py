"""The ATCNN mirror mapping and normalisation (MODEL.md §6.2-6.3)."""

import numpy as np
import pytest

from hlwnet_ros.errors import ConfigError
from hlwnet_ros.learning import mirror


def _snapshot(n, seed=0, n_aps=17):
    rng = np.random.default_rng(seed)
    return rng.uniform(-20, 70, (n, n_aps)), rng.uniform(10, 500, n)


def _raw_rates(x):
    """Undo the rate normalisation of mirrored inputs."""
    return 10.0 ** (x[..., -1] * np.log10(mirror.RATE_MAX_MBPS))


@pytest.mark.parametrize('n', [2, 3, 10, 34, 50, 99, 100])
def test_shape_target_first_and_condition_order(n):
    sinr, rates = _snapshot(n)
    target = n // 2
    x = mirror.mirror_input(sinr, rates, target)
    assert x.shape == (mirror.N_SLOTS, 18) and x.dtype == np.float32
    np.testing.assert_allclose(x[0, :17], (sinr[target] + 20) / 80, atol=1e-6)
    users = mirror.slot_users(n, target)
    others = [u for u in range(n) if u != target]
    assert users[0] == target
    assert list(users[1:n]) == others  # the other UEs in index order after the target
    assert list(users[1:]) == [others[k % (n - 1)] for k in range(mirror.N_SLOTS - 1)]


@pytest.mark.parametrize('n', [2, 3, 7, 12, 51, 100])
def test_rate_splitting_keeps_total_demand(n):
    sinr, rates = _snapshot(n, seed=n)
    target = n - 1
    x = mirror.mirror_input(sinr, rates, target)
    cond_total = _raw_rates(x[1:]).sum()
    assert cond_total == pytest.approx(rates.sum() - rates[target], rel=1e-4)
    assert _raw_rates(x[0]) == pytest.approx(rates[target], rel=1e-5)
    q, r = divmod(mirror.N_SLOTS - 1, n - 1)
    div = mirror.rate_divisors(n)
    assert div[0] == 1.0
    assert np.all(div[1:1 + r] == q + 1) and np.all(div[1 + r:n] == q)


def test_two_ues_fill_every_condition_slot_with_the_other():
    sinr, rates = _snapshot(2)
    x = mirror.mirror_input(sinr, rates, 1)
    assert np.all(mirror.slot_users(2, 1)[1:] == 0)
    np.testing.assert_allclose(_raw_rates(x[1:]), rates[0] / 99, rtol=1e-5)


def test_hundred_ues_copy_every_ue_once_undivided():
    sinr, rates = _snapshot(100)
    x = mirror.mirror_input(sinr, rates, 0)
    np.testing.assert_allclose(_raw_rates(x[1:]), rates[1:], rtol=1e-5)
    np.testing.assert_allclose(x[1:, :17], mirror.normalise_snr(sinr[1:]), rtol=1e-6)


def test_small_slot_count_example():
    # N = 3, M = 10: condition UEs [0, 2], q = 4, r = 1 -> UE 0 split 5 ways, UE 2 four ways.
    assert list(mirror.slot_users(3, 1, n_slots=10)) == [1, 0, 2, 0, 2, 0, 2, 0, 2, 0]
    assert list(mirror.rate_divisors(3, n_slots=10)) == [1, 5, 4, 5, 4, 5, 4, 5, 4, 5]


def test_normalisation_constants():
    np.testing.assert_allclose(mirror.normalise_snr([-20.0, 60.0, 70.0]), [0, 1, 1.125])
    np.testing.assert_allclose(mirror.normalise_rate([1000.0, 10.0, 1.0]), [1, 1 / 3, 0],
                               atol=1e-7)


@pytest.mark.parametrize('n', [1, 0, 101])
def test_out_of_range_ue_counts_are_config_errors(n):
    with pytest.raises(ConfigError, match='ues'):
        mirror.slot_users(n, 0)


@pytest.mark.parametrize('seed', [0, 1])
def test_batched_tables_equal_single_mapping(seed):
    rng = np.random.default_rng(seed)
    sizes = rng.integers(2, 101, 6)
    parts = [_snapshot(int(n), seed=k) for k, n in enumerate(sizes)]
    sinr = np.concatenate([p[0] for p in parts])
    rates = np.concatenate([p[1] for p in parts])
    offsets = np.cumsum(sizes) - sizes
    picks = [(k, int(rng.integers(0, sizes[k]))) for k in range(len(sizes))]
    which = [k for k, _ in picks]
    x = mirror.slot_tables().build(mirror.normalise_snr(sinr), rates, offsets[which],
                                   sizes[which], [t for _, t in picks])
    for row, (k, t) in zip(x, picks):
        np.testing.assert_array_equal(row, mirror.mirror_input(*parts[k], t))
    all_x = mirror.mirror_all(*parts[0])
    assert all_x.shape == (sizes[0], mirror.N_SLOTS, 18)
    np.testing.assert_array_equal(all_x[-1], mirror.mirror_input(*parts[0], sizes[0] - 1))


@pytest.mark.parametrize('seed', [0, 1])
def test_condition_shuffle_keeps_target_users_and_mirror_structure(seed):
    tables = mirror.slot_tables()
    n = np.array([2, 3, 40, 100, 57])
    rows, _ = tables.gather_index(np.array([0, 10, 20, 100, 300]), n, np.array([1, 0, 39, 50, 3]))
    shuffled = mirror.shuffle_conditions(rows, n, np.random.default_rng(seed))
    for b, count in enumerate(n):
        assert shuffled[b, 0] == rows[b, 0]
        assert sorted(shuffled[b, 1:count]) == sorted(rows[b, 1:count])
        k = np.arange(mirror.N_SLOTS - 1)
        assert np.array_equal(shuffled[b, 1 + k], shuffled[b, 1 + k % (count - 1)])
    assert not np.array_equal(shuffled, rows)
    again = mirror.shuffle_conditions(rows, n, np.random.default_rng(seed))
    assert np.array_equal(again, shuffled)
