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

The bookkeeping (deadlines, liveness, the newest AP states, the booked decisions, the
on-time judgement and the report's figures) is the pure core
:class:`~hlwnet_ros.network.realtime_step.RealtimeStep`; :class:`RealtimeSimMixin` turns
messages into its calls and publishes, times and logs for it.
"""

import time

from hlwnet_ros.errors import ConfigError
from hlwnet_ros.network.lockstep_step import assignment_decision, feedback_decision
from hlwnet_ros.network.realtime_step import RUNNING, RealtimeStep
from hlwnet_ros.nodes import topics
from hlwnet_ros.nodes.conversions import ap_view


class RealtimeSimMixin:
    """The realtime half of :class:`~.room_sim.RoomSim` (methods prefixed ``rt_``)."""

    def init_realtime(self) -> None:
        """Realtime state; room_sim's own clock must be the wall clock."""
        p = self.params
        self.realtime = p.realtime
        # with equal shares the APs publish only on change (access_point.RT_HEARTBEAT_S),
        # so a step's work is the simulator's own: it is late when begun past its deadline
        self.rt = RealtimeStep(self.ue_nodes, self.ap_nodes, self.controller, p.step_s, p.rtf,
                               event_driven_aps=p.scenario.allocation != 'pf',
                               timeout_s=p.step_timeout_s) if self.realtime else None
        self.scheduling = None
        """How the pacer's threads were scheduled (``SCHED_FIFO``, or why not)."""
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
            self.rt.heartbeat(topics.ue_node(msg.entity_id), time.monotonic(),
                              steps_skipped=int(msg.steps_skipped))
        elif msg.role == msg.ROLE_CONTROLLER:
            self.rt.heartbeat(topics.CONTROLLER_NODE, time.monotonic())

    def rt_on_feedback(self, msg) -> None:
        """A UE's decision: booked at the step being served when it arrived."""
        self.rt.on_decision(topics.ue_node(msg.ue_id), time.monotonic(), feedback_decision(
            msg.ue_id, msg.host_ap, msg.next_interval_s, msg.decision_runtime_s,
            msg.effect_step))

    def rt_on_assignment(self, msg) -> None:
        """The controller's decision: booked at the step being served when it arrived."""
        self.rt.on_decision(topics.CONTROLLER_NODE, time.monotonic(), assignment_decision(
            self.params.n_ues, msg.hosts, msg.decision_runtime_s, msg.effect_step))

    def rt_on_ap_state(self, msg) -> None:
        """Keep each AP's newest state, and when it arrived."""
        self.rt.on_ap_state(int(msg.ap_id), int(msg.step), msg, time.monotonic(),
                            self.runner.world.step)

    # --- pacing ---------------------------------------------------------------------------
    def rt_begin_run(self) -> None:
        """Publish step 0 and wait for the initial association (the clock starts after)."""
        self.rt.begin_run(time.monotonic())
        self._rt_publish_step()

    def rt_tick(self) -> None:
        """Run from ``tick``: start the clock once associated; then watch liveness."""
        if self.rt.phase == RUNNING:
            self.rt_check_lost()
        else:
            self.rt_try_start_clock()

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
        hosts, _ = ap_view(self.rt.live_states(), self.params.n_ues)
        waiting = self.rt.unattached(hosts)
        if waiting and not self.rt.association_timed_out(now):
            return
        if waiting:
            self.get_logger().warn(f'realtime: UEs {waiting} not attached after '
                                   f'{self.params.step_timeout_s:g} s; starting the clock')
        self.rt.start_clock(now)
        self._rt_fifo()
        self._wall['first_step'] = self.rt.pacer.t0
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

    def _rt_publish_step(self) -> int:
        """Publish the current step's inputs and announce it to the APs; return the step."""
        n = self._publish_inputs()
        self.rt.began(n, time.monotonic())
        done = self._types[topics.UES_DONE]
        self.pubs[topics.UES_DONE].publish(done(stamp=self.stamp_of(n), step=n,
                                                role=done.ROLE_SIMULATOR))
        return n

    def _rt_schedule_deadline(self, n: int) -> None:
        # an overdue deadline is served after one pass of the loop
        self.one_shot_timer(self.rt.pacer.deadline(n) - time.monotonic(), self._rt_due)

    def _rt_due(self) -> None:
        """The deadline of the current step: serve it, begin the next."""
        if self.rt.phase != RUNNING:
            return
        decisions, states = self.rt.serve(self.runner.world.step)
        self._serve(decisions, states)
        if self.runner.done:
            self._finish()
        else:
            self._rt_schedule_deadline(self._rt_publish_step())

    def rt_check_lost(self) -> None:
        """Declare lost the nodes silent for ``step_timeout_s`` (run from ``tick``)."""
        step = int(self.runner.world.step)
        lost = self.rt.check_lost(time.monotonic(), step)
        if lost:
            self.get_logger().error(f'step {step}: nothing from {", ".join(lost)} for '
                                    f'{self.params.step_timeout_s:g} s; declared lost, '
                                    'going on without them')

    def rt_report(self, wall_s: float) -> dict:
        """The mode's keys of ``room_sim.json`` (realtime figures are ``None`` in lockstep)."""
        p = self.params
        sim_s = self.runner.steps_served * p.step_s
        out = {'mode': p.mode, 'rtf_target': p.rtf if self.realtime else None,
               'rtf_achieved': sim_s / wall_s if wall_s > 0 and sim_s > 0 else None,
               'late_steps': None, 'late_step_fraction': None, 'ue_steps_skipped': 0}
        if self.realtime:
            out.update(self.rt.report(), scheduling=self.scheduling)
        return out
