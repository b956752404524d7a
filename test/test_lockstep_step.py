"""room_sim's lockstep core: expected reports per phase, strays, lost nodes, decisions."""

import numpy as np
import pytest

from hlwnet_ros.engine.run_config import RunConfig
from hlwnet_ros.engine.simulation import TrialRunner
from hlwnet_ros.network.allocation import time_shares
from hlwnet_ros.network.lockstep_step import (APS, IDLE, UES, LockstepStep,
                                              assignment_decision, feedback_decision)
from hlwnet_ros.nodes.conversions import ap_view
from hlwnet_ros.nodes.sim_runner import GraphTrialRunner

UES_3 = ['ue_0', 'ue_1', 'ue_2']
APS_2 = ['ap_0', 'ap_1']


class _ApState:
    def __init__(self, ues, shares):
        self.attached_ues, self.time_share = list(ues), list(shares)


@pytest.fixture
def clock(monkeypatch):
    """The barrier's monotonic clock, set by the test (s)."""
    now = [100.0]
    monkeypatch.setattr('hlwnet_ros.nodes.barrier.time.monotonic', lambda: now[0])
    return now


def _decision(ue, host=1, interval=0.1, effect=None, step=0):
    return feedback_decision(ue, host, interval, 1e-3, step if effect is None else effect)


def test_the_ue_phase_expects_every_done_and_the_due_ues_feedback():
    """Self-deciding UEs: StepDone from all, UeFeedback from the due ones only."""
    core = LockstepStep(UES_3, APS_2)
    assert core.ue_keys(np.array([2, 0])) == [
        ('done', 'ue_0'), ('done', 'ue_1'), ('done', 'ue_2'),
        ('feedback', 'ue_2'), ('feedback', 'ue_0')]
    assert core.ue_keys(np.zeros(0, dtype=np.int64)) == [
        ('done', 'ue_0'), ('done', 'ue_1'), ('done', 'ue_2')]
    assert core.ap_keys() == [('ap_state', 'ap_0'), ('ap_state', 'ap_1')]


def test_a_controller_owes_its_done_always_and_its_assignment_when_a_ue_is_due():
    core = LockstepStep(UES_3, APS_2, controller='lb_controller')
    idle = core.ue_keys(np.zeros(0, dtype=np.int64))
    assert idle == [('done', u) for u in UES_3] + [('done', 'lb_controller')]
    assert core.ue_keys(np.array([1])) == idle + [('assignment', 'lb_controller'),
                                                  ('feedback', 'ue_1')]


def test_a_step_goes_through_both_phases_and_ignores_strays(clock):
    """Wrong step, undue feedback and repeats are stray; each phase closes once, in order."""
    core = LockstepStep(UES_3, APS_2)
    assert core.phase == IDLE and core.poll() == ([], None) and core.step is None
    core.begin(7, np.array([1]))
    assert core.phase == UES and core.step == 7
    for k in range(3):
        assert core.report(7, 'done', UES_3[k])
    assert core.poll() == ([], None)  # ue_1's feedback is missing
    assert not core.report(6, 'feedback', 'ue_1', _decision(1))  # an old step
    assert not core.report(7, 'feedback', 'ue_2', _decision(2))  # not due
    assert not core.report(7, 'done', 'ue_0')  # repeated
    assert not core.report(7, 'ap_state', 'ap_0', _ApState([], []))  # not this phase yet
    assert core.report(7, 'feedback', 'ue_1', _decision(1, host=4, step=7))
    assert core.poll() == ([], UES)
    assert core.phase == APS and core.barrier.stray == 4
    assert [d.hosts.tolist() for d in core.decisions] == [[4]]
    assert core.poll() == ([], None)
    a1 = _ApState([0, 1, 2], [0.2, 0.3, 0.5])
    assert core.report(7, 'ap_state', 'ap_1', a1) and core.poll() == ([], None)
    assert core.report(7, 'ap_state', 'ap_0', _ApState([], []))
    assert core.poll() == ([], APS) and core.phase == IDLE
    assert core.ap_states()[1] is a1 and sorted(core.ap_states()) == [0, 1]
    assert core.poll() == ([], None)  # idle: nothing closes twice
    assert not core.report(8, 'done', 'ue_0') and core.barrier.stray == 5


def test_the_decisions_are_sorted_by_ue_whatever_the_arrival_order():
    core = LockstepStep(['ue_0', 'ue_1', 'ue_2', 'ue_3'], APS_2)
    core.begin(0, np.array([0, 2, 3]))
    for ue in [3, 0, 2]:
        core.report(0, 'feedback', f'ue_{ue}', _decision(ue, host=10 + ue))
    for k in range(4):
        core.report(0, 'done', f'ue_{k}')
    assert core.poll()[1] == UES
    assert [(d.ues.tolist(), d.hosts.tolist()) for d in core.decisions] == [
        ([0], [10]), ([2], [12]), ([3], [13])]
    assert core.decisions[0].next_interval_s.tolist() == [0.1]


def test_with_a_controller_only_its_assignment_is_a_decision():
    """The agents' feedback echoes the assignment: expected, but not booked twice."""
    core = LockstepStep(UES_3, APS_2, controller='lb_controller')
    core.begin(5, np.array([0, 1, 2]))
    for node in UES_3 + ['lb_controller']:
        core.report(5, 'done', node)
    for k in range(3):
        core.report(5, 'feedback', UES_3[k], _decision(k, step=5))
    assert core.poll() == ([], None)
    core.report(5, 'assignment', 'lb_controller', assignment_decision(3, [1, 0, 1], 0.02, 5))
    assert core.poll() == ([], UES)
    [d] = core.decisions
    assert d.ues.tolist() == [0, 1, 2] and d.hosts.tolist() == [1, 0, 1]
    assert d.hosts.dtype == np.int64 and d.next_interval_s is None
    assert (d.runtime_s, d.effect_step) == (0.02, 5)


def test_a_silent_node_is_lost_after_the_timeout_and_expected_no_more(clock):
    """The phase closes when its missing nodes are lost; later phases skip them."""
    core = LockstepStep(UES_3, APS_2, timeout_s=5.0)
    core.begin(3, np.array([0, 1]))
    core.report(3, 'done', 'ue_0')
    core.report(3, 'feedback', 'ue_0', _decision(0, step=3))
    core.report(3, 'done', 'ue_2')
    clock[0] += 5.0
    assert core.poll() == ([], None)  # not yet: the barrier waits more than timeout_s
    clock[0] += 0.001
    assert core.poll() == (['ue_1'], UES)
    assert core.lost == {'ue_1': 3} and core.is_lost('ue_1') and core.lost_ues() == [1]
    assert [d.ues.tolist() for d in core.decisions] == [[0]]
    core.report(3, 'ap_state', 'ap_0', _ApState([0, 2], [0.5, 0.5]))
    clock[0] += 6.0
    assert core.poll() == (['ap_1'], APS) and list(core.ap_states()) == [0]
    core.begin(4, np.array([1, 2]))
    assert core.barrier.missing() == [('done', 'ue_0'), ('done', 'ue_2'),
                                      ('feedback', 'ue_2')]
    assert not core.report(4, 'done', 'ue_1')  # a lost node stays lost
    assert core.lost == {'ue_1': 3, 'ap_1': 3}


def _engine_decisions(cfg, seed):
    """The engine's trial, with each step's due UEs, decisions and served association."""
    engine = TrialRunner(cfg, seed)
    decided, served = {}, []
    decide, serve = engine.policy.decide, engine._serve

    def recording_decide(obs, ues):
        decision = decide(obs, ues)
        decided[engine.world.step] = (np.array(ues), decision)
        return decision

    def recording_serve(state):
        served.append(engine.association.hosts.copy())
        serve(state)

    engine.policy.decide, engine._serve = recording_decide, recording_serve
    return engine.run(), decided, served


@pytest.mark.parametrize('policy, seed', [('sss-ttt', 0), ('sss-ttt', 3), ('ms-atcnn', 1)])
def test_a_graph_of_shuffled_reports_through_the_core_equals_the_engine(policy, seed):
    """Agents report in random order (with repeats); the core's decisions give the engine's run.

    The reports are the engine's own decisions, one ``UeFeedback`` per due UE, and each
    AP's state lists the UEs the engine served there with the engine's shares.
    """
    cfg = RunConfig(policy=policy, ues=5, duration_s=0.4, seed=seed)
    expected, decided, served = _engine_decisions(cfg, seed)
    runner = GraphTrialRunner(cfg, seed)
    n_aps = cfg.scenario.n_aps
    core = LockstepStep([f'ue_{k}' for k in range(cfg.ues)], [f'ap_{a}' for a in range(n_aps)])
    rng = np.random.default_rng(seed)
    while not runner.done:
        n = runner.world.step
        due = runner.scheduler.due(n)
        core.begin(n, due)
        ues, decision = decided.get(n, (np.zeros(0, dtype=np.int64), None))
        assert due.tolist() == ues.tolist()
        reports = [('done', f'ue_{k}', None) for k in range(cfg.ues)]
        reports += [('feedback', f'ue_{u}', feedback_decision(
            u, decision.hosts[i], decision.next_interval_s[i], 1e-3, n))
            for i, u in enumerate(ues)]
        reports += reports[:2]  # repeats: stray
        closed = []
        for i in rng.permutation(len(reports)):  # a repeat may come after the phase closed
            core.report(n, *reports[i])
            closed += [phase for phase in [core.poll()[1]] if phase]
        assert closed == [UES]
        state = runner.world.state()
        hosts = served[n]
        shares = time_shares(hosts, state.capacity_mbps, state.rates_mbps, cfg.scenario)
        for a in rng.permutation(n_aps):
            mine = np.flatnonzero(hosts == a)
            core.report(n, 'ap_state', f'ap_{a}', _ApState(mine, shares[mine]))
        assert core.poll() == ([], APS)
        ap_hosts, ap_shares = ap_view(core.ap_states(), cfg.ues)
        runner.step_with(core.decisions, ap_hosts, ap_shares)
    assert (runner.schedule_mismatches, runner.effect_mismatches,
            runner.association_mismatches) == (0, 0, 0)
    got = runner.metrics.result(seed)
    assert (got.hho, got.vho) == (expected.hho, expected.vho)
    assert got.mean_update_interval_s == expected.mean_update_interval_s
    assert got.throughput_mbps == pytest.approx(expected.throughput_mbps, rel=1e-9)
    assert got.satisfaction == pytest.approx(expected.satisfaction, rel=1e-9)
    assert core.barrier.stray == 2 * runner.steps_served and core.lost == {}
