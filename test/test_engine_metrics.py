"""Metric definitions: network throughput, satisfaction, handovers, LB executions, JSON."""

import numpy as np
import pytest

from hlwnet_ros.engine.metrics import Metrics, runtime_summary, TrialResult
from hlwnet_ros.engine.run_config import RunConfig
from hlwnet_ros.engine.simulation import TrialRunner
from hlwnet_ros.engine.trials import ci95_half_width, summarize
from hlwnet_ros.network.allocation import ue_throughput
from hlwnet_ros.physics.capacity import capacity_mbps
from hlwnet_ros.policies.base import PolicyContext
from hlwnet_ros.policies.registry import make_policy
from test_engine_scheduler import FakeChannel

JSON_KEYS = {
    'throughput_mbps', 'throughput_ci95_mbps', 'per_ue_throughput_mbps', 'satisfaction',
    'handovers', 'handovers_per_ue_per_s', 'lb_executions_per_ue',
    'lb_executions_per_ue_per_s', 'mean_update_interval_s', 'decision_runtime_s', 'trials',
    'config'}


def _metrics():
    rates = np.array([10.0, 100.0])
    m = Metrics(n_ues=2, n_steps=4, step_s=0.5, rates_mbps=rates, trace=True)
    for step, thr in enumerate([[10, 50], [10, 100], [5, 0], [0, 50]]):
        m.record_step(step, np.array(thr, dtype=float), np.array([0, 16]), np.zeros((2, 2)))
    m.record_handovers(1, 2)
    m.record_decision(2, 0.001, np.array([2, 2]))
    m.record_decision(1, 0.003, np.array([3]))
    return m.result(seed=5)


def test_trial_metrics_by_hand():
    r = _metrics()
    assert r.throughput_mbps == pytest.approx((60 + 110 + 5 + 50) / 4)
    np.testing.assert_allclose(r.per_ue_throughput_mbps, [25 / 4, 200 / 4])
    assert r.satisfaction == pytest.approx(np.mean([1, .5, 1, 1, .5, 0, 0, .5]))
    assert (r.hho, r.vho, r.handovers) == (1, 2, 3)
    assert r.handovers_per_ue_per_s == pytest.approx(3 / (2 * 2.0))
    assert r.lb_executions_per_ue == pytest.approx(1.5)
    assert r.lb_executions_per_ue_per_s == pytest.approx(1.5 / 2.0)
    assert r.mean_update_interval_s == pytest.approx(7 * 0.5 / 3)
    assert runtime_summary(r.decision_runtimes_s)['median'] == pytest.approx(0.002)
    assert r.trace['association'].shape == (4, 2)
    assert r.scalars()['handovers'] == {'hho': 1, 'vho': 2, 'total': 3}


def test_ci95_half_width():
    assert ci95_half_width([5.0]) is None
    assert ci95_half_width([1.0, 2.0, 3.0]) == pytest.approx(4.302653 / np.sqrt(3), rel=1e-5)
    assert ci95_half_width([4.0, 4.0]) == 0.0


def test_summary_means_and_pooled_intervals():
    a = _metrics()
    b = TrialResult(seed=6, throughput_mbps=100.0, per_ue_throughput_mbps=np.array([1.0, 3.0]),
                    satisfaction=0.5, hho=3, vho=0, handovers_per_ue_per_s=0.75,
                    lb_executions_per_ue=1.0, lb_executions_per_ue_per_s=0.25,
                    mean_update_interval_s=1.0, interval_sum_s=1.0, interval_count=1,
                    decision_runtimes_s=np.array([0.002]))
    cfg = RunConfig(policy='sss', interval_s=1.0, ues=2, trials=2, seed=5)
    out = summarize(cfg, [a, b])
    assert set(out) == JSON_KEYS
    assert out['throughput_mbps'] == pytest.approx((a.throughput_mbps + 100.0) / 2)
    assert out['per_ue_throughput_mbps'] == pytest.approx([(6.25 + 1) / 2, (50 + 3) / 2])
    assert out['handovers'] == {'hho': 2.0, 'vho': 1.0, 'total': 3.0}
    assert out['mean_update_interval_s'] == pytest.approx((3.5 + 1.0) / 4)
    assert out['decision_runtime_s']['median'] == pytest.approx(0.002)
    assert [t['seed'] for t in out['trials']] == [5, 6]
    assert out['config']['seeds'] == [5, 6]
    assert out['config']['scenario']['name'] == 'ji2024'
    assert out['config']['physics_hash'] == cfg.scenario.physics_hash()
    assert out['config']['version']['package']


@pytest.mark.parametrize('allocation', ['equal', 'pf'])
def test_recorded_throughput_is_the_allocation_of_the_association_in_effect(allocation):
    cfg = RunConfig(policy='sss', interval_s=0.2, ues=8, duration_s=0.5)
    cfg = cfg.replace(scenario=cfg.scenario.replace(allocation=allocation))
    channel = FakeChannel(cfg.scenario)
    ctx = PolicyContext(scenario=cfg.scenario, n_ues=cfg.ues, rng=np.random.default_rng(1),
                        interval_s=cfg.interval_s)
    runner = TrialRunner(cfg, seed=2, trace=True, channel=channel,
                         policy=make_policy('sss', ctx))
    result = runner.run()
    trace = result.trace
    for step in (0, 17, 49):
        capacity = capacity_mbps(channel.sinr_db(trace['positions'][step]), cfg.scenario)
        expected = ue_throughput(trace['association'][step], capacity, trace['rates_mbps'],
                                 cfg.scenario)
        np.testing.assert_allclose(trace['throughput_mbps'][step], expected, rtol=0, atol=1e-12)
    assert result.throughput_mbps == pytest.approx(trace['throughput_mbps'].sum(axis=1).mean())
