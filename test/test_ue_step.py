"""A lockstep UE agent's core: inputs of the current step, completeness, last reports."""

from hlwnet_ros.network.ue_step import (ASSIGNMENT, CHANNEL, REPORTS, STATE, UeInputs,
                                        UeStep)

HEARD = 100.0
"""When the channel state of the step under test is taken (monotonic s)."""


def _core(**kwargs):
    """UE 1 of 3 over 10 steps; step timeout 30 s, service timeout 10 s."""
    return UeStep(1, 3, 10, step_timeout_s=30.0, service_timeout_s=10.0, **kwargs)


def test_only_inputs_of_the_current_step_are_kept():
    core = _core(controlled=True)
    assert not core.take_channel(1, 'ch1', HEARD)
    assert not core.take_snapshot(1, b'snap1')
    assert not core.take_assignment(1, 'as1')
    assert core.inputs == UeInputs() and core.heard_at == 0.0
    assert core.take_channel(0, 'ch0', HEARD) and core.heard_at == HEARD
    assert not core.take_channel(0, 'ch0 again', HEARD + 1.0)  # the first one stays
    assert core.inputs.channel == 'ch0' and core.heard_at == HEARD
    assert core.take_snapshot(0, b'a') and core.take_snapshot(0, b'b')
    assert core.inputs.snapshots == [b'a', b'b']  # every candidate (decoded by the node)
    assert core.take_assignment(0, 'as0') and core.take_assignment(0, 'as0 newer')
    assert core.inputs.assignment == 'as0 newer'


def test_nothing_is_ready_without_the_channel_state():
    got = _core().readiness(due=True, now=HEARD)
    assert not got.ready and got.waiting_for == CHANNEL
    assert not _core().waiting


def test_a_ue_that_is_not_due_needs_only_its_channel_state():
    for kwargs in ({}, {'controlled': True}, {'needs_network': True, 'last_reported': True}):
        core = _core(**kwargs)
        core.take_channel(0, 'ch', HEARD)
        got = core.readiness(due=False, now=HEARD)
        assert got.ready and got.silent_s is None and got.late == ()
        assert core.waiting


def test_a_controlled_ue_waits_for_its_assignment():
    core = _core(controlled=True)
    core.take_channel(0, 'ch', HEARD)
    got = core.readiness(due=True, now=HEARD + 1.0)
    assert not got.ready and got.waiting_for == ASSIGNMENT
    core.take_assignment(0, 'as')
    got = core.readiness(due=True, now=HEARD + 1.0)
    assert got.ready and got.silent_s is None and core.inputs.assignment == 'as'


def test_a_silent_controller_is_waited_for_half_the_step_timeout_then_the_host_is_kept():
    core = _core(controlled=True)
    core.take_channel(0, 'ch', HEARD)
    got = core.readiness(due=True, now=HEARD + 14.9)  # < 30 s / 2
    assert not got.ready and got.waiting_for == ASSIGNMENT and not core.inputs.controller_silent
    got = core.readiness(due=True, now=HEARD + 15.5)
    assert got.ready and got.silent_s == 15.5  # the node warns: keeping the host
    assert core.inputs.controller_silent and core.inputs.assignment is None
    again = core.readiness(due=True, now=HEARD + 20.0)
    assert again.ready and again.silent_s is None  # decided once: no second warning
    core.take_assignment(0, 'late')  # a late assignment of the step still replaces it
    assert core.inputs.assignment == 'late'


def test_a_ue_that_needs_the_network_waits_for_the_decoded_state():
    core = _core(needs_network=True)
    core.take_channel(0, 'ch', HEARD)
    core.take_snapshot(0, b'raw')
    got = core.readiness(due=True, now=HEARD + 100.0)  # no timeout: the state is needed
    assert not got.ready and got.waiting_for == STATE
    core.inputs.state = 'decoded'  # the node decodes a candidate
    assert core.readiness(due=True, now=HEARD).ready


def _last_reported_at(step):
    """A last-reported core at ``step`` with its channel state and decoded state."""
    core = _core(needs_network=True, last_reported=True)
    core.step = step
    core.take_channel(step, 'ch', HEARD)
    core.inputs.state = 'decoded'
    return core


def test_last_reported_waits_for_the_others_reports_up_to_the_step():
    core = _last_reported_at(5)
    got = core.readiness(due=True, now=HEARD + 9.9)
    assert not got.ready and got.waiting_for == REPORTS
    assert core.report(0, 'row0', 2, 3)  # UE 0 reports next at step 5
    assert not core.report(1, 'own', 2, 1)  # its own report is not kept
    assert core.reports == {0: 'row0'} and core.others_due.tolist() == [5, 0, 0]
    assert not core.readiness(due=True, now=HEARD + 9.9).ready  # UE 2 still owes one
    core.report(2, 'row2', 4, 4)  # next at 8
    got = core.readiness(due=True, now=HEARD)
    assert got.ready and got.late == ()


def test_last_reported_gives_up_after_the_service_timeout_and_names_the_late_ues():
    core = _last_reported_at(5)
    core.report(2, 'row2', 4, 1)  # due at 5: on time; UE 0 never reported
    assert not core.readiness(due=True, now=HEARD + 9.99).ready
    got = core.readiness(due=True, now=HEARD + 10.0)
    assert got.ready and got.late == (0,)  # the node warns and decides on older reports
    core.report(2, 'row2', 1, 3)  # due at 4 < 5: late as well
    assert core.readiness(due=True, now=HEARD + 11.0).late == (0, 2)


def test_observation_rows_come_from_the_snapshot_for_own_due_and_unreported_ues():
    core = UeStep(1, 5, 10, needs_network=True, last_reported=True)
    core.report(0, 'report0', 3, 2)  # due at 5: from the snapshot at step 5
    core.report(2, 'report2', 4, 4)  # due at 8: its report
    core.report(3, 'report3', 1, 1)  # due at 2 (late at 5): its older report
    rows = core.observation_rows(5, lambda j: f'state{j}')
    assert rows == ['state0', 'state1', 'report2', 'report3', 'state4']
    assert [core.from_snapshot(j, 8) for j in range(5)] == [False, True, True, False, True]


def test_finishing_a_step_clears_its_inputs_and_moves_on():
    core = _core(controlled=True)
    assert core.can_start()
    core.take_channel(0, 'ch', HEARD)
    core.take_assignment(0, 'as')
    assert core.start() == 0 and core.busy
    assert not core.can_start() and not core.waiting  # busy: no second start
    assert not core.take_channel(1, 'ch1', HEARD)  # the next step's inputs wait for it
    core.finish(0)
    assert core.step == 1 and not core.busy and core.inputs == UeInputs()
    assert core.take_channel(1, 'ch1', HEARD + 1.0) and core.heard_at == HEARD + 1.0
    assert not core.take_assignment(0, 'old')  # an earlier step's is ignored now


def test_no_step_starts_at_or_after_the_run_end():
    core = _core()
    core.finish(9)
    assert core.step == 10 and not core.can_start()
