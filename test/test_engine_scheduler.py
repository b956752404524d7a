"""The engine's schedule, runtime lag, association and condition information, step by step.

A tiny analytic channel and scripted policies (defined here) make every expectation exact.
"""

import numpy as np
import pytest

from hlwnet_ros.engine.association import Association
from hlwnet_ros.engine.observation import ObservationBuilder
from hlwnet_ros.engine.run_config import RunConfig
from hlwnet_ros.engine.scheduler import lag_steps, round_steps, Scheduler
from hlwnet_ros.engine.simulation import TrialRunner
from hlwnet_ros.engine.world import WorldState
from hlwnet_ros.physics.geometry import ap_positions
from hlwnet_ros.policies.base import Decision, Policy, PolicyContext
from hlwnet_ros.scenario import PRESETS

SC = PRESETS['ji2024']
WIFI = SC.wifi_index


class FakeChannel:
    """SINR falling 12 dB per metre from each LiFi AP, WiFi a constant 15 dB."""

    def __init__(self, sc):
        self.aps = ap_positions(sc)[:, :2]
        self.sc = sc

    def sinr_db(self, xy):
        dist = np.linalg.norm(np.asarray(xy)[:, None, :] - self.aps[None], axis=2)
        sinr = 60.0 - 12.0 * dist
        sinr[:, self.sc.wifi_index] = 15.0
        return np.clip(sinr, self.sc.sinr_min_db, self.sc.sinr_max_db)


class AllWifi(Policy):
    """Network-centric: everyone to WiFi; the authors' runtime is 50 ms."""

    name = 'all-wifi'
    summary = 'test policy'
    schedule = 'network'

    def decide(self, obs, ues):
        return Decision(hosts=np.full(len(ues), self.scenario.wifi_index))

    def ji2024_runtime_s(self, n_ues):
        return 0.05


class Recorder(Policy):
    """User-centric: keeps the host, UE j's next interval is (j + 1) * 30 ms."""

    name = 'recorder'
    summary = 'test policy'
    schedule = 'user'

    def __init__(self, ctx):
        super().__init__(ctx)
        self.calls = []

    def decide(self, obs, ues):
        self.calls.append((obs, np.array(ues)))
        return Decision(hosts=obs.association[ues], next_interval_s=0.03 * (ues + 1.0))


def _runner(policy_cls, **cfg_changes):
    cfg = RunConfig(policy='sss', interval_s=0.1, ues=6, duration_s=1.0, **cfg_changes)
    ctx = PolicyContext(scenario=cfg.scenario, n_ues=cfg.ues, rng=np.random.default_rng(0))
    return TrialRunner(cfg, seed=3, trace=True, channel=FakeChannel(cfg.scenario),
                       policy=policy_cls(ctx))


def test_round_and_lag_steps():
    assert round_steps(0.44, 0.01) == 44
    assert round_steps(0.4427, 0.01) == 44
    assert round_steps(1.014, 0.01) == 101
    assert lag_steps(0.0, 0.01) == 0
    assert lag_steps(0.02, 0.01) == 2
    assert lag_steps(0.000042, 0.01) == 1
    assert lag_steps(0.451, 0.01) == 46


def test_network_schedule_every_interval_from_step_zero():
    sched = Scheduler('network', 4, 0.01, interval_steps=44)
    due = [n for n in range(200) if len(sched.due(n))]
    assert due == [0, 44, 88, 132, 176]
    assert list(sched.due(0)) == [0, 1, 2, 3]


def test_user_schedule_rounds_and_floors_at_one_step():
    sched = Scheduler('user', 3, 0.01)
    assert list(sched.due(0)) == [0, 1, 2]
    steps = sched.reschedule(0, np.array([0, 1, 2]), np.array([0.001, 0.254, 0.03]))
    assert list(steps) == [1, 25, 3]
    assert list(sched.due(1)) == [0]
    assert list(sched.due(3)) == [0, 2]
    assert list(sched.due(25)) == [0, 1, 2]
    with pytest.raises(ValueError):
        sched.reschedule(1, np.array([0]), None)


def test_lag_queue_lands_oldest_first():
    sched = Scheduler('user', 3, 0.01)
    assert sched.submit(0, np.array([0]), np.array([5]), 0.025) == 3
    assert sched.submit(1, np.array([0]), np.array([7]), 0.015) == 3
    assert sched.landing(2) == []
    landed = sched.landing(3)
    assert [int(h[0]) for _, h in landed] == [5, 7]
    assert sched.pending == 0


def test_association_counts_and_interrupts():
    sc = SC.replace(handover_interruption=True)
    assoc = Association(sc, np.array([0, 1, 2]))
    assert assoc.apply(0, np.array([0, 1, 2]), np.array([0, 1, 2])) == (0, 0)
    assert assoc.apply(10, np.array([0, 1, 2]), np.array([4, WIFI, 2])) == (1, 1)
    assert list(assoc.interrupted(29)) == [True, True, False]
    assert list(assoc.interrupted(30)) == [False, True, False]
    assert list(assoc.interrupted(60)) == [False, False, False]
    with pytest.raises(ValueError):
        assoc.apply(11, np.array([0]), np.array([SC.n_aps]))


def test_ideal_lag_first_decision_is_the_initial_association():
    runner = _runner(AllWifi)
    result = runner.run()
    assert np.all(result.trace['association'] == WIFI)
    assert result.hho == result.vho == 0
    assert result.lb_executions_per_ue == 10.0  # steps 0, 10, ..., 90
    assert result.mean_update_interval_s == pytest.approx(0.1)


def test_ji2024_lag_holds_sss_until_the_decision_lands():
    runner = _runner(AllWifi, runtime_lag='ji2024')
    sss = np.argmax(runner.world.sinr_db, axis=1)
    result = runner.run()
    hosts = result.trace['association']
    assert np.all(hosts[:5] == sss)
    assert np.all(hosts[5:] == WIFI)
    assert result.vho == np.count_nonzero(sss != WIFI)
    # every step counts: the SSS steps are in the mean
    assert result.throughput_mbps == pytest.approx(result.trace['throughput_mbps'].sum(1).mean())


def test_interruption_zeroes_throughput_after_a_vertical_handover():
    runner = _runner(AllWifi, runtime_lag='ji2024',
                     scenario=SC.replace(handover_interruption=True))
    sss = np.argmax(runner.world.sinr_db, axis=1)
    thr = runner.run().trace['throughput_mbps']
    moved = sss != WIFI
    assert moved.any()
    assert np.all(thr[5:55, moved] == 0.0)
    assert np.all(thr[55:, moved] > 0.0)
    assert np.all(thr[:5, moved] > 0.0)


def test_user_schedule_and_last_reported_rows():
    runner = _runner(Recorder, condition_info='last-reported')
    result = runner.run()
    calls = runner.policy.calls
    # UE j decides every 3 (j + 1) steps: 100 steps -> ceil(100 / (3 (j + 1))) decisions
    expected = sum(-(-100 // (3 * (j + 1))) for j in range(6))
    assert result.lb_executions_per_ue == pytest.approx(expected / 6)
    obs, ues = next((o, u) for o, u in calls if o.step == 6)
    assert list(ues) == [0, 1]
    positions = result.trace['positions']
    np.testing.assert_array_equal(obs.positions[0], positions[6, 0])
    np.testing.assert_array_equal(obs.positions[2], positions[0, 2])  # UE 2 reported at 0
    np.testing.assert_array_equal(obs.positions[5], positions[0, 5])


def test_oracle_rows_are_current():
    runner = _runner(Recorder)
    result = runner.run()
    obs, _ = next((o, u) for o, u in runner.policy.calls if o.step == 6)
    np.testing.assert_array_equal(obs.positions, result.trace['positions'][6])


def test_observation_builder_copies():
    state = WorldState(0, 0.0, np.zeros((2, 2)), np.zeros((2, 2)), np.zeros((2, 17)),
                       np.ones((2, 17)), np.ones(2))
    obs = ObservationBuilder('oracle').build(state, np.array([0, 1]), np.array([0]))
    obs.positions[:] = 9.0
    assert np.all(state.positions == 0.0)


def test_measured_lag_is_at_least_one_step():
    runner = _runner(AllWifi, runtime_lag='measured')
    sss = np.argmax(runner.world.sinr_db, axis=1)
    result = runner.run()
    hosts = result.trace['association']
    lag = lag_steps(result.decision_runtimes_s[0], SC.step_s)
    assert lag >= 1
    assert np.all(hosts[:lag] == sss)
    assert np.all(hosts[lag] == WIFI)


def test_runner_refuses_steps_after_the_end():
    runner = _runner(AllWifi)
    runner.run()
    with pytest.raises(RuntimeError):
        runner.step()
