"""One UE's decisions: when it decides, when a decision lands, which handovers follow.

The pure core of the ``ue_agent`` node's step (:mod:`hlwnet_ros.nodes.ue_agent`, lockstep
and realtime): the agent asks :meth:`DecisionQueue.due` at each step, books what its
policy decided with :meth:`~DecisionQueue.book`, and at each step takes the hosts whose
decisions have landed (:meth:`~DecisionQueue.land`) and the handover targets that follow
(:meth:`~DecisionQueue.next_target`). It mirrors the engine's scheduler
(:mod:`hlwnet_ros.engine.scheduler`): a decision made at step ``n`` lands at its effect
step (``n`` + the runtime lag), the next update is due ``interval`` steps after ``n``, and
decisions land in the order (effect step, order booked). Unit-tested in
``test/test_decision_queue.py``; the lockstep graph equals the engine on top of it.
"""

from hlwnet_ros.engine.scheduler import round_steps


class DecisionQueue:
    """The update schedule and landing decisions of one UE.

    Args:
        step_s: simulation step, s.
        fixed_interval_steps: a network-centric schedule (every UE at every multiple of
            this many steps); ``None``: each UE's own (``next_due`` from its last interval).
    """

    def __init__(self, step_s: float, fixed_interval_steps: int = None):
        self.step_s = step_s
        self.fixed_interval_steps = fixed_interval_steps
        self.next_due = 0
        """The next step this UE decides at (its own schedule)."""
        self._pending = []
        self._booked = 0
        self.targets = []
        """Hosts still to hand over to, in order."""

    def due(self, step: int) -> bool:
        """Whether the UE decides at ``step``."""
        if self.fixed_interval_steps is not None:
            return step % self.fixed_interval_steps == 0
        return step >= self.next_due

    def interval_steps(self, interval_s: float) -> int:
        """An update interval in whole steps (at least one)."""
        if self.fixed_interval_steps is not None:
            return self.fixed_interval_steps
        return int(max(1, round_steps(interval_s, self.step_s)))

    def book(self, step: int, host: int, interval_s: float, effect: int) -> None:
        """A decision made at ``step``: ``host`` from ``effect``; the next after the interval."""
        self.next_due = step + self.interval_steps(interval_s)
        self._pending.append((effect, self._booked, host))
        self._booked += 1
        self._pending.sort()

    def land(self, step: int) -> list:
        """The hosts of the decisions whose effect step is at or before ``step``, in order."""
        landed = [host for effect, _, host in self._pending if effect <= step]
        self._pending = [p for p in self._pending if p[0] > step]
        return landed

    @property
    def pending(self) -> int:
        """Decisions booked that have not landed."""
        return len(self._pending)

    def queue(self, hosts, handover_busy: bool) -> None:
        """Add landed ``hosts`` as targets; while a handover is pending only the newest waits."""
        self.targets += list(hosts)
        if handover_busy:
            self.keep_newest()

    def keep_newest(self) -> None:
        """Drop every target but the newest (a handover in flight ends on the latest one)."""
        self.targets = self.targets[-1:]

    def next_target(self, host: int):
        """The next host to hand over to from ``host`` (equal ones skipped), or ``None``."""
        while self.targets and self.targets[0] == host:
            self.targets.pop(0)
        return self.targets.pop(0) if self.targets else None
