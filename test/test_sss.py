"""SSS (argmax SINR) and SSS with the standard handover (hysteresis + time-to-trigger)."""

import numpy as np
import pytest

from hlwnet_ros.policies.base import Observation, PolicyContext
from hlwnet_ros.policies.sss import SssPolicy, sss_hosts
from hlwnet_ros.policies.sss_ttt import SssTttPolicy
from hlwnet_ros.scenario import PRESETS

SC = PRESETS['ji2024']  # TTT 160 ms, hysteresis 1 dB, step 10 ms


def _obs(step, sinr, assoc=None):
    sinr = np.asarray(sinr, dtype=float)
    n = sinr.shape[0]
    return Observation(step=step, time_s=step * SC.step_s, sinr_db=sinr,
                       capacity_mbps=20.0 * np.log2(1.0 + 10.0 ** (sinr / 10.0)),
                       rates_mbps=np.full(n, 100.0),
                       association=np.full(n, -1) if assoc is None else np.asarray(assoc),
                       positions=np.zeros((n, 2)), velocities=np.zeros((n, 2)))


def _ctx(n_ues, sc=SC):
    return PolicyContext(scenario=sc, n_ues=n_ues, rng=np.random.default_rng(0))


def _row(values):
    """One UE's SINR to 17 APs: -20 dB everywhere except the given {ap: dB}."""
    row = np.full(17, -20.0)
    for ap, db in values.items():
        row[ap] = db
    return row


def test_sss_picks_the_highest_sinr_with_ties_to_the_lower_index():
    sinr = np.array([_row({3: 10.0, 16: 9.0}), _row({5: 12.0, 7: 12.0}), _row({16: 30.0})])
    np.testing.assert_array_equal(sss_hosts(sinr), [3, 5, 16])
    policy = SssPolicy(_ctx(3))
    decision = policy.decide(_obs(0, sinr), np.array([2, 0]))
    np.testing.assert_array_equal(decision.hosts, [16, 3])
    assert policy.schedule == 'network' and decision.next_interval_s is None


def _run_ttt(policy, rows_per_step, ues=None):
    """Feed one SINR matrix per step; return the hosts chosen at every step, (steps, K)."""
    hosts = []
    for step, sinr in enumerate(rows_per_step):
        ues_now = np.arange(len(sinr)) if ues is None else ues
        decision = policy.decide(_obs(step, sinr), ues_now)
        np.testing.assert_allclose(decision.next_interval_s, SC.step_s)
        hosts.append(decision.hosts)
    return np.array(hosts)


def test_first_decision_is_plain_sss():
    policy = SssTttPolicy(_ctx(2))
    hosts = _run_ttt(policy, [[_row({1: 5.0, 2: 20.0}), _row({16: 40.0})]])
    np.testing.assert_array_equal(hosts[0], [2, 16])
    assert policy.schedule == 'user'


def test_hands_over_exactly_after_the_time_to_trigger():
    before, after = _row({0: 10.0, 1: 5.0}), _row({0: 10.0, 1: 12.0})
    steps = [[before]] * 5 + [[after]] * 30  # AP 1 beats AP 0 by 2 dB from step 5 on
    hosts = _run_ttt(SssTttPolicy(_ctx(1)), steps)[:, 0]
    ttt_steps = round(SC.sss_ttt_s / SC.step_s)  # 16
    assert np.all(hosts[:5 + ttt_steps] == 0)
    assert np.all(hosts[5 + ttt_steps:] == 1)


def test_margin_within_the_hysteresis_never_triggers():
    steps = [[_row({0: 10.0})]] + [[_row({0: 10.0, 1: 10.0 + 0.9 * SC.sss_hysteresis_db})]] * 40
    hosts = _run_ttt(SssTttPolicy(_ctx(1)), steps)[:, 0]
    assert np.all(hosts == 0)


def test_interrupted_condition_restarts_the_timer():
    good, dip = _row({0: 10.0, 1: 12.0}), _row({0: 10.0, 1: 10.5})
    steps = [[_row({0: 10.0})]] + [[good]] * 10 + [[dip]] + [[good]] * 30
    hosts = _run_ttt(SssTttPolicy(_ctx(1)), steps)[:, 0]
    ttt_steps = round(SC.sss_ttt_s / SC.step_s)
    first_switch = int(np.argmax(hosts == 1))
    assert first_switch == 12 + ttt_steps  # timer restarted at step 12, after the dip


def test_several_expired_timers_choose_the_strongest():
    start = _row({0: 10.0})
    both = _row({0: 10.0, 1: 14.0, 2: 13.0})
    later = _row({0: 10.0, 1: 12.0, 2: 16.0})
    steps = [[start]] + [[both]] * 10 + [[later]] * 20
    hosts = _run_ttt(SssTttPolicy(_ctx(1)), steps)[:, 0]
    assert hosts[1 + round(SC.sss_ttt_s / SC.step_s)] == 2


def test_zero_time_to_trigger_switches_at_once():
    sc = SC.replace(sss_ttt_s=0.0)
    steps = [[_row({0: 10.0})], [_row({0: 10.0, 3: 12.0})]]
    hosts = _run_ttt(SssTttPolicy(_ctx(1, sc)), steps)[:, 0]
    np.testing.assert_array_equal(hosts, [0, 3])


def test_ues_decide_independently():
    n = 3
    policy = SssTttPolicy(_ctx(n))
    base = np.array([_row({0: 10.0}), _row({4: 10.0}), _row({16: 30.0})])
    policy.decide(_obs(0, base), np.arange(n))
    moved = base.copy()
    moved[1, 5] = 15.0  # only UE 1 sees a better AP
    for step in range(1, 40):
        decision = policy.decide(_obs(step, moved), np.array([1]))
    assert decision.hosts.tolist() == [5]
    np.testing.assert_array_equal(policy.decide(_obs(40, base), np.array([0, 2])).hosts, [0, 16])


@pytest.mark.parametrize('name', ['sss', 'sss-ttt'])
def test_runtime_of_the_authors_sss(name):
    cls = SssPolicy if name == 'sss' else SssTttPolicy
    assert cls(_ctx(5)).ji2024_runtime_s(50) == pytest.approx(42e-6)
