"""A realtime UE agent's core: t0, the clock's step, the update attempt, the wake plan."""

from types import SimpleNamespace

import pytest

from hlwnet_ros.network.ue_realtime_step import (GO, HEARTBEAT_S, KEEP, KEEP_SNAPSHOTS,
                                                 LISTEN, NOT_DUE, NOTHING_NEW, QUIET, SLEEP,
                                                 WAKE_EARLY_STEPS, RealtimeUeStep)

P = 0.01
"""Wall seconds per step under test (a 10 ms step at rtf 1)."""
T0 = 100.0
"""When step 0 begins (monotonic s)."""


def _core(**kwargs):
    """20 steps of :data:`P` s."""
    return RealtimeUeStep(20, P, **kwargs)


def _state(step):
    return SimpleNamespace(step=step)


def _take(core, step, late_s=0.0):
    """Take the state of ``step`` ``late_s`` after its step began."""
    return core.take_channel(step, _state(step), T0 + step * P + late_s)


def test_constants_stay_importable_from_the_node_module():
    from hlwnet_ros.nodes import ue_realtime
    assert (ue_realtime.HEARTBEAT_S, ue_realtime.KEEP_SNAPSHOTS,
            ue_realtime.WAKE_EARLY_STEPS) == (HEARTBEAT_S, KEEP_SNAPSHOTS, WAKE_EARLY_STEPS)
    assert (HEARTBEAT_S, KEEP_SNAPSHOTS, WAKE_EARLY_STEPS) == (0.2, 4, 1.0)


def test_t0_is_the_earliest_offset_of_the_states_of_steps_from_1():
    core = _core()
    assert core.t0 == float('inf')
    assert core.take_channel(0, _state(0), 5.0)  # before the clock starts: no estimate
    assert core.t0 == float('inf') and core.latest.step == 0
    _take(core, 3, late_s=0.004)
    assert core.t0 == pytest.approx(T0 + 0.004)
    _take(core, 5, late_s=0.001)  # earlier after its step: the better estimate
    assert core.t0 == pytest.approx(T0 + 0.001)
    _take(core, 6, late_s=0.003)  # later: the estimate stays
    assert core.t0 == pytest.approx(T0 + 0.001)
    assert core.latest.step == 6


def test_an_older_state_narrows_t0_but_the_newest_is_kept():
    core = _core()
    _take(core, 6, late_s=0.005)
    older = _state(4)
    assert core.take_channel(4, older, T0 + 4 * P + 0.002)  # reordered, taken earlier
    assert core.latest.step == 6 and core.t0 == pytest.approx(T0 + 0.002)


def test_states_of_done_steps_are_ignored():
    core = _core()
    _take(core, 2)
    core.start(core.attempt(next_due=2, attached=True), 2)
    core.finish(2)
    assert not core.take_channel(2, _state(2), 0.0)  # would lower t0 a lot if taken
    assert not core.take_channel(1, _state(1), 0.0)
    assert core.t0 == pytest.approx(T0)
    assert _take(core, 3) and core.latest.step == 3


def test_the_current_step_comes_from_the_clock_clamped():
    core = _core()
    assert core.current_step(T0) == 0  # nothing heard
    core.take_channel(0, _state(0), 5.0)
    assert core.current_step(T0 + 0.5) == 0  # t0 unknown: the newest state's step
    _take(core, 2)
    assert core.current_step(T0 + 7.5 * P) == 7
    assert core.current_step(T0 + 1.5 * P) == 2  # never before the newest state
    assert core.current_step(T0 + 50 * P) == 19  # never past the last step
    _take(core, 9)
    assert core.current_step(T0 + 7.5 * P) == 9


def test_the_heartbeat_is_due_every_heartbeat_s():
    core = _core()
    assert core.beat_due(HEARTBEAT_S)
    core.beat(10.0)
    assert not core.beat_due(10.0 + HEARTBEAT_S / 2)
    assert core.beat_due(10.0 + HEARTBEAT_S + 1e-9)


def test_only_the_newest_snapshots_are_kept_and_done_ones_dropped():
    core = _core()
    for step in range(1, 7):
        assert core.take_snapshot(step, f'snap{step}')
    core.take_snapshot(6, 'snap6 again')
    assert sorted(core.snapshots) == list(range(7 - KEEP_SNAPSHOTS, 7))
    assert core.snapshots_of(6) == ['snap6', 'snap6 again'] and core.snapshots_of(1) == []
    got = core.snapshots_of(6)
    got.append('x')  # a copy: the node's inputs do not alias the kept ones
    assert core.snapshots[6] == ['snap6', 'snap6 again']
    _take(core, 4)
    core.start(core.attempt(next_due=4, attached=True), 4)
    core.finish(4)
    assert sorted(core.snapshots) == [5, 6]
    assert not core.take_snapshot(4, 'late snap4') and 4 not in core.snapshots


def test_the_attempt_finds_nothing_new_without_a_new_state_or_while_busy():
    core = _core()
    assert core.attempt(next_due=0, attached=False).action == NOTHING_NEW  # no state
    _take(core, 3)
    got = core.attempt(next_due=3, attached=True)
    assert got.action == GO
    core.start(got, 3)
    assert core.attempt(next_due=3, attached=True).action == NOTHING_NEW  # busy
    core.finish(3)
    assert not core.busy
    assert core.attempt(next_due=5, attached=True).action == NOTHING_NEW  # step 3 done


def test_an_attached_ue_that_is_not_due_does_nothing_but_an_unattached_one_lands():
    core = _core(needs_network=True)
    _take(core, 0)
    got = core.attempt(next_due=4, attached=False)  # the initial association
    assert (got.action, got.step, got.due, got.needs_state) == (GO, 0, False, False)
    assert core.attempt(next_due=4, attached=True).action == NOT_DUE


def test_a_due_attempt_says_whether_it_needs_the_snapshot_state():
    core = _core(needs_network=True)
    _take(core, 5)
    got = core.attempt(next_due=5, attached=True)
    assert (got.action, got.step, got.due, got.needs_state) == (GO, 5, True, True)
    plain = _core()
    _take(plain, 5)
    assert not plain.attempt(next_due=5, attached=True).needs_state


def test_a_controlled_ue_is_never_due_on_its_channel_state():
    core = _core(controlled=True)
    _take(core, 7)
    assert core.attempt(next_due=0, attached=True).action == NOT_DUE
    got = core.attempt(next_due=0, attached=False)
    assert (got.action, got.due) == (GO, False)


def test_steps_skipped_counts_from_the_due_step_to_the_step_decided():
    core = _core()
    _take(core, 3)
    core.start(core.attempt(next_due=3, attached=True), 3)  # on time
    core.finish(3)
    assert core.steps_skipped == 0
    _take(core, 9)
    core.start(core.attempt(next_due=6, attached=True), 6)  # three steps late
    core.finish(9)
    assert core.steps_skipped == 3
    _take(core, 12)
    core.start(core.attempt(next_due=20, attached=False), 20)  # a landing is not counted
    assert core.steps_skipped == 3


def test_an_assignment_waits_for_the_first_channel_state():
    core = _core(controlled=True)
    first = SimpleNamespace(step=2)
    assert core.newer_assignment(2)
    assert not core.apply_assignment(first)
    assert core.pending_assignment() is None  # still no channel state
    assert core.assigned == -1 and core.waiting_assignment is first
    _take(core, 2)
    assert core.pending_assignment() is first
    assert core.apply_assignment(first)
    assert core.assigned == 2 and core.pending_assignment() is None
    assert not core.newer_assignment(2) and not core.newer_assignment(1)
    assert core.newer_assignment(3)


def _running(**kwargs):
    """A core that heard step 2 on time (t0 = T0)."""
    core = _core(**kwargs)
    _take(core, 2)
    return core


def test_listen_before_attached_or_before_t0_is_known():
    core = _core()
    assert core.plan_wake(T0, next_due=5, attached=True).action == LISTEN  # no state
    core.take_channel(0, _state(0), 5.0)
    assert core.plan_wake(T0, next_due=5, attached=True).action == LISTEN  # t0 unknown
    got = _running().plan_wake(T0, next_due=5, attached=False)
    assert (got.action, got.due) == (LISTEN, None)
    controlled = _core(controlled=True)
    assert controlled.plan_wake(T0, next_due=5, attached=False).action == LISTEN


def test_sleep_until_wake_early_steps_before_the_due_step():
    core = _running()
    now = T0 + 2.2 * P
    got = core.plan_wake(now, next_due=10, attached=True)
    assert (got.action, got.due) == (SLEEP, 10)
    assert got.seconds == pytest.approx(T0 + (10 - WAKE_EARLY_STEPS) * P - now)
    assert core.sleeping_for == 10 and core.listen_for is None


def test_listen_when_the_due_step_is_near():
    core = _running()
    got = core.plan_wake(T0 + 9.5 * P, next_due=10, attached=True)
    assert (got.action, got.due) == (LISTEN, 10)
    assert core.listen_for == 10 and core.sleeping_for is None


def test_a_plan_for_this_due_step_is_kept_and_a_new_due_step_replans():
    core = _running()
    core.plan_wake(T0 + 2.2 * P, next_due=10, attached=True)
    assert core.plan_wake(T0 + 3 * P, next_due=10, attached=True).action == KEEP
    core.plan_wake(T0 + 9.5 * P, next_due=10, attached=True)  # (the timer is gone)
    assert core.plan_wake(T0 + 9.6 * P, next_due=10, attached=True).action == KEEP
    got = core.plan_wake(T0 + 10.2 * P, next_due=14, attached=True)
    assert (got.action, got.due) == (SLEEP, 14)
    assert got.seconds == pytest.approx(2.8 * P)


def test_nothing_is_planned_while_busy():
    core = _running()
    core.start(core.attempt(next_due=2, attached=True), 2)
    assert core.plan_wake(T0 + 2.5 * P, next_due=2, attached=True).action == KEEP
    assert core.woke(next_due=2).action == KEEP
    assert core.listen_for is None and core.sleeping_for is None


def test_a_controlled_agent_never_listens_once_attached():
    core = _running(controlled=True)
    for now in (T0, T0 + 9.5 * P, T0 + 50 * P):
        got = core.plan_wake(now, next_due=10, attached=True)
        assert got.action == QUIET
    assert core.listen_for is None and core.sleeping_for is None


def test_waking_behind_the_clock_sleeps_for_the_steps_still_ahead():
    core = _running()
    core.plan_wake(T0 + 2.2 * P, next_due=10, attached=True)
    _take(core, 4)  # the timer fired, but the simulator is only at step 4
    got = core.woke(next_due=10)
    assert (got.action, got.due) == (SLEEP, 10)
    assert got.seconds == pytest.approx((10 - 4 - WAKE_EARLY_STEPS - 0.5) * P)
    assert core.sleeping_for == 10


def test_waking_near_the_due_step_listens():
    core = _running()
    core.plan_wake(T0 + 2.2 * P, next_due=10, attached=True)
    _take(core, 8)  # 10 - 8 - 1 - 0.5 = 0.5 steps left: still a sleep
    assert core.woke(next_due=10).action == SLEEP
    _take(core, 9)
    got = core.woke(next_due=10)
    assert (got.action, got.due) == (LISTEN, 10)
    assert core.listen_for == 10 and core.sleeping_for is None
    assert core.plan_wake(T0 + 9.2 * P, next_due=10, attached=True).action == KEEP
