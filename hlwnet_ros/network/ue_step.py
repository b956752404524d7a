"""A lockstep UE agent's step: its inputs, when they are complete, the others' last reports.

The pure core of the ``ue_agent`` node in lockstep mode (:mod:`hlwnet_ros.nodes.ue_agent`;
when the UE decides and which handovers follow is :mod:`.decision_queue`). The node turns
each ``ChannelState``, raw ``NetworkSnapshot`` and ``HostAssignment`` into a ``take_*``
call, which keeps it only if it is of the current :attr:`UeStep.step`; it decodes the
snapshot candidates into :attr:`UeInputs.state` itself (decoding needs the middleware).
After each input it asks :meth:`UeStep.readiness` whether the step can start:

* a UE that is not due needs only its channel state;
* a controller-run UE needs the controller's assignment, or, once the controller has been
  silent for half of ``step_timeout_s`` since the channel state was heard, goes on keeping
  its host (half, so room_sim hears the agent before it would declare it lost as well);
* a UE whose policy needs the network needs the decoded snapshot state;
* with ``last-reported`` information, also every other UE's report up to the step (each
  report tells when that UE reports next); after ``service_timeout_s`` without them the UE
  decides on their older reports (:attr:`Readiness.late` names the late UEs).

A started step is busy until :meth:`UeStep.finish`, which clears the inputs and moves on to
the next step. :meth:`UeStep.observation_rows` picks where each UE's row of a
``last-reported`` observation comes from. Times (``now``) are ``time.monotonic()`` seconds
passed in by the node, so the core is unit-tested without a clock (``test/test_ue_step.py``);
the lockstep graph equals the engine on top of it.
"""

from dataclasses import dataclass, field

import numpy as np

CHANNEL, ASSIGNMENT, STATE, REPORTS = 'channel', 'assignment', 'state', 'reports'
"""What an incomplete step waits for (:attr:`Readiness.waiting_for`)."""


@dataclass
class UeInputs:
    """The inputs of the current step (``None`` / empty until they arrive)."""

    channel: object = None
    """This UE's ``ChannelState`` of the step (the first one received)."""
    snapshots: list = field(default_factory=list)
    """Raw snapshot candidates of the step, not yet decoded (a malformed one is dropped)."""
    state: object = None
    """The network state decoded from the first well-formed snapshot of the step."""
    assignment: object = None
    """The controller's ``HostAssignment`` of the step (the newest one received)."""
    controller_silent: bool = False
    """No assignment came in time: the UE decides to keep its host."""


@dataclass(frozen=True)
class Readiness:
    """Whether the current step can start, and what the node should warn about."""

    ready: bool
    waiting_for: str = ''
    """While not ready: :data:`CHANNEL`, :data:`ASSIGNMENT`, :data:`STATE` or :data:`REPORTS`."""
    silent_s: float = None
    """Ready because the controller was silent this long (s): the UE keeps its host."""
    late: tuple = ()
    """Ready without these UEs' reports: the UE decides on their older reports."""


class UeStep:
    """The inputs and the progress of a lockstep UE agent (see the module docstring).

    Args:
        ue: this UE's id (0-based).
        n_ues: UEs in the run.
        n_steps: steps in the run (no step starts at or after it).
        controlled: the controller decides this UE's host.
        needs_network: its policy reads the network state (a snapshot).
        last_reported: the others' rows come from their last ``UeFeedback`` reports.
        step_timeout_s: room_sim's step timeout, s (the controller is silent after half).
        service_timeout_s: how long to wait for late reports, s.
    """

    def __init__(self, ue: int, n_ues: int, n_steps: int, *, controlled: bool = False,
                 needs_network: bool = False, last_reported: bool = False,
                 step_timeout_s: float = 30.0, service_timeout_s: float = 10.0):
        self.ue, self.n_ues, self.n_steps = ue, n_ues, n_steps
        self.controlled = controlled
        self.needs_network = needs_network
        self.last_reported = last_reported
        self.step_timeout_s = step_timeout_s
        self.service_timeout_s = service_timeout_s
        self.step = 0
        """The step this agent works on next."""
        self.inputs = UeInputs()
        self.busy = False
        """A step has started and not finished."""
        self.heard_at = 0.0
        """When the current step's channel state was taken (monotonic s)."""
        self.reports = {}
        """UE id -> the row of its last report (others only)."""
        self.others_due = np.zeros(n_ues, dtype=np.int64)
        """Per UE, the step of its next report (0 before its first; own entry unused)."""

    # --- inputs ---------------------------------------------------------------------------
    def take_channel(self, step: int, msg, now: float) -> bool:
        """Keep this UE's channel state of ``step`` heard at ``now``; whether it was kept."""
        if step != self.step or self.inputs.channel is not None:
            return False
        self.inputs.channel = msg
        self.heard_at = now
        return True

    def take_snapshot(self, step: int, data) -> bool:
        """Keep a raw snapshot candidate of ``step``; whether it was kept."""
        if step != self.step:
            return False
        self.inputs.snapshots.append(data)
        return True

    def take_assignment(self, step: int, msg) -> bool:
        """Keep the controller's assignment of ``step``; whether it was kept."""
        if step != self.step:
            return False
        self.inputs.assignment = msg
        return True

    def report(self, ue: int, row, step: int, interval_steps: int) -> bool:
        """Another UE's report of ``step``: its ``row``, next after ``interval_steps`` steps.

        Returns whether it was kept (this UE's own report is not).
        """
        if ue == self.ue:
            return False
        self.reports[ue] = row
        self.others_due[ue] = step + interval_steps
        return True

    @property
    def waiting(self) -> bool:
        """The current step has its channel state and has not started."""
        return not self.busy and self.inputs.channel is not None

    # --- the step -------------------------------------------------------------------------
    def readiness(self, due: bool, now: float) -> Readiness:
        """Whether the current step's inputs are complete at ``now``.

        Args:
            due: this UE decides at the current step (:meth:`.DecisionQueue.due`).
            now: monotonic seconds.
        """
        inputs = self.inputs
        if inputs.channel is None:
            return Readiness(False, CHANNEL)
        if not due:
            return Readiness(True)
        if self.controlled:
            if inputs.assignment is not None or inputs.controller_silent:
                return Readiness(True)
            waited = now - self.heard_at
            if waited < self.step_timeout_s / 2:
                return Readiness(False, ASSIGNMENT)
            inputs.controller_silent = True
            return Readiness(True, silent_s=waited)
        if self.needs_network and inputs.state is None:
            return Readiness(False, STATE)
        if not self.last_reported:
            return Readiness(True)
        late = tuple(int(j) for j in np.flatnonzero(self.others_due < self.step)
                     if j != self.ue)
        if not late:
            return Readiness(True)
        if now - self.heard_at < self.service_timeout_s:
            return Readiness(False, REPORTS)
        return Readiness(True, late=late)

    def can_start(self) -> bool:
        """No step is running and the run has steps left."""
        return not self.busy and self.step < self.n_steps

    def start(self) -> int:
        """Mark the current step busy; returns it."""
        self.busy = True
        return self.step

    def finish(self, n: int) -> None:
        """Step ``n`` is done: clear the inputs and work on step ``n + 1``."""
        self.step = n + 1
        self.inputs = UeInputs()
        self.busy = False

    def from_snapshot(self, j: int, n: int) -> bool:
        """Whether UE ``j``'s row of a decision at ``n`` comes from the snapshot state.

        This UE's own row, and those of the UEs due at ``n`` or never reported, do; the
        others come from their last reports.
        """
        return j == self.ue or self.others_due[j] == n or j not in self.reports

    def observation_rows(self, n: int, state_row) -> list:
        """The rows of a ``last-reported`` observation at step ``n``, in UE order.

        Args:
            n: the step of the decision.
            state_row: ``j -> row`` of the snapshot state (called for the rows it gives).
        """
        return [state_row(j) if self.from_snapshot(j, n) else self.reports[j]
                for j in range(self.n_ues)]
