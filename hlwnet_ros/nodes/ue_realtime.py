"""A UE agent in realtime mode: sleep until its next update, act on the newest channel state.

The simulator follows the wall clock and does not wait for the agents
(:mod:`.realtime_pacing`). A UE only has work at its own updates (every few hundred ms
under MS-ATCNN), so its channel state does not wake the agent: each arriving state would
cost the process a wake-up, 100 a second, for nothing (on a 2-core host those wake-ups
are what makes the simulator late). The agent sleeps on a wall timer until shortly
before its next due step (step ``s`` begins at ``t0 + s P``, ``P = step_s / rtf``, with
``t0`` estimated from the states of steps >= 1 it has seen), then listens to its channel
state again; on the first state of a step at or after the due one it decides (for both
schedules: a late step still decides), publishes its
``UeFeedback`` with the effect step ``n`` (no modelled lag: the real one is the time the
messages take) and signals the handover at once. Handovers run asynchronously; while one
is in flight only the newest target waits. A controller-run agent applies each new
``HostAssignment`` as soon as it arrives, with the newest channel state it has.

``steps_skipped`` counts, over all updates, the steps from the due step to the step the
decision was taken at (0 when every update is on time).

``StepDone`` is a heartbeat here (the simulator's liveness check): every
:data:`HEARTBEAT_S` of wall time, at every update, carrying ``steps_skipped``.
``last-reported`` information uses whatever reports have arrived.

Before the run, the agent creates the service clients of every AP (admission, release
and, under MS-ATCNN, the update interval) and subscribes to its channel state only once
they are all matched: room_sim waits for that subscription, so no handover of the run
waits for a discovery, and no endpoint announcement interrupts the run.

The state machine (``t0``, the snapshots kept, when to update, when to wake) is the pure
core :class:`~hlwnet_ros.network.ue_realtime_step.RealtimeUeStep`; this mixin feeds it
the messages and the clock, and applies what it decides.
"""

import time

from hlwnet_ros.errors import ConfigError
from hlwnet_ros.network.ue_realtime_step import (  # noqa: F401 (re-exported constants)
    GO, HEARTBEAT_S, KEEP, KEEP_SNAPSHOTS, LISTEN, QUIET, WAKE_EARLY_STEPS, RealtimeUeStep)
from hlwnet_ros.network.ue_step import UeInputs
from hlwnet_ros.nodes import topics
from hlwnet_ros.nodes.conversions import raw_step


class RealtimeAgentMixin:
    """The realtime half of :class:`~.ue_agent.UeAgent` (methods prefixed ``rt_``)."""

    def init_realtime(self) -> None:
        """Realtime state, and the clients of every AP (created now, matched before step 0)."""
        self.realtime = self.params.realtime
        self.rt = RealtimeUeStep(self.params.n_steps, self.params.step_s / self.params.rtf,
                                 controlled=self.controlled, needs_network=self.needs_network)
        """The realtime state machine (the pure core)."""
        self._rt_timer = None
        self._rt_clients_since = time.monotonic()
        if not self.realtime:
            return
        if self.params.signalling_delay_s > 0 and self.get_clock().ros_time_is_active:
            raise ConfigError('parameter use_sim_time: in realtime mode a delayed handover '
                              'reply is held on a wall timer; start the agent with '
                              'use_sim_time:=false (hlwnet run does)')
        for a in range(self.params.n_aps):
            self.calls.client(self.signalling.admit_type, topics.admit_service(a))
            self.calls.client(self.signalling.release_type, topics.release_service(a))
            if getattr(self.decider, 'asks_msnn', False):
                self.calls.client(self.srv_type(topics.INTERVAL_TYPE),
                                  topics.interval_service(a))

    @property
    def steps_skipped(self) -> int:
        """Over all updates, the steps from the due step to the step decided at."""
        return self.rt.steps_skipped

    def rt_current_step(self) -> int:
        """The step the simulator is in now, from the clock (for stamps and heartbeats).

        Estimated from ``t0`` rather than by taking the pending channel states: decoding
        them would put a fraction of a millisecond into the handover legs being timed.
        """
        return self.rt.current_step(time.monotonic())

    def _rt_subscribe_when_ready(self) -> None:
        """Subscribe to the channel state once every client is matched (see the docstring)."""
        waited = time.monotonic() - self._rt_clients_since
        if not self.calls.all_ready() and waited < self.params.step_timeout_s:
            return
        if waited >= self.params.step_timeout_s:
            self.get_logger().warn(f'realtime: not every AP service was matched within '
                                   f'{self.params.step_timeout_s:g} s; going on')
        self.subscribe_channel_state()

    # --- inputs ---------------------------------------------------------------------------
    def rt_on_channel_state(self, msg) -> None:
        """Keep the newest channel state (worked on in ``tick``, once the queue is drained)."""
        if msg.ue_id == self.ue:
            self.rt.take_channel(msg.step, msg, time.monotonic())

    def rt_on_snapshot(self, data) -> None:
        """Keep the newest raw snapshots (decoded only when a decision needs one)."""
        self.rt.take_snapshot(raw_step(data), data)

    def rt_on_assignment(self, msg) -> None:
        """Apply a newer controller assignment at once (feedback, then the handover)."""
        if not self.rt.newer_assignment(msg.step):
            return
        if self.channel_sub is not None:
            self.deliver_pending(self.channel_sub)
        if not self.rt.apply_assignment(msg):  # nothing known of the UE yet: it waits
            return
        host = int(msg.hosts[self.ue])
        self._publish_feedback(int(msg.step), self.rt.latest, host, self.params.interval_s,
                               float(msg.decision_runtime_s), int(msg.step))
        self.decisions.queue([host], self.signalling.busy)
        self.rt_signal()

    # --- the step -------------------------------------------------------------------------
    def rt_tick(self) -> None:
        """Run from ``tick``: subscribe when ready, beat, work, then plan the next wake-up."""
        if self.channel_sub is None:
            self._rt_subscribe_when_ready()
            return
        if self.rt.beat_due(time.monotonic()):
            self._rt_heartbeat(self.rt_current_step())
        waiting = self.rt.pending_assignment()
        if waiting is not None:
            self.rt_on_assignment(waiting)
        self.rt_try()
        self._rt_plan_wake()

    def rt_try(self) -> None:
        """Work on the newest channel state, if it is new and its inputs are there.

        Run from ``tick``, after the loop delivered everything that had arrived: a callback
        per queued message would work through every stale step instead of skipping them.
        """
        attempt = self.rt.attempt(self.next_due, attached=self.host >= 0)
        if attempt.action != GO:
            return
        n = attempt.step
        self.core.inputs = UeInputs(channel=self.rt.latest)
        if self.needs_network:
            self.deliver_pending(self._snapshot_sub)  # it does not wake the loop by itself
        if attempt.needs_state:
            self.core.inputs.snapshots = self.rt.snapshots_of(n)
            if self._state(n) is None:
                self.set_subscription_waking(self._snapshot_sub, True)
                return  # its snapshot is still on the way (or a newer step comes first)
            self.set_subscription_waking(self._snapshot_sub, False)
        if not self._ready:
            self._wait_until_heard()
        self.rt.start(attempt, self.next_due)
        self._started = time.perf_counter()
        if attempt.due:
            self._decide(n)  # ends in rt_land (possibly after the MSNN call)
        else:
            self.rt_land(n)

    def rt_land(self, n: int) -> None:
        """Land the decision of step ``n`` now, start its handover, finish the step."""
        landed = self.decisions.land(n)
        if self.host < 0 and not self.signalling.busy and not self.decisions.targets:
            landed = [landed[-1] if landed else int(self.core.inputs.channel.host_ap)]
        self.decisions.queue(landed, self.signalling.busy)
        self.rt_signal()
        self._rt_finish(n, decided=bool(landed))

    def rt_signal(self) -> None:
        """Start the next handover unless one is in flight (it calls back when done)."""
        if self.signalling.busy:
            self.decisions.keep_newest()
            return
        channel = self.rt.latest
        if channel is None:
            return
        target = self.decisions.next_target(self.host)
        if target is None:
            return
        self._handover(int(channel.step), target, channel, self.rt_signal)

    def _rt_finish(self, n: int, decided: bool) -> None:
        if decided:
            self._rt_heartbeat(n, time.perf_counter() - self._started)
        self.rt.finish(n)
        self.core.inputs = UeInputs()
        self._rt_plan_wake()

    def _rt_heartbeat(self, n: int, compute_s: float = 0.0) -> None:
        """``StepDone`` of step ``n``: ``compute_s`` of an update, 0 for a plain beat."""
        self.rt.beat(time.monotonic())
        self.done_pub.publish(self._done_type(
            stamp=self.stamp_of(n), step=n, role=self._done_type.ROLE_UE,
            entity_id=self.ue, compute_s=compute_s, steps_skipped=self.rt.steps_skipped,
            feedback_sent=self.feedback_sent))

    # --- sleeping between updates ---------------------------------------------------------
    def _rt_plan_wake(self) -> None:
        """Listen to the channel state only when a state is needed, else sleep on a timer.

        Run after every pass of the loop (a composed graph ticks every node each pass); the
        core decides (:meth:`~hlwnet_ros.network.ue_realtime_step.RealtimeUeStep.plan_wake`).
        """
        if self.channel_sub is None:
            return
        self._rt_apply(self.rt.plan_wake(time.monotonic(), self.next_due,
                                         attached=self.host >= 0))

    def _rt_wake(self) -> None:
        """The due step should be near: take what arrived; listen, or sleep again."""
        self._rt_timer = None  # it fired (and is gone)
        self.deliver_pending(self.channel_sub)
        self._rt_apply(self.rt.woke(self.next_due))

    def _rt_apply(self, wake) -> None:
        """Apply a wake plan: the channel state's waking, the wake-up timer."""
        if wake.action == KEEP:
            return
        if wake.action == QUIET:
            self.set_subscription_waking(self.channel_sub, False)
            return
        self._rt_cancel_timer()
        if wake.action == LISTEN:
            self.set_subscription_waking(self.channel_sub, True)
            return
        self.set_subscription_waking(self.channel_sub, False)
        self._rt_timer = self.one_shot_timer(wake.seconds, self._rt_wake)

    def _rt_cancel_timer(self) -> None:
        if self._rt_timer is not None:
            self.cancel_timer(self._rt_timer)
            self._rt_timer = None
