"""room_sim's realtime core: liveness, newest AP states, booked decisions, late steps, report."""

import numpy as np
import pytest

from hlwnet_ros.network.lockstep_step import IDLE, assignment_decision, feedback_decision
from hlwnet_ros.network.realtime_step import (ASSOCIATING, FINISHED, KEEP_LATE, RUNNING,
                                              RealtimeStep, percentiles_ms)

UES_3 = ['ue_0', 'ue_1', 'ue_2']
APS_2 = ['ap_0', 'ap_1']
STEP_S, RTF = 0.01, 1.0  # period 10 ms


def _core(controller=None, pf=True, timeout_s=2.0):
    return RealtimeStep(UES_3, APS_2, controller, STEP_S, RTF, event_driven_aps=not pf,
                        timeout_s=timeout_s)


def _running(core, t0=100.0):
    """Step 0's inputs out at ``t0 - 1``, clock started at ``t0``: step n due t0 + n P."""
    core.begin_run(t0 - 1.0)
    core.began(0, t0 - 1.0)
    core.start_clock(t0)
    return core


def test_every_node_counts_as_heard_when_the_run_begins():
    core = _core(controller='lb_controller')
    assert core.phase == IDLE and core.silent(1e9) == []
    core.begin_run(50.0)
    assert core.phase == ASSOCIATING
    assert core.heard == {n: 50.0 for n in UES_3 + APS_2 + ['lb_controller']}


def test_a_node_is_silent_only_past_the_timeout_and_lost_once():
    """Exactly ``timeout_s`` of silence is still alive; a lost node is not declared again."""
    core = _core(timeout_s=2.0)
    core.begin_run(10.0)
    core.heartbeat('ue_1', 10.5)
    assert core.silent(12.0) == []
    assert core.silent(12.25) == ['ap_0', 'ap_1', 'ue_0', 'ue_2']
    assert core.silent(12.25, timeout_s=5.0) == []
    assert core.check_lost(12.25, step=7) == ['ap_0', 'ap_1', 'ue_0', 'ue_2']
    assert core.lost == {'ap_0': 7, 'ap_1': 7, 'ue_0': 7, 'ue_2': 7}
    core.heartbeat('ue_0', 12.3)  # too late: lost stays lost
    assert core.check_lost(12.75, step=8) == ['ue_1']
    assert core.lost['ue_0'] == 7 and core.lost_ues() == [0, 1, 2]
    assert core.check_lost(20.0, step=9) == []


def test_a_ues_heartbeats_keep_the_most_steps_it_skipped():
    core = _core(controller='lb_controller')
    core.heartbeat('ue_0', 1.0, steps_skipped=3)
    core.heartbeat('ue_0', 2.0, steps_skipped=1)  # a reordered, older heartbeat
    core.heartbeat('ue_2', 2.0, steps_skipped=4)
    core.heartbeat('lb_controller', 2.5)
    assert core.skipped == {'ue_0': 3, 'ue_2': 4} and core.heard['lb_controller'] == 2.5
    report = core.report()
    assert (report['ue_steps_skipped'], report['ue_steps_skipped_max']) == (7, 4)


def test_decisions_are_booked_only_during_the_run_and_not_from_the_lost():
    core = _core()
    early = feedback_decision(0, 1, 0.1, 1e-3, 0)
    assert not core.on_decision('ue_0', 1.0, early) and core.heard['ue_0'] == 1.0
    core.begin_run(2.0)
    first = feedback_decision(1, 0, 0.2, 1e-3, 0)
    assert core.on_decision('ue_1', 2.1, first)
    core.start_clock(2.5)
    second = feedback_decision(2, 1, 0.2, 1e-3, 3)
    assert core.on_decision('ue_2', 2.6, second)
    core.lost['ue_0'] = 4
    assert not core.on_decision('ue_0', 2.7, early)
    decisions, _ = core.serve(0)
    assert decisions == [first, second] and core.booked == []
    assert core.serve(1)[0] == []
    core.finish()
    assert core.phase == FINISHED and not core.on_decision('ue_1', 3.0, first)


def test_with_a_controller_only_its_assignment_is_booked():
    core = _core(controller='lb_controller')
    core.begin_run(0.0)
    echo = feedback_decision(0, 1, 0.1, 1e-3, 0)
    assert not core.on_decision('ue_0', 0.5, echo) and core.heard['ue_0'] == 0.5
    assignment = assignment_decision(3, np.array([1, 0, 1], dtype=np.int32), 0.02, 0)
    assert core.on_decision('lb_controller', 0.6, assignment)
    assert core.booked == [assignment] and assignment.hosts.dtype == np.int64


def test_the_newest_ap_state_is_kept_with_its_arrival():
    """An older step is ignored; the same step again replaces it (the later arrival)."""
    core = _running(_core())
    core.on_ap_state(1, 4, 'four', 100.05, current_step=4)
    core.on_ap_state(1, 3, 'three', 100.06, current_step=4)
    assert core.states == {1: 'four'} and core.state_at == {1: (4, 100.05)}
    assert core.on_ap_state(1, 4, 'four again', 100.07, current_step=5)
    assert core.states == {1: 'four again'} and core.heard['ap_1'] == 100.07
    assert core.live_states() == {1: 'four again'}
    core.lost['ap_1'] = 5
    assert core.live_states() == {}


def test_the_ap_delay_is_kept_for_a_state_of_the_current_step_while_running():
    core = _core()
    core.begin_run(10.0)
    core.began(0, 10.0)
    core.on_ap_state(0, 0, 's', 10.2, current_step=0)  # associating: not counted
    core.start_clock(11.0)
    core.began(1, 11.004)
    core.on_ap_state(0, 1, 's', 11.007, current_step=1)
    core.on_ap_state(1, 0, 's', 11.008, current_step=1)  # not the current step
    assert core.ap_delays == [pytest.approx(0.003)]
    assert core.lags == [pytest.approx(0.004)]  # step 1 began 4 ms after t0 + P


def test_the_clock_starts_with_step_0_due_now_once_every_live_ue_is_attached():
    core = _core(timeout_s=2.0)
    core.begin_run(5.0)
    hosts = np.array([0, -1, -1])
    assert core.unattached(hosts) == [1, 2]
    core.lost['ue_2'] = 0
    assert core.unattached(hosts) == [1]
    assert not core.association_timed_out(6.999) and core.association_timed_out(7.0)
    core.start_clock(5.25)
    assert core.phase == RUNNING and core.association_wait_s == 0.25
    assert core.pacer.deadline(0) == 5.25 and core.pacer.begins(1) == 5.25
    assert core.lags == []  # step 0 began before the clock


def test_with_pf_a_step_is_late_without_every_live_aps_state_of_it_by_the_deadline():
    """Step 2 is due at 100.02 (t0 = 99.99, P = 10 ms)."""
    core = _running(_core(pf=True), t0=100.0)
    core.began(2, 100.011)
    assert core.pacer.deadline(2) == pytest.approx(100.02)
    core.on_ap_state(0, 2, 's', 100.015, current_step=2)
    assert not core.on_time(2)  # ap_1 has nothing
    core.on_ap_state(1, 1, 's', 100.016, current_step=2)
    assert not core.on_time(2)  # ap_1's state is of step 1
    core.on_ap_state(1, 2, 's', 100.0201, current_step=2)
    assert not core.on_time(2)  # ap_1's state of step 2 came after the deadline
    core.on_ap_state(1, 3, 's', 100.0199, current_step=2)  # a later step, in time
    assert core.on_time(2)
    core.on_ap_state(1, 3, 's', 100.05, current_step=2)
    assert not core.on_time(2)
    core.lost['ap_1'] = 2  # a lost AP is not waited for
    assert core.on_time(2)


def test_with_equal_shares_a_step_is_late_only_when_begun_past_its_deadline():
    core = _running(_core(pf=False), t0=100.0)
    core.began(1, 100.009)
    assert core.on_time(1)  # no AP state at all: the APs publish on change
    decisions, states = core.serve(1)
    core.began(2, 100.0201)
    assert not core.on_time(2)
    core.serve(2)
    assert (core.pacer.served, core.pacer.late, core.late_inputs) == (2, 1, 1)
    assert core.pacer.first_late == [2]


def test_a_late_pf_step_with_its_inputs_in_time_is_not_a_late_input():
    core = _running(_core(pf=True), t0=100.0)
    core.began(0, 99.0)
    _, states = core.serve(0)
    assert states == {} and (core.pacer.late, core.late_inputs) == (1, 0)


def test_the_first_late_steps_are_capped():
    core = _running(_core(pf=False), t0=0.0)
    for n in range(KEEP_LATE + 10):
        core.began(n, 1e3)
        core.serve(n)
    assert core.pacer.first_late == list(range(KEEP_LATE)) and core.pacer.late == KEEP_LATE + 10


def test_the_report_has_the_room_sim_json_keys_in_order():
    core = _running(_core(), t0=100.0)
    assert list(core.report()) == [
        'late_steps', 'late_step_fraction', 'ue_steps_skipped', 'ue_steps_skipped_max',
        'first_late_steps', 'late_inputs', 'ap_state_delay_ms', 'begin_lag_ms',
        'association_wait_s']
    report = core.report()
    assert report['late_step_fraction'] is None and report['association_wait_s'] == 1.0
    assert report['begin_lag_ms'] == {'p50': None, 'p90': None, 'p99': None, 'max': None}
    assert percentiles_ms([0.001, 0.003]) == {'p50': 2.0, 'p90': pytest.approx(2.8),
                                              'p99': pytest.approx(2.98), 'max': 3.0}
