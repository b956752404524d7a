"""The Monte Carlo runner: pool, serial and Dask give the same numbers; the trial cache."""

import json

import numpy as np
import pytest

from hlwnet_ros.engine.run_config import RunConfig
from hlwnet_ros.errors import ConfigError
from hlwnet_ros.experiments import outputs
from hlwnet_ros.experiments.cache import TrialCache, trial_key
from hlwnet_ros.experiments.paper_numbers import Claim
from hlwnet_ros.experiments.runner import (Point, Runner, ensure_policies, in_series_order,
                                           mean_intervals)

SHORT_S = 0.3


def _points(seed: int, trials: int = 3) -> list:
    gt = RunConfig(policy='gt', interval_s=0.1, ues=12, speed_mps=3.0, duration_s=SHORT_S,
                   seed=seed, trials=trials)
    sss = gt.replace(policy='sss-ttt', interval_s=None)
    return [Point('GT', 3, gt), Point('SSS', 3, sss)]


def _numbers(results) -> list:
    return [[(r['seed'], r['throughput_mbps'], r['hho'], r['vho'], r['interval_count'])
             for r in res.records] for res in results]


@pytest.mark.parametrize('seed', [0, 7])
def test_pool_and_serial_give_the_same_numbers(seed):
    serial = Runner(workers=1).run(_points(seed))
    pooled = Runner(workers=2).run(_points(seed))
    assert _numbers(serial) == _numbers(pooled)
    assert [r['seed'] for r in serial[0].records] == [seed, seed + 1, seed + 2]


def test_dask_local_cluster_gives_the_same_numbers():
    distributed = pytest.importorskip('distributed')
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  host='127.0.0.1', protocol='tcp',
                                  dashboard_address=None) as cluster:
        assert cluster.scheduler_address.startswith('tcp://127.0.0.1:')
        dask = Runner(scheduler=cluster.scheduler_address).run(_points(3))
    assert _numbers(dask) == _numbers(Runner(workers=1).run(_points(3)))


def test_cache_answers_a_rerun_and_resumes_an_interrupted_one(tmp_path):
    cache = TrialCache(tmp_path)
    partial = Runner(workers=1, cache=cache)
    partial.run(_points(0, trials=1))          # "interrupted" after the first seed
    assert partial.trials_run == 2
    resumed = Runner(workers=1, cache=TrialCache(tmp_path))
    full = resumed.run(_points(0, trials=3))
    assert resumed.trials_run == 4 and resumed.cache.hits == 2
    again = Runner(workers=1, cache=TrialCache(tmp_path))
    assert _numbers(again.run(_points(0, trials=3))) == _numbers(full)
    assert again.trials_run == 0


def test_identical_trials_run_once():
    runner = Runner(workers=1)
    gt = _points(0, trials=2)[0]
    results = runner.run([gt, Point('GT again', 4, gt.cfg)])
    assert runner.trials_run == 2
    assert _numbers(results[:1]) == _numbers(results[1:])


def test_trial_key_follows_config_seed_and_options():
    cfg = _points(0)[0].cfg
    assert trial_key(cfg, 0) == trial_key(cfg.replace(seed=5, trials=9), 0)
    assert trial_key(cfg, 0) != trial_key(cfg, 1)
    assert trial_key(cfg, 0) != trial_key(cfg.replace(ues=13), 0)
    assert trial_key(cfg, 0) != trial_key(cfg.replace(runtime_lag='ji2024'), 0)


def test_torn_or_foreign_cache_files_are_ignored(tmp_path):
    cache = TrialCache(tmp_path)
    cache.put('ab' * 32, {'x': 1})
    assert cache.get('ab' * 32) == {'x': 1, '_key': 'ab' * 32}
    path = tmp_path / 'ab' / f'{"ab" * 32}.json'
    path.write_text('{"x": 1')                  # torn write
    assert cache.get('ab' * 32) is None
    path.write_text(json.dumps({'x': 1, '_key': 'other'}))
    assert cache.get('ab' * 32) is None


def test_bad_flags_raise_config_error():
    with pytest.raises(ConfigError, match='--workers'):
        Runner(workers=0)
    with pytest.raises(ConfigError, match='--scheduler'):
        Runner(scheduler='localhost:8786')


def test_extra_policies_are_registered():
    from hlwnet_ros.policies.registry import POLICIES
    ensure_policies()
    assert {'atcnn', 'ms-atcnn', 'atcnn-lr', 'rnn-atcnn'} <= set(POLICIES)


def test_series_intervals_and_order():
    results = Runner(workers=1).run(_points(0, trials=2))
    results = in_series_order(results, ('SSS', 'GT'))
    assert [r.point.series for r in results] == ['SSS', 'GT']
    assert mean_intervals(results, 'GT', 0.01) == {3: pytest.approx(0.1)}
    series = outputs.series_from_results(results)
    assert series['GT']['x'] == [3] and series['GT']['n'] == [2]
    values = [r['throughput_mbps'] for r in results[1].records]
    assert series['GT']['y'][0] == pytest.approx(np.mean(values))
    assert series['GT']['ci95'][0] > 0


def test_claims_and_written_files(tmp_path):
    series = {'A': {'x': [1, 2], 'y': [10.0, 30.0], 'ci95': [1.0, 1.0]},
              'B': {'x': [1, 2], 'y': [5.0, 20.0], 'ci95': [1.0, 1.0]}}
    at_two = outputs.evaluate_claim(Claim('A/B at 2', 1.0, 'A', 2, 'B', gate=('>=', 1.4)),
                                    series)
    assert at_two['ours'] == pytest.approx(1.5) and at_two['passed'] is True
    lowest = outputs.evaluate_claim(Claim('min A/B', 2.0, 'A', None, 'B'), series)
    assert lowest['ours'] == pytest.approx(1.5) and lowest['ratio'] == pytest.approx(0.75)
    doc = outputs.document('demo', 'a demo', {'trials': 2}, series,
                           {'A': {'x': [2], 'y': [25.0]}}, [at_two, lowest])
    paths = outputs.write_all(tmp_path, doc, outputs.PlotSpec('demo', 'x', 'y'))
    assert [p.name for p in paths] == ['demo.json', 'demo.csv', 'demo.png', 'demo.md']
    back = json.loads(paths[0].read_text())
    assert set(back) >= {'series', 'paper', 'config'}
    assert back['series']['A'] == {'x': [1, 2], 'y': [10.0, 30.0], 'ci95': [1.0, 1.0]}
    assert '| A | 2 | 30.0 | 1.0 | 25.0 | 1.200 |' in paths[3].read_text()
    assert paths[2].stat().st_size > 1000


def test_experiment_options_reach_only_the_learned_policies():
    from hlwnet_ros.experiments.runner import ExperimentConfig
    cfg = ExperimentConfig(trials=2, policy_options={'msnn_models': '/elsewhere'})
    learned = cfg.run_config('ms-atcnn', policy_options={'msnn_criterion': 'ji2024'})
    assert learned.policy_options == {'msnn_models': '/elsewhere', 'msnn_criterion': 'ji2024'}
    assert cfg.run_config('gt', interval_s=0.5).policy_options == {}
    assert cfg.run_config('atcnn', interval_s=0.5).policy_options == {}  # msnn_* not its
    both = ExperimentConfig(policy_options={'atcnn_model': 'a.npz', 'rnn_carry_hidden': False})
    assert both.run_config('atcnn-lr').policy_options == {'atcnn_model': 'a.npz'}
    assert both.run_config('rnn-atcnn').policy_options == {'atcnn_model': 'a.npz',
                                                           'rnn_carry_hidden': False}
    assert ExperimentConfig(handover_cost=True).load_scenario().handover_interruption
