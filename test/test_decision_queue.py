"""A UE agent's pure core: its update schedule, landing decisions and handover targets."""

import numpy as np
import pytest

from hlwnet_ros.engine.scheduler import Scheduler, lag_steps
from hlwnet_ros.network.decision_queue import DecisionQueue

STEP_S = 0.01


def test_a_network_schedule_decides_at_every_multiple_of_its_interval():
    """Fixed interval: due at 0, 20, 40, ...; the booked interval does not move it."""
    q = DecisionQueue(STEP_S, fixed_interval_steps=20)
    assert [n for n in range(61) if q.due(n)] == [0, 20, 40, 60]
    q.book(0, 3, interval_s=0.5, effect=0)
    assert q.interval_steps(0.5) == 20 and q.due(20) and not q.due(21)


def test_an_own_schedule_is_due_again_after_the_rounded_interval():
    """0.044 s is 4 steps (half up); a tiny interval is still one step."""
    q = DecisionQueue(STEP_S)
    assert q.due(0)
    q.book(0, 1, interval_s=0.044, effect=0)
    assert q.next_due == 4 and not q.due(3) and q.due(4)
    q.book(4, 1, interval_s=1e-6, effect=4)
    assert q.next_due == 5


def test_decisions_land_at_their_effect_in_effect_then_booking_order():
    """A later decision with an earlier effect lands first; equal effects keep their order."""
    q = DecisionQueue(STEP_S)
    q.book(0, 5, 0.01, effect=3)
    q.book(1, 6, 0.01, effect=2)
    q.book(2, 7, 0.01, effect=3)
    assert q.land(1) == [] and q.pending == 3
    assert q.land(2) == [6]
    assert q.land(5) == [5, 7] and q.pending == 0


def test_targets_skip_the_current_host_and_keep_only_the_newest_while_busy():
    """Equal hosts need no signalling; a pending handover ends on the latest target."""
    q = DecisionQueue(STEP_S)
    q.queue([2, 2, 4], handover_busy=False)
    assert q.next_target(2) == 4 and q.next_target(4) is None
    q.queue([1, 3, 9], handover_busy=True)
    assert q.targets == [9]
    q.queue([9, 1], handover_busy=False)
    q.keep_newest()
    assert q.next_target(0) == 1 and q.targets == []


@pytest.mark.parametrize('seed', [0, 1, 2, 3])
def test_one_queue_per_ue_matches_the_engines_scheduler(seed):
    """Random intervals and delays: per UE, the same due steps and landings as the engine."""
    rng = np.random.default_rng(seed)
    n_ues, steps = 5, 300
    engine = Scheduler('user', n_ues, STEP_S)
    queues = [DecisionQueue(STEP_S) for _ in range(n_ues)]
    for n in range(steps):
        due = engine.due(n)
        assert due.tolist() == [u for u in range(n_ues) if queues[u].due(n)]
        if len(due):
            intervals = rng.uniform(0.0, 0.2, len(due))
            hosts = rng.integers(0, 17, len(due))
            delay = float(rng.choice([0.0, 0.004, 0.013, 0.05]))
            engine.reschedule(n, due, intervals)
            effect = engine.submit(n, due, hosts, delay)
            assert effect == n + lag_steps(delay, STEP_S)
            for u, interval, host in zip(due, intervals, hosts):
                queues[u].book(n, int(host), float(interval), effect)
        landed = {u: [] for u in range(n_ues)}
        for ues, hosts in engine.landing(n):
            for u, h in zip(ues, hosts):
                landed[int(u)].append(int(h))
        for u in range(n_ues):
            assert queues[u].land(n) == landed[u]
