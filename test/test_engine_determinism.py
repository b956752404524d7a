"""Same seed and config give the same run; the traces do not depend on the policy."""

import numpy as np
import pytest

from hlwnet_ros.engine.run_config import RunConfig
from hlwnet_ros.engine.simulation import run_trial
from hlwnet_ros.engine.trials import run_trials, simulate

#: Keys that hold wall-clock measurements, the only things allowed to differ.
TIMED = ('decision_runtime_s',)


def _cfg(**changes):
    base = dict(policy='gt', interval_s=0.2, ues=20, speed_mps=3.0, duration_s=2.0)
    base.update(changes)
    return RunConfig(**base)


def _untimed(scalars: dict) -> dict:
    return {k: v for k, v in scalars.items() if k not in TIMED}


def _same_trial(a, b):
    assert _untimed(a.scalars()) == _untimed(b.scalars())
    np.testing.assert_array_equal(a.per_ue_throughput_mbps, b.per_ue_throughput_mbps)
    for key in a.trace:
        np.testing.assert_array_equal(a.trace[key], b.trace[key])


@pytest.mark.parametrize('seed', [0, 1, 12345])
def test_same_seed_same_trial(seed):
    cfg = _cfg()
    _same_trial(run_trial(cfg, seed, trace=True), run_trial(cfg, seed, trace=True))


@pytest.mark.parametrize('seed', [0, 3])
@pytest.mark.parametrize('mobility', ['rwp', 'gauss-markov', 'random-walk'])
def test_traces_do_not_depend_on_the_policy(seed, mobility):
    gt = run_trial(_cfg(mobility=mobility), seed, trace=True).trace
    sss = run_trial(_cfg(mobility=mobility, policy='sss'), seed, trace=True).trace
    np.testing.assert_array_equal(gt['positions'], sss['positions'])
    np.testing.assert_array_equal(gt['rates_mbps'], sss['rates_mbps'])
    assert not np.array_equal(gt['association'], sss['association'])


def test_different_seeds_differ():
    a = run_trial(_cfg(), 0, trace=True).trace
    b = run_trial(_cfg(), 1, trace=True).trace
    assert not np.array_equal(a['positions'], b['positions'])


def test_pool_equals_serial():
    cfg = _cfg(trials=3, seed=4, duration_s=1.0)
    serial = run_trials(cfg, trace=True, workers=1)
    pooled = run_trials(cfg, trace=True, workers=2)
    assert [r.seed for r in pooled] == [4, 5, 6]
    for a, b in zip(serial, pooled):
        _same_trial(a, b)


def test_simulate_json_is_reproducible():
    cfg = _cfg(trials=2, duration_s=1.0)
    a, b = simulate(cfg, workers=1), simulate(cfg, workers=1)
    a_trials, b_trials = a.pop('trials'), b.pop('trials')
    assert _untimed(a) == _untimed(b)
    assert [_untimed(t) for t in a_trials] == [_untimed(t) for t in b_trials]


def test_network_policy_last_reported_equals_oracle():
    oracle = run_trial(_cfg(), 2, trace=True)
    reported = run_trial(_cfg(condition_info='last-reported'), 2, trace=True)
    _same_trial(oracle, reported)


def test_lag_changes_the_outcome_but_not_the_world():
    ideal = run_trial(_cfg(), 2, trace=True)
    lagged = run_trial(_cfg(runtime_lag='ji2024'), 2, trace=True)
    np.testing.assert_array_equal(ideal.trace['positions'], lagged.trace['positions'])
    assert not np.array_equal(ideal.trace['association'], lagged.trace['association'])
