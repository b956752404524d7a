"""room_sim in realtime mode: the wall clock paces the steps; nobody is waited for.

With target real-time factor ``rtf`` a step lasts ``P = step_s / rtf`` seconds of wall
clock. Step ``n`` *begins* at ``t0 + n P``: room_sim publishes ``/clock``, the snapshot, the
channel states and ``/hlwnet/ues_done`` (here: "step ``n`` has begun", which tells the
APs to publish their state of ``n``). Its *deadline* is ``t0 + (n + 1) P``: a one-shot wall
timer fires and room_sim serves step ``n`` with what has arrived:

* every ``UeFeedback`` / ``HostAssignment`` received since the previous step is booked at
  step ``n`` (no modelled lag: the runtime and the signalling are the real lag);
* each AP's newest ``ApState``: a UE is where its APs say it is, so a decision takes
  effect when its handover has been committed (the runner follows the APs);

then it begins step ``n + 1`` at once. The clock starts after the initial association:
room_sim publishes step 0, and once the APs report every live UE attached it sets ``t0``
so that step 0's deadline is that moment (:meth:`RealtimeSimMixin.rt_try_start_clock`).
room_sim never skips a step: when it falls behind,
the overdue steps are served back to back, as fast as the loop allows, and the achieved
real-time factor drops below the target.

**Late step.** Step ``n`` is *late* when its work was not done by its deadline
``t0 + (n + 1) P``: its inputs were published after the deadline, or (with proportional
fairness, where every AP allocates every step) some live AP's state of step ``n`` had not
been received by then. With equal shares an AP's state changes only with a handover, so
the APs publish it on change and as a heartbeat, and room_sim serves each step with the
newest state of every AP. ``late_step_fraction`` = late steps / steps
served; the schedule is absolute, so once room_sim is more than one period behind it,
every step is late until it has caught up (e.g. all of them when the machine cannot hold
the target at all). ``rtf_achieved`` = simulated time served / wall time from the
beginning of step 0 to the serving of the last step (<= ``rtf``; equal when the last step
was served on time).

Diagnostics in ``room_sim.json``: ``first_late_steps``, ``late_inputs`` (steps begun after
their own deadline), ``begin_lag_ms`` (from a step's scheduled beginning to the
publication of its inputs), ``ap_state_delay_ms`` (from a step's beginning to the arrival
of each AP's state of that step: what makes steps late under proportional fairness when
it exceeds ``P``), ``association_wait_s`` and ``scheduling`` (``SCHED_FIFO`` once the
clock starts, or why not: :mod:`.priority`).

**Liveness.** A UE agent, the controller or an AP from which nothing (heartbeat
``StepDone``, feedback, assignment, AP state) has arrived for ``step_timeout_s`` is
declared lost, as in lockstep: its UEs get zero throughput from then on, the report names
it, and ``hlwnet run`` exits 3.
"""

import time

from hlwnet_ros.errors import ConfigError
from hlwnet_ros.nodes import topics
from hlwnet_ros.nodes.conversions import ap_view
from hlwnet_ros.nodes.sim_runner import GraphDecision

KEEP_LATE = 50
"""Late steps listed in the report (`first_late_steps`)."""


class RealtimePacer:
    """Deadlines of a realtime run and its late steps (see the module docstring).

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


class RealtimeSimMixin:
    """The realtime half of :class:`~.room_sim.RoomSim` (methods prefixed ``rt_``)."""

    def init_realtime(self) -> None:
        """Realtime state; room_sim's own clock must be the wall clock."""
        p = self.params
        self.realtime = p.realtime
        self.pacer = RealtimePacer(p.step_s, p.rtf) if self.realtime else None
        self._rt_decisions = []
        self._rt_states = {}
        self._rt_state_at = {}
        self._rt_heard = {}
        self._rt_skipped = {}
        self._rt_began_at = 0.0
        self._rt_ap_delays = []
        """Seconds from a step's beginning to the arrival of an AP's state of that step."""
        self._rt_late_inputs = 0
        self._rt_lags = []
        """Seconds from each step's scheduled beginning to its inputs' publication."""
        self.association_wait_s = None
        """Wall seconds from step 0's inputs to the clock's start (every UE attached)."""
        self.scheduling = None
        """How the pacer's threads were scheduled (``SCHED_FIFO``, or why not)."""
        # with equal shares the APs publish only on change (access_point.RT_HEARTBEAT_S),
        # so a step's work is the simulator's own: it is late when begun past its deadline
        self._aps_event_driven = p.scenario.allocation != 'pf'
        if self.realtime:
            self._rt_raise_priority()
        if self.realtime and self.get_clock().ros_time_is_active:
            raise ConfigError('parameter use_sim_time: in realtime mode room_sim paces the '
                              'steps by the wall clock and publishes /clock; start it with '
                              'use_sim_time:=false (hlwnet run does)')

    def _rt_raise_priority(self) -> None:
        """Ask the OS to run the pacer first (:mod:`.priority`; logged when not allowed)."""
        from hlwnet_ros.nodes.priority import SIMULATOR_NICE, set_nice
        error = set_nice(SIMULATOR_NICE)
        if error:
            self.get_logger().info(f'realtime: running at normal priority ({error})')

    # --- reports --------------------------------------------------------------------------
    def rt_on_step_done(self, msg) -> None:
        """A heartbeat: the sender is alive (a UE's carries its skipped steps)."""
        if msg.role == msg.ROLE_UE:
            self._rt_heard[topics.ue_node(msg.entity_id)] = time.monotonic()
            k = int(msg.entity_id)
            self._rt_skipped[k] = max(self._rt_skipped.get(k, 0), int(msg.steps_skipped))
        elif msg.role == msg.ROLE_CONTROLLER:
            self._rt_heard[topics.CONTROLLER_NODE] = time.monotonic()

    def rt_on_decision(self, node: str, msg) -> None:
        """A decision: booked at the step being served when it arrived."""
        self._rt_heard[node] = time.monotonic()
        if self.controlled and node != topics.CONTROLLER_NODE:
            return  # the agents echo the controller's hosts; its assignment is the decision
        if self.phase in ('associating', 'running') and not self.barrier.is_lost(node):
            self._rt_decisions.append(msg)

    def rt_on_ap_state(self, msg) -> None:
        """Keep each AP's newest state, and when it arrived."""
        a = int(msg.ap_id)
        now = time.monotonic()
        self._rt_heard[topics.ap_node(a)] = now
        old = self._rt_states.get(a)
        if old is None or msg.step >= old.step:  # one writer: the later arrival is newer
            self._rt_states[a] = msg
            self._rt_state_at[a] = (int(msg.step), now)
            if self.phase == 'running' and msg.step == self.runner.world.step:
                self._rt_ap_delays.append(now - self._rt_began_at)

    # --- pacing ---------------------------------------------------------------------------
    def rt_begin_run(self) -> None:
        """Publish step 0 and wait for the initial association (the clock starts after)."""
        now = time.monotonic()
        nodes = [topics.ue_node(k) for k in range(self.params.n_ues)]
        nodes += [topics.ap_node(a) for a in range(self.params.n_aps)]
        nodes += [topics.CONTROLLER_NODE] if self.controlled else []
        self._rt_heard = {node: now for node in nodes}
        self._rt_associating_since = now
        self.phase = 'associating'
        self._rt_publish_step()

    def rt_try_start_clock(self) -> None:
        """Start the wall clock once every live UE is attached (run from ``tick``).

        Every UE decides at step 0, so its first update is one burst of decisions,
        interval requests and admissions from every agent at once; on a small host it puts
        the simulator a hundred milliseconds behind the clock before the run has begun.
        Like a network whose users are associated before a measurement starts, the clock
        starts when the APs report every live UE attached (or after ``step_timeout_s``):
        step 0's deadline is then, and step 1 follows one period later.
        """
        self.rt_check_lost()
        now = time.monotonic()
        live_aps = [a for a in range(self.params.n_aps)
                    if not self.barrier.is_lost(topics.ap_node(a))]
        hosts, _ = ap_view({a: self._rt_states[a] for a in live_aps if a in self._rt_states},
                           self.params.n_ues)
        waiting = [k for k in range(self.params.n_ues)
                   if hosts[k] < 0 and not self.barrier.is_lost(topics.ue_node(k))]
        if waiting and now - self._rt_associating_since < self.params.step_timeout_s:
            return
        if waiting:
            self.get_logger().warn(f'realtime: UEs {waiting} not attached after '
                                   f'{self.params.step_timeout_s:g} s; starting the clock')
        self.pacer.start(now - self.pacer.period_s)
        self._rt_fifo()
        self._wall['first_step'] = self.pacer.t0
        self.association_wait_s = now - self._rt_associating_since
        self.phase = 'running'
        self._rt_schedule_deadline(0)

    def _rt_fifo(self) -> None:
        """From the first step on, the pacer goes first: its threads under SCHED_FIFO.

        The APs' signalling threads run under SCHED_FIFO (:mod:`.priority`), which no nice
        value outranks, so the pacer's do too, one level above theirs. In a composed graph
        these are the threads of every node (the APs and agents then leave them alone).
        """
        from hlwnet_ros.nodes.priority import SIMULATOR_FIFO_PRIORITY, set_fifo, \
            signalling_threads
        error = set_fifo(signalling_threads(), SIMULATOR_FIFO_PRIORITY)
        self.scheduling = 'SCHED_FIFO' if error is None else f'normal ({error})'
        if error:
            self.get_logger().info(f'realtime: pacer at its nice value ({error})')

    def _rt_begin(self) -> None:
        n = self._rt_publish_step()
        self._rt_lags.append(self._rt_began_at - self.pacer.begins(n))
        self._rt_schedule_deadline(n)

    def _rt_publish_step(self) -> int:
        """Publish the current step's inputs and announce it to the APs; return the step."""
        n = self._publish_inputs()
        self._rt_began_at = time.monotonic()
        done = self._types[topics.UES_DONE]
        self.pubs[topics.UES_DONE].publish(done(stamp=self.stamp_of(n), step=n,
                                                role=done.ROLE_SIMULATOR))
        return n

    def _rt_schedule_deadline(self, n: int) -> None:
        # an overdue deadline is served after one pass of the loop
        self.one_shot_timer(self.pacer.deadline(n) - time.monotonic(), self._rt_due)

    def _rt_due(self) -> None:
        """The deadline of the current step: serve it, begin the next."""
        if self.phase != 'running':
            return
        self._rt_serve()
        if self.runner.done:
            self._finish()
        else:
            self._rt_begin()

    def _rt_serve(self) -> None:
        n = self.runner.world.step
        live = [a for a in range(self.params.n_aps) if not self.barrier.is_lost(topics.ap_node(a))]
        deadline = self.pacer.deadline(n)
        self._rt_late_inputs += int(self._rt_began_at > deadline)
        on_time = self._rt_began_at <= deadline and (self._aps_event_driven or all(
            self._rt_state_at.get(a, (-1, 0.0))[0] >= n and self._rt_state_at[a][1] <= deadline
            for a in live))
        self.pacer.record(n, late=not on_time)
        states = {a: self._rt_states[a] for a in live if a in self._rt_states}
        hosts, shares = ap_view(states, self.params.n_ues)
        shares[self._lost_ues()] = 0.0
        self._serve_with(self._rt_booked(), hosts, shares)

    def _rt_booked(self) -> list:
        """The decisions that arrived since the last step, as :class:`GraphDecision`."""
        import numpy as np
        out = []
        for m in self._rt_decisions:
            if hasattr(m, 'hosts'):  # a HostAssignment: every UE
                out.append(GraphDecision(np.arange(self.params.n_ues),
                                         np.asarray(m.hosts, dtype=np.int64), None,
                                         float(m.decision_runtime_s), int(m.effect_step)))
            else:
                out.append(GraphDecision(np.array([m.ue_id]),
                                         np.array([m.host_ap], dtype=np.int64),
                                         np.array([m.next_interval_s]),
                                         float(m.decision_runtime_s), int(m.effect_step)))
        self._rt_decisions = []
        return out

    def rt_check_lost(self) -> None:
        """Declare lost the nodes silent for ``step_timeout_s`` (run from ``tick``)."""
        now, timeout = time.monotonic(), self.params.step_timeout_s
        lost = sorted(node for node, t in self._rt_heard.items()
                      if now - t > timeout and not self.barrier.is_lost(node))
        for node in lost:
            self.barrier.lost[node] = int(self.runner.world.step)
        if lost:
            self.get_logger().error(f'step {self.runner.world.step}: nothing from '
                                    f'{", ".join(lost)} for {timeout:g} s; declared lost, '
                                    'going on without them')

    def rt_report(self, wall_s: float) -> dict:
        """The mode's keys of ``room_sim.json`` (realtime figures are ``None`` in lockstep)."""
        p = self.params
        sim_s = self.runner.steps_served * p.step_s
        out = {'mode': p.mode, 'rtf_target': p.rtf if self.realtime else None,
               'rtf_achieved': sim_s / wall_s if wall_s > 0 and sim_s > 0 else None,
               'late_steps': None, 'late_step_fraction': None, 'ue_steps_skipped': 0}
        if self.realtime:
            out.update(late_steps=self.pacer.late, late_step_fraction=self.pacer.late_fraction,
                       ue_steps_skipped=int(sum(self._rt_skipped.values())),
                       ue_steps_skipped_max=int(max(self._rt_skipped.values(), default=0)),
                       first_late_steps=self.pacer.first_late,
                       late_inputs=self._rt_late_inputs,
                       ap_state_delay_ms=_percentiles_ms(self._rt_ap_delays),
                       begin_lag_ms=_percentiles_ms(self._rt_lags),
                       association_wait_s=self.association_wait_s,
                       scheduling=self.scheduling)
        return out


def _percentiles_ms(seconds) -> dict:
    """p50 / p90 / p99 / max of ``seconds``, in ms (``None`` without values)."""
    import numpy as np
    if not seconds:
        return {'p50': None, 'p90': None, 'p99': None, 'max': None}
    ms = np.asarray(seconds) * 1e3
    p50, p90, p99 = np.percentile(ms, [50, 90, 99])
    return {'p50': float(p50), 'p90': float(p90), 'p99': float(p99), 'max': float(ms.max())}
