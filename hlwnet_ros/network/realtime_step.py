"""room_sim's realtime bookkeeping: deadlines, liveness, the newest AP states, booked decisions.

The pure core of the ``room_sim`` node in realtime mode (:mod:`hlwnet_ros.nodes.room_sim`
with :mod:`hlwnet_ros.nodes.realtime_pacing`, which describes the protocol): the node turns
each heartbeat, decision and AP state into a call here with the arrival time ``now``
(``time.monotonic()`` seconds), and at a step's deadline asks :meth:`RealtimeStep.serve`
for the decisions and AP states to serve it with. Times are arguments, so the core is
unit-tested without a clock (``test/test_realtime_step.py``).

Phases: ``'idle'`` before the run, ``'associating'`` from step 0's inputs until the clock
starts (every live UE attached), ``'running'`` while the steps are paced, ``'finished'``
after the last step. Decisions are booked only while associating or running.
"""

import numpy as np

from hlwnet_ros.network.lockstep_step import IDLE

ASSOCIATING, RUNNING, FINISHED = 'associating', 'running', 'finished'
"""The phases of :class:`RealtimeStep` (before the run: :data:`IDLE`)."""

KEEP_LATE = 50
"""Late steps listed in the report (`first_late_steps`)."""


class RealtimePacer:
    """Deadlines of a realtime run and its late steps (:mod:`hlwnet_ros.nodes.realtime_pacing`).

    Args:
        step_s: simulation step, seconds.
        rtf: target real-time factor (> 0).
    """

    def __init__(self, step_s: float, rtf: float):
        self.period_s = step_s / rtf
        self.t0 = None
        self.late = 0
        self.served = 0
        self.first_late = []
        """The first :data:`KEEP_LATE` late steps (where to look)."""

    def start(self, now: float) -> None:
        """Step 0 begins at ``now`` (``time.monotonic()``)."""
        self.t0 = now

    def begins(self, n: int) -> float:
        """The time step ``n`` begins at (monotonic seconds)."""
        return self.t0 + n * self.period_s

    def deadline(self, n: int) -> float:
        """When step ``n`` must be done (monotonic seconds)."""
        return self.t0 + (n + 1) * self.period_s

    def record(self, step: int, late: bool) -> None:
        """Count one served step."""
        self.served += 1
        self.late += int(late)
        if late and len(self.first_late) < KEEP_LATE:
            self.first_late.append(int(step))

    @property
    def late_fraction(self):
        """Late steps / served steps (``None`` before the first step)."""
        return self.late / self.served if self.served else None


class RealtimeStep:
    """What room_sim knows between two realtime deadlines (see the module docstring).

    Args:
        ue_nodes: the UE agents' node names, index = UE id.
        ap_nodes: the access points' node names, index = AP id.
        controller: the controller's node name, or ``None`` when the UEs decide themselves.
        step_s: simulation step, s.
        rtf: target real-time factor (> 0).
        event_driven_aps: the APs publish their state on change only (equal shares): a
            step is then late only when its inputs were published after its deadline.
        timeout_s: seconds of silence after which a node is lost, and the longest wait for
            the initial association.
    """

    def __init__(self, ue_nodes, ap_nodes, controller, step_s: float, rtf: float,
                 event_driven_aps: bool, timeout_s: float):
        self.ue_nodes, self.ap_nodes = list(ue_nodes), list(ap_nodes)
        self.controller = controller
        self.event_driven_aps = event_driven_aps
        self.timeout_s = timeout_s
        self.pacer = RealtimePacer(step_s, rtf)
        self.phase = IDLE
        self.lost = {}
        """Node name -> the step at which it was declared lost."""
        self.heard = {}
        """Node name -> when anything last arrived from it (s)."""
        self.skipped = {}
        """UE agent -> the most steps it reported skipped."""
        self.states = {}
        """AP id -> its newest state (the payload given to :meth:`on_ap_state`)."""
        self.state_at = {}
        """AP id -> ``(step, arrival time in s)`` of that state."""
        self.booked = []
        """Decisions arrived since the last step was served."""
        self.began_at = 0.0
        """When the current step's inputs were published (s)."""
        self.ap_delays = []
        """Seconds from a step's beginning to the arrival of an AP's state of that step."""
        self.lags = []
        """Seconds from each step's scheduled beginning to its inputs' publication."""
        self.late_inputs = 0
        """Steps whose inputs were published after their deadline."""
        self.associating_since = None
        self.association_wait_s = None
        """Seconds from step 0's inputs to the clock's start (every UE attached)."""

    # --- the run ----------------------------------------------------------------------------
    def begin_run(self, now: float) -> None:
        """Step 0's inputs go out at ``now``: every node counts as heard; associating."""
        nodes = self.ue_nodes + self.ap_nodes
        nodes += [self.controller] if self.controller is not None else []
        self.heard = {node: now for node in nodes}
        self.associating_since = now
        self.phase = ASSOCIATING

    def unattached(self, hosts) -> list:
        """The live UEs without a host in ``hosts`` (``-1``: the APs' view of the UEs)."""
        return [k for k, node in enumerate(self.ue_nodes)
                if hosts[k] < 0 and not self.is_lost(node)]

    def association_timed_out(self, now: float) -> bool:
        """The initial association has been waited for ``timeout_s``."""
        return now - self.associating_since >= self.timeout_s

    def start_clock(self, now: float) -> None:
        """Start the wall clock so that step 0's deadline is ``now``; running."""
        self.pacer.start(now - self.pacer.period_s)
        self.association_wait_s = now - self.associating_since
        self.phase = RUNNING

    def finish(self) -> None:
        """The last step has been served: no more booking, no more deadlines."""
        self.phase = FINISHED

    def began(self, step: int, now: float) -> None:
        """``step``'s inputs were published at ``now`` (its lag is kept once running)."""
        self.began_at = now
        if self.phase == RUNNING:
            self.lags.append(now - self.pacer.begins(step))

    # --- reports ----------------------------------------------------------------------------
    def heartbeat(self, node: str, now: float, steps_skipped: int = None) -> None:
        """A node is alive at ``now``; a UE agent's heartbeat carries its skipped steps."""
        self.heard[node] = now
        if steps_skipped is not None:
            self.skipped[node] = max(self.skipped.get(node, 0), int(steps_skipped))

    def on_decision(self, node: str, now: float, decision) -> bool:
        """A decision from ``node`` at ``now``; whether it was booked for the next step.

        With a controller only its assignment is a decision (the agents echo its hosts);
        nothing is booked before the run or after it, nor from a lost node.
        """
        self.heard[node] = now
        if self.controller is not None and node != self.controller:
            return False
        if self.phase not in (ASSOCIATING, RUNNING) or self.is_lost(node):
            return False
        self.booked.append(decision)
        return True

    def on_ap_state(self, ap: int, step: int, state, now: float, current_step: int) -> bool:
        """AP ``ap``'s ``state`` of ``step`` arrived at ``now``; whether it is the newest.

        ``current_step``: the step room_sim is in (an on-time state of it adds a delay).
        """
        self.heard[self.ap_nodes[ap]] = now
        old = self.state_at.get(ap)
        if old is not None and step < old[0]:  # one writer: the later arrival is newer
            return False
        self.states[ap] = state
        self.state_at[ap] = (int(step), now)
        if self.phase == RUNNING and step == current_step:
            self.ap_delays.append(now - self.began_at)
        return True

    # --- liveness ---------------------------------------------------------------------------
    def silent(self, now: float, timeout_s: float = None) -> list:
        """The nodes not yet lost from which nothing arrived for more than ``timeout_s``."""
        timeout_s = self.timeout_s if timeout_s is None else timeout_s
        return sorted(node for node, t in self.heard.items()
                      if now - t > timeout_s and not self.is_lost(node))

    def check_lost(self, now: float, step: int) -> list:
        """Declare lost (at ``step``) the nodes :meth:`silent` at ``now``; their names."""
        lost = self.silent(now)
        for node in lost:
            self.lost[node] = int(step)
        return lost

    def is_lost(self, node: str) -> bool:
        """Whether ``node`` has been declared lost."""
        return node in self.lost

    def lost_ues(self) -> list:
        """The UE ids whose agent has been declared lost."""
        return [k for k, node in enumerate(self.ue_nodes) if self.is_lost(node)]

    def live_states(self) -> dict:
        """``{ap_id: newest state}`` of the APs not lost."""
        return {a: self.states[a] for a, node in enumerate(self.ap_nodes)
                if not self.is_lost(node) and a in self.states}

    # --- the deadline -----------------------------------------------------------------------
    def on_time(self, step: int) -> bool:
        """Whether ``step``'s work was done by its deadline (module docstring of the node).

        Its inputs must have gone out by then, and unless the APs are event driven every
        live AP's state of ``step`` (or a later one) must have arrived by then.
        """
        deadline = self.pacer.deadline(step)
        if self.began_at > deadline:
            return False
        return self.event_driven_aps or all(
            self.state_at.get(a, (-1, 0.0))[0] >= step and self.state_at[a][1] <= deadline
            for a, node in enumerate(self.ap_nodes) if not self.is_lost(node))

    def serve(self, step: int):
        """Judge ``step`` at its deadline; ``(decisions booked since the last, live states)``."""
        self.late_inputs += int(self.began_at > self.pacer.deadline(step))
        self.pacer.record(step, late=not self.on_time(step))
        decisions, self.booked = self.booked, []
        return decisions, self.live_states()

    def report(self) -> dict:
        """The realtime keys of ``room_sim.json`` this core knows, in the report's order."""
        return {'late_steps': self.pacer.late, 'late_step_fraction': self.pacer.late_fraction,
                'ue_steps_skipped': int(sum(self.skipped.values())),
                'ue_steps_skipped_max': int(max(self.skipped.values(), default=0)),
                'first_late_steps': self.pacer.first_late,
                'late_inputs': self.late_inputs,
                'ap_state_delay_ms': percentiles_ms(self.ap_delays),
                'begin_lag_ms': percentiles_ms(self.lags),
                'association_wait_s': self.association_wait_s}


def percentiles_ms(seconds) -> dict:
    """p50 / p90 / p99 / max of ``seconds``, in ms (``None`` without values)."""
    if not seconds:
        return {'p50': None, 'p90': None, 'p99': None, 'max': None}
    ms = np.asarray(seconds) * 1e3
    p50, p90, p99 = np.percentile(ms, [50, 90, 99])
    return {'p50': float(p50), 'p90': float(p90), 'p99': float(p99), 'max': float(ms.max())}
