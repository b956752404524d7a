"""The gap-decomposition replay: engine-exact schedules and oracle labels against brute force."""

import dataclasses

import numpy as np
import pytest

from hlwnet_ros.engine.run_config import RunConfig
from hlwnet_ros.engine.simulation import run_trial
from hlwnet_ros.errors import ConfigError
from hlwnet_ros.experiments import gap_replay as replay
from hlwnet_ros.experiments.runner import ensure_policies, limit_threads
from hlwnet_ros.network.allocation import ue_throughput
from hlwnet_ros.scenario import PRESETS

SC = PRESETS['ji2024']


@pytest.fixture(scope='module')
def recorded():
    from hlwnet_ros.learning.atcnn_inference import AtcnnModel
    ensure_policies()
    limit_threads()
    cfg = RunConfig(policy='atcnn', interval_s=0.01, ues=20, speed_mps=5.0, duration_s=1.5,
                    scenario=SC)
    return cfg, replay.record_trace(cfg, 4, AtcnnModel.load(None, SC))


def test_fixed_intervals_replay_the_engine_exactly(recorded):
    cfg, trace = recorded
    for steps in (1, 7, 45):
        engine = run_trial(cfg.replace(interval_s=steps * 0.01), 4).throughput_mbps
        schedule = replay.fixed_schedule(trace.n_run, trace.n_ues, steps)
        hosts = schedule.hosts(trace.atcnn, trace.n_run)
        assert replay.network_mbps(trace, hosts) == engine


@pytest.mark.parametrize('criterion', ['paper', 'ji2024'])
def test_the_msnn_schedule_replays_ms_atcnn_exactly(recorded, criterion):
    from hlwnet_ros.physics.geometry import ap_positions, ap_types
    from hlwnet_ros.policies.ms_atcnn import _load_msnn
    cfg, trace = recorded
    engine = run_trial(RunConfig(policy='ms-atcnn', ues=cfg.ues, speed_mps=cfg.speed_mps,
                                 duration_s=cfg.duration_s, scenario=SC,
                                 policy_options={'msnn_criterion': criterion}), 4)
    schedule, predicted = replay.msnn_schedule(trace, _load_msnn(criterion, None, SC),
                                               ap_positions(SC)[:, :2], ap_types(SC))
    assert replay.network_mbps(trace, schedule.hosts(trace.atcnn, trace.n_run)) == \
        engine.throughput_mbps
    assert schedule.intervals.size == engine.interval_count
    assert schedule.mean_interval_s(SC.step_s) == pytest.approx(engine.mean_update_interval_s)
    assert len(predicted) == schedule.intervals.size


def test_the_ideal_schedule_is_atcnn_every_step_and_gt_is_recorded(recorded):
    _, trace = recorded
    every = replay.label_schedule(np.ones((trace.n_run, trace.n_ues), np.int64))
    assert np.array_equal(every.hosts(trace.atcnn, trace.n_run), trace.atcnn[:trace.n_run])
    assert trace.gt.shape == trace.atcnn.shape and trace.gt[:trace.n_run].min() >= 0
    assert (trace.gt[trace.n_run:] == -1).all()  # GT is solved on the run's own steps only


def test_schedule_hosts_hold_each_update_until_the_next():
    series = np.arange(12).reshape(6, 2)  # host = 2 * step + ue
    schedule = replay.Schedule(np.array([0, 0, 2, 3]), np.array([0, 1, 0, 1]),
                               np.array([2, 3, 9, 9]))
    assert schedule.hosts(series, 6)[:, 0].tolist() == [0, 0, 4, 4, 4, 4]
    assert schedule.hosts(series, 6)[:, 1].tolist() == [1, 1, 1, 7, 7, 7]
    labels = np.array([[2, 1], [9, 1], [3, 1], [1, 1]])
    got = replay.label_schedule(labels)
    assert got.steps[got.ues == 0].tolist() == [0, 2] and got.intervals[0] == 2
    assert got.steps[got.ues == 1].tolist() == [0, 1, 2, 3]


def _random_trace(seed: int, n_run: int = 4, n: int = 5, a: int = 3,
                  lookahead: int = replay.LOOKAHEAD) -> replay.RunTrace:
    rng = np.random.default_rng(seed)
    s = n_run + lookahead
    # hosts that persist for a while and then switch, so labels fall inside the window
    switch = rng.integers(1, 120, size=n)
    first, second = rng.integers(0, a, size=n), rng.integers(0, a, size=n)
    atcnn = np.where(np.arange(s)[:, None] < switch, first, second)
    capacity = rng.uniform(20.0, 400.0, size=(s, n, a))
    capacity *= np.linspace(1.0, 0.3, s)[:, None, None] ** rng.uniform(0, 2, size=(1, n, a))
    return replay.RunTrace(capacity, np.zeros((s, n, a)), np.zeros((s, n, 2)),
                           np.zeros((s, n, 2)), rng.uniform(20.0, 200.0, size=n), atcnn,
                           None, n_run, 0.01)


def _brute_labels(trace, criterion, dg, w=replay.WINDOW):
    """The label of every (t0, k) from per-step allocations and explicit averages."""
    out = np.zeros((trace.n_run, trace.n_ues), np.int64)
    for t0 in range(trace.n_run):
        for k in range(trace.n_ues):
            held, ideal = [], []
            for s in range(t0, t0 + w + 1):
                assoc = trace.atcnn[s].copy()
                if criterion == 'paper':
                    assoc[k] = trace.atcnn[t0, k]
                else:
                    assoc = trace.atcnn[t0].copy()
                held.append(ue_throughput(assoc, trace.capacity[s], trace.rates, SC)[k])
                ideal.append(ue_throughput(trace.atcnn[s], trace.capacity[s], trace.rates,
                                           SC)[k])
            if criterion == 'ji2024':
                drops = [m for m in range(2, w + 1) if held[m] < (1 - dg) * held[0] - 1e-9]
                out[t0, k] = drops[0] - 1 if drops else w
            else:
                ok = [m for m in range(1, w + 1)
                      if np.mean(held[:m]) >= (1 - dg) * np.mean(ideal[:m]) * (1 - 1e-9)]
                out[t0, k] = max(ok)
    return out


@pytest.mark.parametrize('criterion', replay.ORACLE_CRITERIA)
def test_oracle_labels_match_a_brute_force_reference(criterion):
    trace = _random_trace(3)
    labels = replay.oracle_labels(trace, criterion, (0.0, 0.05))
    for dg, got in labels.items():
        assert np.array_equal(got, _brute_labels(trace, criterion, dg)), dg
        assert got.min() >= 1 and got.max() <= replay.WINDOW


@pytest.mark.parametrize('criterion', replay.ORACLE_CRITERIA)
def test_labels_of_every_window_come_from_one_pass(criterion):
    trace = _random_trace(4, n_run=3, lookahead=260)
    labels = replay.oracle_labels_windows(trace, criterion, (0.02,), (40, replay.WINDOW, 259))
    assert np.array_equal(labels[replay.WINDOW][0.02],
                          replay.oracle_labels(trace, criterion, (0.02,))[0.02])
    for w in (40, 259):
        assert np.array_equal(labels[w][0.02], _brute_labels(trace, criterion, 0.02, w)), w
    assert (labels[259][0.02] >= labels[replay.WINDOW][0.02]).all()
    with pytest.raises(ConfigError, match='recorded steps'):
        replay.oracle_labels_windows(trace, criterion, (0.02,), (260,))


def test_the_uncapped_window_is_the_run_s_length_and_at_least_the_cap():
    assert replay.uncapped_window(1000) == 1000
    assert replay.uncapped_window(10) == replay.WINDOW


def test_paper_oracle_labels_are_the_label_module_s_own():
    from hlwnet_ros.learning import msnn_labels
    trace = _random_trace(7, n_run=3)
    got = replay.oracle_labels(trace, 'paper', (0.05,))[0.05]
    for t0 in range(trace.n_run):
        span = slice(t0, t0 + replay.WINDOW)
        stale, ideal = msnn_labels.paper_arms(trace.capacity[span], trace.rates,
                                              trace.atcnn[span], np.arange(trace.n_ues))
        want = msnn_labels.paper_labels(stale, ideal) / 0.01
        assert got[t0].tolist() == np.rint(want).astype(int).tolist()


def test_oracle_labels_grow_with_the_tolerance():
    trace = _random_trace(5)
    for criterion in replay.ORACLE_CRITERIA:
        labels = replay.oracle_labels(trace, criterion, (0.01, 0.1))
        assert (labels[0.1] >= labels[0.01]).all(), criterion


def test_unreplayable_scenarios_and_criteria_are_refused():
    with pytest.raises(ConfigError, match='allocation'):
        replay.check_replayable(dataclasses.replace(SC, allocation='pf'))
    with pytest.raises(ConfigError, match='handover'):
        replay.check_replayable(dataclasses.replace(SC, handover_interruption=True))
    with pytest.raises(ConfigError, match='criterion'):
        replay.oracle_labels(_random_trace(0), 'nope', (0.05,))
