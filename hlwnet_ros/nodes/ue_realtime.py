"""A UE agent in realtime mode: act on the newest channel state, never wait for the others.

The simulator follows the wall clock and does not wait for the agents
(:mod:`.realtime_pacing`), so an agent that falls behind skips steps: it always works on
the newest channel state it has (counting the steps it skipped), taken after each pass of
the loop. On that step it decides
when due (``step >= next due``, for both schedules: a late step still decides), publishes
its ``UeFeedback`` with the effect step ``n`` (no modelled lag: the real one is the time
the messages take) and signals the handover at once. Handovers run asynchronously while
the agent goes on with later steps; while one is in flight only the newest target waits.
A controller-run agent applies each new ``HostAssignment`` as soon as it arrives.

``StepDone`` is a heartbeat here (the simulator's liveness check): every
:data:`HEARTBEAT_STEPS` processed steps, at every update and for the last step, carrying
``steps_skipped``. ``last-reported`` information uses whatever reports have arrived.
The service clients of the :data:`PREFETCH_APS` strongest APs and the WiFi AP (and the
release client of the host) are created ahead of need, so a handover does not wait for
their discovery.
"""

import time

import numpy as np

from hlwnet_ros.errors import ConfigError
from hlwnet_ros.nodes.conversions import raw_step

HEARTBEAT_STEPS = 10
"""Processed steps between two ``StepDone`` heartbeats of a realtime agent."""
KEEP_SNAPSHOTS = 4
"""Raw snapshots kept (the newest steps): an agent decides on its channel state's step."""
PREFETCH_APS = 6
"""Admission clients made ahead of need, for the strongest APs and the WiFi AP: a client's
first use waits for its discovery (tens of ms across processes), which realtime measures."""


class RealtimeAgentMixin:
    """The realtime half of :class:`~.ue_agent.UeAgent` (methods prefixed ``rt_``)."""

    def init_realtime(self) -> None:
        """Realtime state; a wall clock is needed for delayed handover replies."""
        self.realtime = self.params.realtime
        self.steps_skipped = 0
        self._rt_latest = None
        self._rt_done = -1
        self._rt_beat = -HEARTBEAT_STEPS
        self._rt_busy = False
        self._rt_snapshots = {}
        self._rt_assigned = -1
        self._rt_waiting_assignment = None
        self._rt_prefetched = set()
        self._rt_prefetched_for = None
        if self.realtime and self.params.signalling_delay_s > 0 and \
                self.get_clock().uses_sim_time:
            raise ConfigError('parameter use_sim_time: in realtime mode a delayed handover '
                              'reply is held on a wall timer; start the agent with '
                              'use_sim_time:=false (hlwnet run does)')

    def rt_current_step(self) -> int:
        """The newest step this agent knows of."""
        return int(self._rt_latest.step) if self._rt_latest is not None else 0

    # --- inputs ---------------------------------------------------------------------------
    def rt_on_channel_state(self, msg) -> None:
        """Keep the newest channel state (worked on in ``tick``, once the queue is drained)."""
        if msg.ue_id != self.ue or msg.step <= self._rt_done:
            return
        if self._rt_latest is None or msg.step > self._rt_latest.step:
            self._rt_latest = msg
            self._heard_at = time.monotonic()
            if self._rt_waiting_assignment is not None:
                self.rt_on_assignment(self._rt_waiting_assignment)

    def rt_on_snapshot(self, data) -> None:
        """Keep the newest raw snapshots (decoded only when a decision needs one)."""
        step = raw_step(data)
        if step <= self._rt_done:
            return
        self._rt_snapshots.setdefault(step, []).append(data)
        for old in sorted(self._rt_snapshots)[:-KEEP_SNAPSHOTS]:
            del self._rt_snapshots[old]

    def rt_on_assignment(self, msg) -> None:
        """Apply a newer controller assignment at once (feedback, then the handover)."""
        if msg.step <= self._rt_assigned:
            return
        channel = self._rt_latest
        if channel is None:  # nothing known of the UE yet: apply with the first state
            self._rt_waiting_assignment = msg
            return
        self._rt_waiting_assignment = None
        self._rt_assigned = int(msg.step)
        host = int(msg.hosts[self.ue])
        self._publish_feedback(int(msg.step), channel, host, self.params.interval_s,
                               float(msg.decision_runtime_s), int(msg.step))
        self._rt_queue([host])
        self.rt_signal()

    # --- the step -------------------------------------------------------------------------
    def rt_try(self) -> None:
        """Work on the newest channel state, if it is new and its inputs are there.

        Run from ``tick``, after the loop delivered everything that had arrived: a callback
        per queued message would work through every stale step instead of skipping them.
        """
        channel = self._rt_latest
        if self._rt_busy or channel is None or channel.step <= self._rt_done:
            return
        n = int(channel.step)
        due = not self.controlled and n >= self.next_due
        self._inputs = {'channel': channel}
        if self.needs_network:
            self.deliver_pending(self._snapshot_sub)  # it does not wake the loop by itself
        if due and self.needs_network:
            self._inputs['snapshot'] = list(self._rt_snapshots.get(n, []))
            if self._state(n) is None:
                self.set_subscription_waking(self._snapshot_sub, True)
                return  # its snapshot is still on the way (or a newer step comes first)
            self.set_subscription_waking(self._snapshot_sub, False)
        if not self._ready:
            self._wait_until_heard()
        self._rt_busy = True
        self._started = time.perf_counter()
        if due:
            self._decide(n)  # ends in rt_land (possibly after the MSNN call)
        else:
            self.rt_land(n)

    def rt_land(self, n: int) -> None:
        """Land the decision of step ``n`` now, start its handover, finish the step."""
        landed = [host for effect, _, host in self._pending if effect <= n]
        self._pending = [p for p in self._pending if p[0] > n]
        if self.host < 0 and not self.signalling.busy and not self._targets:
            landed = [landed[-1] if landed else int(self._inputs['channel'].host_ap)]
        self._rt_queue(landed)
        self.rt_signal()
        self._rt_prefetch(self._inputs['channel'])
        self._rt_finish(n, decided=bool(landed))

    def _rt_prefetch(self, channel) -> None:
        """Create the clients a next handover may need (discovery runs meanwhile).

        Only when the host changed: each new client re-announces the process's endpoints
        (``ros_discovery_info``), which costs in a composed graph.
        """
        if self._rt_prefetched_for == self.host:
            return
        self._rt_prefetched_for = self.host
        from hlwnet_ros.nodes import topics
        sinr = np.asarray(channel.sinr_db, dtype=float)
        wanted = {('admit', int(a)) for a in np.argsort(-sinr)[:PREFETCH_APS]}
        wanted.add(('admit', self.params.scenario.wifi_index))
        if self.host >= 0:
            wanted.add(('release', self.host))
        for kind, a in wanted - self._rt_prefetched:
            if kind == 'admit':
                self.calls.client(self.signalling.admit_type, topics.admit_service(a))
            else:
                self.calls.client(self.signalling.release_type, topics.release_service(a))
        self._rt_prefetched |= wanted

    def _rt_queue(self, targets) -> None:
        self._targets += list(targets)
        if self.signalling.busy:
            self._targets = self._targets[-1:]

    def rt_signal(self) -> None:
        """Start the next handover unless one is in flight (it calls back when done)."""
        if self.signalling.busy:
            self._targets = self._targets[-1:]
            return
        while self._targets and self._targets[0] == self.host:
            self._targets.pop(0)
        if not self._targets or self._rt_latest is None:
            return
        channel = self._rt_latest
        self._handover(int(channel.step), self._targets.pop(0), channel, self.rt_signal)

    def _rt_finish(self, n: int, decided: bool) -> None:
        self.steps_skipped += n - self._rt_done - 1
        self._rt_done = n
        last = n >= self.params.n_steps - 1
        if decided or last or n - self._rt_beat >= HEARTBEAT_STEPS:
            self._rt_beat = n
            self.done_pub.publish(self._done_type(
                stamp=self.stamp_of(n), step=n, role=self._done_type.ROLE_UE,
                entity_id=self.ue, compute_s=time.perf_counter() - self._started,
                steps_skipped=self.steps_skipped))
        for old in [s for s in self._rt_snapshots if s <= n]:
            del self._rt_snapshots[old]
        self._inputs = {}
        self._rt_busy = False
