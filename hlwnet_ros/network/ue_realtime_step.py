"""A realtime UE agent's state: the newest channel state, ``t0``, when to act, when to wake.

The pure core of the ``ue_agent`` node in realtime mode (:mod:`hlwnet_ros.nodes.ue_realtime`,
which describes the protocol). The simulator follows the wall clock: step ``s`` begins at
``t0 + s P`` (``P = step_s / rtf`` wall seconds), and the agent estimates ``t0`` from the
channel states of steps >= 1 it takes (a state arrives after its step began, so the
earliest offset seen is the best estimate; step 0 is published before the clock starts).

The node turns each ``ChannelState``, raw ``NetworkSnapshot`` and ``HostAssignment`` into a
``take_*`` call, and after the loop delivered what had arrived asks :meth:`RealtimeUeStep.
attempt` whether the newest state starts an update (:data:`NOTHING_NEW`, :data:`NOT_DUE`
or :data:`GO`, with whether it needs the step's snapshot state). A started update is busy
until :meth:`RealtimeUeStep.finish`, which drops the snapshots of the steps done.

Between updates the agent sleeps: :meth:`RealtimeUeStep.plan_wake` and
:meth:`RealtimeUeStep.woke` say whether to listen to the channel state (:data:`LISTEN`),
to stop listening (:data:`QUIET`), to sleep on a one-shot timer (:data:`SLEEP`) or to leave
the plan as it is (:data:`KEEP`); the node applies the plan (subscription waking, timers).
Times (``now``) are ``time.monotonic()`` seconds passed in by the node, so the core is
unit-tested without a clock (``test/test_ue_realtime_step.py``).
"""

from dataclasses import dataclass

HEARTBEAT_S = 0.2
"""Wall seconds between two ``StepDone`` heartbeats of a realtime agent."""
KEEP_SNAPSHOTS = 4
"""Raw snapshots kept (the newest steps): an agent decides on its channel state's step."""
WAKE_EARLY_STEPS = 1.0
"""How many steps before its due step an agent starts listening to its channel state."""

NOTHING_NEW, NOT_DUE, GO = 'nothing new', 'not due', 'go'
"""What :meth:`RealtimeUeStep.attempt` finds (:attr:`Attempt.action`)."""
LISTEN, QUIET, SLEEP, KEEP = 'listen', 'quiet', 'sleep', 'keep'
"""What a wake plan asks of the node (:attr:`Wake.action`)."""


@dataclass(frozen=True)
class Attempt:
    """Whether the newest channel state starts an update, and of which kind."""

    action: str
    """:data:`NOTHING_NEW` (busy, no state, or its step is done), :data:`NOT_DUE` (attached
    and not due: nothing to do) or :data:`GO`."""
    step: int = -1
    """The step of the newest channel state (:data:`GO` only)."""
    due: bool = False
    """The UE decides at :attr:`step` (else it only lands, e.g. the initial association)."""
    needs_state: bool = False
    """A due decision on the network: it needs the step's snapshot state (the node takes
    the snapshots that arrived, then :meth:`RealtimeUeStep.snapshots_of` the step)."""


@dataclass(frozen=True)
class Wake:
    """How the node should wait for its next update."""

    action: str
    """:data:`LISTEN`: let the channel state wake the agent (any timer cancelled);
    :data:`QUIET`: do not; :data:`SLEEP`: do not, and wake on a timer in :attr:`seconds`;
    :data:`KEEP`: change nothing."""
    seconds: float = 0.0
    """:data:`SLEEP`: wall seconds until the timer fires (> 0)."""
    due: int = None
    """The due step the plan is for (``None`` for none: not yet attached or ``t0`` unknown,
    a controller-run agent, busy)."""


class RealtimeUeStep:
    """What a realtime UE agent knows between its updates (see the module docstring).

    Args:
        n_steps: steps in the run (the clock's step is clamped below it).
        period_s: wall seconds per step (``step_s / rtf``).
        controlled: the controller decides this UE's host (assignments wake the agent).
        needs_network: its policy reads the network state (a snapshot).
    """

    def __init__(self, n_steps: int, period_s: float, *, controlled: bool = False,
                 needs_network: bool = False):
        self.n_steps = n_steps
        self.period_s = period_s
        self.controlled = controlled
        self.needs_network = needs_network
        self.latest = None
        """The newest ``ChannelState`` taken (of a step not done)."""
        self.t0 = float('inf')
        """Estimated wall time step 0 began at (monotonic s; ``inf`` until a step >= 1)."""
        self.done = -1
        """The step of the last update finished."""
        self.busy = False
        """An update has started and not finished."""
        self.snapshots = {}
        """Step -> raw snapshots of that step (the :data:`KEEP_SNAPSHOTS` newest steps)."""
        self.assigned = -1
        """The step of the last controller assignment applied."""
        self.waiting_assignment = None
        """An assignment that came before any channel state (applied with the first)."""
        self.steps_skipped = 0
        """Over all updates, the steps from the due step to the step decided at."""
        self.beat_at = 0.0
        """When the last ``StepDone`` was published (monotonic s)."""
        self.listen_for = None
        """The due step the agent listens for (set by a :data:`LISTEN` for a due step)."""
        self.sleeping_for = None
        """The due step the pending wake-up timer is for (``None``: no timer)."""

    # --- inputs ---------------------------------------------------------------------------
    def take_channel(self, step: int, msg, now: float) -> bool:
        """Take this UE's channel state of ``step`` arriving at ``now``; whether it was new.

        A state of a done step is ignored; one of a step >= 1 narrows ``t0`` even when a
        newer state is already kept.
        """
        if step <= self.done:
            return False
        if step >= 1:
            self.t0 = min(self.t0, now - int(step) * self.period_s)
        if self.latest is None or step > self.latest.step:
            self.latest = msg
        return True

    def take_snapshot(self, step: int, data) -> bool:
        """Keep a raw snapshot of ``step`` (the newest steps only); whether it was kept."""
        if step <= self.done:
            return False
        self.snapshots.setdefault(step, []).append(data)
        for old in sorted(self.snapshots)[:-KEEP_SNAPSHOTS]:
            del self.snapshots[old]
        return True

    def newer_assignment(self, step: int) -> bool:
        """An assignment of ``step`` is newer than the last one applied."""
        return step > self.assigned

    def apply_assignment(self, msg) -> bool:
        """Apply a newer assignment ``msg``; ``False`` (it waits) before any channel state."""
        if self.latest is None:
            self.waiting_assignment = msg
            return False
        self.waiting_assignment = None
        self.assigned = int(msg.step)
        return True

    def pending_assignment(self):
        """The assignment that waited for a channel state, once there is one (else ``None``)."""
        return self.waiting_assignment if self.latest is not None else None

    # --- the clock ------------------------------------------------------------------------
    def current_step(self, now: float) -> int:
        """The step the simulator is in at ``now``, from ``t0``.

        0 before any state, the newest state's step while ``t0`` is unknown; otherwise the
        clock's step, clamped to [newest state's step, ``n_steps - 1``].
        """
        if self.latest is None:
            return 0
        latest = int(self.latest.step)
        if self.t0 == float('inf'):
            return latest
        now_step = int((now - self.t0) // self.period_s)
        return max(latest, min(now_step, self.n_steps - 1))

    def beat_due(self, now: float) -> bool:
        """:data:`HEARTBEAT_S` or more have passed since the last ``StepDone`` at ``now``."""
        return now - self.beat_at >= HEARTBEAT_S

    def beat(self, now: float) -> None:
        """A ``StepDone`` is published at ``now``."""
        self.beat_at = now

    # --- the update -----------------------------------------------------------------------
    def attempt(self, next_due: int, attached: bool) -> Attempt:
        """Whether the newest channel state starts an update.

        Args:
            next_due: the next step this UE decides at (its own schedule).
            attached: the UE has a host (else it must land, to associate).
        """
        channel = self.latest
        if self.busy or channel is None or channel.step <= self.done:
            return Attempt(NOTHING_NEW)
        n = int(channel.step)
        due = not self.controlled and n >= next_due
        if not due and attached:
            return Attempt(NOT_DUE)  # a controller-run UE acts on assignments
        return Attempt(GO, n, due, due and self.needs_network)

    def snapshots_of(self, n: int) -> list:
        """The raw snapshots kept of step ``n`` (a new list; empty when none came)."""
        return list(self.snapshots.get(n, []))

    def start(self, attempt: Attempt, next_due: int) -> None:
        """Start the update of a :data:`GO` ``attempt`` (a late decision counts its steps)."""
        self.busy = True
        if attempt.due:
            self.steps_skipped += attempt.step - next_due

    def finish(self, n: int) -> None:
        """The update of step ``n`` is done: drop the snapshots up to it."""
        self.done = n
        for old in [s for s in self.snapshots if s <= n]:
            del self.snapshots[old]
        self.busy = False

    # --- sleeping between updates ---------------------------------------------------------
    def plan_wake(self, now: float, next_due: int, attached: bool) -> Wake:
        """How to wait at ``now`` for the update at ``next_due``.

        Listen before the UE is attached or ``t0`` is known, and from
        :data:`WAKE_EARLY_STEPS` before the due step on; sleep until then otherwise. A
        controller-run agent never listens once attached (its assignments wake it). A
        listen or a timer already planned for ``next_due`` is kept (the node plans after
        every pass of its loop), and nothing is planned while busy.
        """
        if self.busy:
            return Wake(KEEP)
        if self.latest is None or not attached or self.t0 == float('inf'):
            return Wake(LISTEN)
        if self.controlled:
            return Wake(QUIET)
        if next_due in (self.listen_for, self.sleeping_for):
            return Wake(KEEP, due=next_due)
        wake_at = self.t0 + (next_due - WAKE_EARLY_STEPS) * self.period_s
        return self._sleep_or_listen(wake_at - now, next_due)

    def woke(self, next_due: int) -> Wake:
        """The wake-up timer fired (after the node took the states that had arrived).

        When the simulator runs behind the clock the due step is still some steps away
        from the newest state: sleep for those steps (less half a step) instead of
        listening through them.
        """
        self.sleeping_for = None  # the timer is gone
        if self.busy or self.latest is None:
            return Wake(KEEP)
        steps_left = next_due - int(self.latest.step) - WAKE_EARLY_STEPS
        return self._sleep_or_listen((steps_left - 0.5) * self.period_s, next_due)

    def _sleep_or_listen(self, wake_in: float, next_due: int) -> Wake:
        """Listen now if ``wake_in`` (s) has passed, else sleep for it (any timer replaced)."""
        self.sleeping_for = None
        if wake_in <= 0:
            self.listen_for = next_due
            return Wake(LISTEN, due=next_due)
        self.listen_for = None
        self.sleeping_for = next_due
        return Wake(SLEEP, wake_in, next_due)
