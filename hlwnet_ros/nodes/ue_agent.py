"""``ue_agent``: one UE (parameters ``ue_id``, ``policy``): its decisions and handovers.

Per step ``n`` (lockstep, :mod:`.room_sim` waits for every agent):

1. wait for its inputs: ``/ue_<k>/channel_state`` of step ``n``; if the UE is due and its
   policy needs the network, the snapshot (``oracle``) or the others' last feedback
   (``last-reported``); with a controller-run policy, the host assignment (the pure core
   :class:`~hlwnet_ros.network.ue_step.UeStep` keeps them and says when they are complete);
2. if due (the same schedule as the engine's :class:`~hlwnet_ros.engine.scheduler.
   Scheduler`), decide: its :mod:`decider <.deciders>` (ATCNN in numpy, MS-ATCNN asking
   the new host AP's MSNN), or the controller's host; publish ``UeFeedback`` with the host,
   the next interval and the effect step (``n`` + runtime lag);
3. land the decisions whose effect step is ``n``, oldest first: a changed host is a
   handover (:mod:`.handover`: admit at the target, release at the old AP); at step 0 the
   UE associates (with its landed host, else the simulator's SSS host);
4. publish ``StepDone``.

With an emulated backhaul delay a handover can still be pending when the step ends (the
target commits at a later step, :mod:`.handover`); the agent then finishes the step on its
old AP, ends the handover at the start of the commit step, and meanwhile queues only the
newest target. Realtime mode (the wall clock paces the simulator) is :mod:`.ue_realtime`.

Run: ``ros2 run hlwnet_ros ue_agent --ros-args -r __node:=ue_7 -p ue_id:=7 --params-file
run.yaml``.
"""

import time

import numpy as np

from hlwnet_ros.engine.scheduler import lag_steps
from hlwnet_ros.middleware import Node
from hlwnet_ros.network.decision_queue import DecisionQueue
from hlwnet_ros.network.ue_step import STATE, UeStep
from hlwnet_ros.nodes import topics
from hlwnet_ros.nodes.calls import ServiceCalls
from hlwnet_ros.nodes.common import GraphNodeMixin, check_id
from hlwnet_ros.nodes.conversions import (NetworkState, decode, feedback_row, observation,
                                          own_row_observation, raw_step, snapshot_state,
                                          state_observation)
from hlwnet_ros.nodes.deciders import make_decider, uses_controller
from hlwnet_ros.nodes.handover import HandoverSignalling
from hlwnet_ros.nodes.process import main_for
from hlwnet_ros.nodes.run_params import declare_run_params
from hlwnet_ros.nodes.ue_realtime import RealtimeAgentMixin
from hlwnet_ros.physics.capacity import capacity_mbps


class UeAgent(RealtimeAgentMixin, GraphNodeMixin, Node):
    """The decisions and handover signalling of one UE."""

    def __init__(self, argv=None):
        super().__init__('ue_agent', argv=argv)
        params = declare_run_params(self)
        self.init_graph_node(params)
        self.ue = check_id('ue_id', self.declare_parameter(
            'ue_id', -1, 'index of this UE (0-based)').value, params.n_ues, 'UE index')
        self.controlled = uses_controller(params.policy)
        self.decider = None if self.controlled else make_decider(params)
        self.schedule = 'network' if self.controlled else self.decider.schedule
        if self.schedule == 'network' and params.interval_steps is None:
            from hlwnet_ros.errors import ConfigError
            raise ConfigError(f'parameter interval_s: policy {params.policy!r} is '
                              'network-centric and needs an update interval > 0 s')
        self.needs_network = not self.controlled and self.decider.needs_network
        self.last_reported = params.condition_info == 'last-reported' and self.needs_network
        self.core = UeStep(self.ue, params.n_ues, params.n_steps, controlled=self.controlled,
                           needs_network=self.needs_network, last_reported=self.last_reported,
                           step_timeout_s=params.step_timeout_s,
                           service_timeout_s=params.service_timeout_s)
        """The lockstep step: its inputs, their completeness, the others' reports."""
        self.host = -1
        """Host AP as signalled to the APs (-1 before the initial association)."""
        self.decisions = DecisionQueue(
            params.step_s, params.interval_steps if self.schedule == 'network' else None)
        """When this UE decides and which handovers its decisions start (the pure core)."""
        self._host_before = -1
        self._ready = False
        self._started = 0.0
        self._make_endpoints()
        bag = params.expect_recorder and bool(self.declare_parameter(
            'output_dir', '', "the run's folder: with a bag recorded there, the clients "
            "publish their calls on <service>/_service_event ('' = no bag)").value)
        self.boost = None
        if params.realtime:  # the reply legs are timed: wait for them under SCHED_FIFO
            from hlwnet_ros.nodes.priority import CallBoost
            self.boost = CallBoost()
        self.calls = ServiceCalls(self, params.service_timeout_s, introspect=bag,
                                  on_busy=self.boost.set if self.boost else None)
        self.signalling = HandoverSignalling(self, self.calls, self.event_pub, self.ue,
                                             realtime=params.realtime)
        self.init_realtime()
        self.get_logger().info(f'UE {self.ue}: policy {params.policy} '
                               f'({"lb_controller" if self.controlled else "own decisions"})')

    def _make_endpoints(self) -> None:
        qos = topics.QOS
        self._feedback_type = self.msg_type(topics.TYPES[topics.FEEDBACK])
        self._done_type = self.msg_type(topics.TYPES[topics.STEP_DONE])
        self.feedback_pub = self.create_publisher(self._feedback_type, topics.FEEDBACK,
                                                  qos[topics.FEEDBACK])
        self.feedback_sent = 0
        """UeFeedback messages published (told in each StepDone)."""
        self.event_pub = self.create_publisher(topics.TYPES[topics.HANDOVER_EVENTS],
                                               topics.HANDOVER_EVENTS,
                                               qos[topics.HANDOVER_EVENTS])
        self.done_pub = self.create_publisher(self._done_type, topics.STEP_DONE,
                                              qos[topics.STEP_DONE])
        n_ues, n_aps = self.params.n_ues, self.params.n_aps
        from hlwnet_ros.middleware.validation import message_validator
        self.channel_sub = None
        if not self.params.realtime:  # realtime: once the AP services are matched
            self.subscribe_channel_state()
        if self.needs_network:
            self._snapshot_type = self.msg_type(topics.TYPES[topics.SNAPSHOT])
            self._snapshot_sub = self.create_subscription(
                self._snapshot_type, topics.SNAPSHOT, self.on_snapshot, qos[topics.SNAPSHOT],
                raw=True)
            # taken with the channel state instead of on arrival, which saves this process
            # a wake-up per step (a decision needs it only now and then)
            self.set_subscription_waking(self._snapshot_sub, False)
        if self.controlled:
            self.create_subscription(topics.TYPES[topics.ASSIGNMENT], topics.ASSIGNMENT,
                                     self.on_assignment, qos[topics.ASSIGNMENT],
                                     validate=message_validator(n_ues=n_ues, n_aps=n_aps))
        if self.last_reported:
            self.create_subscription(self._feedback_type, topics.FEEDBACK, self.on_feedback,
                                     qos[topics.FEEDBACK],
                                     validate=message_validator(n_ues=n_ues, n_aps=n_aps))
        self.subscribe_topology()

    @property
    def step(self) -> int:
        """The step this agent works on next (lockstep)."""
        return self.core.step

    def step_window(self, topic: str):
        """Lockstep: the step this agent works on (or the next); others' feedback: not ahead."""
        if topic == topics.FEEDBACK:
            return 0, self.step + 1
        return self.step, self.step + 1

    def subscribe_channel_state(self) -> None:
        """Subscribe to this UE's channel state (room_sim waits for this reader)."""
        from hlwnet_ros.middleware.validation import message_validator
        self.channel_sub = self.create_subscription(
            topics.CHANNEL_STATE_TYPE, topics.channel_state(self.ue), self.on_channel_state,
            topics.CHANNEL_STATE_READER_QOS,
            validate=message_validator(n_ues=self.params.n_ues, n_aps=self.params.n_aps))

    # --- inputs -----------------------------------------------------------------------
    def on_channel_state(self, msg) -> None:
        """This UE's channel state: the step's trigger."""
        if self.realtime:
            self.rt_on_channel_state(msg)
        elif msg.ue_id == self.ue and self.core.take_channel(msg.step, msg, time.monotonic()):
            if self.needs_network:
                self.deliver_pending(self._snapshot_sub)
            self._try_start()

    def on_snapshot(self, data) -> None:
        """Keep the raw snapshot of the current step (decoded only if a decision needs it)."""
        if self.realtime:
            self.rt_on_snapshot(data)
        elif self.core.take_snapshot(raw_step(data), data):
            # keep every candidate: a malformed one is dropped when decoded
            self._try_start()

    def on_assignment(self, msg) -> None:
        """The controller's hosts for the current step."""
        if self.realtime:
            self.rt_on_assignment(msg)
        elif self.core.take_assignment(msg.step, msg):
            self._try_start()

    def on_feedback(self, msg) -> None:
        """Another UE's report (``last-reported``): its row and when it reports next."""
        j = int(msg.ue_id)
        if j != self.ue:
            self.core.report(j, feedback_row(msg), int(msg.step),
                             self.decisions.interval_steps(msg.next_interval_s))
            if not self.realtime:  # realtime decides on whatever reports have arrived
                self._try_start()

    # --- the step -----------------------------------------------------------------------
    def due(self, step: int) -> bool:
        """Whether this UE decides at ``step`` (the engine's schedule)."""
        return self.decisions.due(step)

    @property
    def next_due(self) -> int:
        """The next step this UE decides at (its own schedule)."""
        return self.decisions.next_due

    def _inputs_complete(self) -> bool:
        """Ask the core; decode a snapshot first if the decision needs one, log its warnings."""
        core, now = self.core, time.monotonic()
        due = self.due(core.step)
        if due and self.needs_network and core.inputs.channel is not None:
            self._state(core.step)  # the first well-formed candidate that came, if any
        got = core.readiness(due, now)
        if got.waiting_for == STATE:
            self.set_subscription_waking(self._snapshot_sub, True)  # wake when it comes
        elif got.silent_s is not None:  # the controller is lost (room_sim hears us first)
            self.get_logger().warn(f'step {core.step}: no assignment from the controller in '
                                   f'{got.silent_s:.1f} s; keeping host {self.host}',
                                   throttle_duration_sec=5.0)
        elif got.late:
            self.get_logger().warn(f'step {core.step}: no report from UEs {list(got.late)}; '
                                   'deciding on their older reports', throttle_duration_sec=5.0)
        return got.ready

    def _try_start(self) -> None:
        if not self.core.can_start() or not self._inputs_complete():
            return
        if not self._ready:
            self._wait_until_heard()
        n = self.core.start()
        self._started = time.perf_counter()
        self._host_before = self.host  # what the simulator's channel state shows
        self.signalling.complete_due(n, lambda: self._run_step(n))

    def _run_step(self, n: int) -> None:
        """Decide if due, else just land (after any handover whose commit came)."""
        if self.due(n):
            self._decide(n)
        else:
            self._land(n)

    @property
    def current_step(self) -> int:
        """The step this agent is in: its sim time for the handover stamps."""
        return self.rt_current_step() if self.realtime else self.step

    def _wait_until_heard(self) -> None:
        """Before the first step: our writers reach the simulator (and the recorder)."""
        extra = int(self.params.expect_recorder)
        want = [(self.done_pub, 1 + extra), (self.feedback_pub, 1 + extra),
                (self.event_pub, extra)]
        if self.last_reported:
            want[1] = (self.feedback_pub, 1 + extra + self.params.n_ues - 1)
        deadline = time.monotonic() + self.params.step_timeout_s
        while time.monotonic() < deadline and any(
                pub.get_subscription_count() < n for pub, n in want):
            time.sleep(0.002)
        self._ready = True

    def _decide(self, n: int) -> None:
        if self.controlled:
            msg = self.core.inputs.assignment
            if msg is None:  # the controller is silent: report keeping the host
                keep = self.host if self.host >= 0 else int(self.core.inputs.channel.host_ap)
                self._decided(n, keep, self.params.interval_s, 0.0, n)
                return
            self._decided(n, int(msg.hosts[self.ue]), self.params.interval_s,
                          float(msg.decision_runtime_s), int(msg.effect_step))
            return
        obs = self._observation(n)
        t0 = time.perf_counter()
        host, interval = self.decider.decide(obs, self.ue)
        if interval is not None:
            self._decided(n, host, interval, time.perf_counter() - t0)
            return
        # MS-ATCNN: the new host's MSNN gives the interval
        sinr, theta, speed = self.decider.msnn_inputs(obs, self.ue, host)
        srv = self.srv_type(topics.INTERVAL_TYPE)
        request = srv.Request(stamp=self.stamp_of(n), step=n, ue_id=self.ue, sinr_db=sinr,
                              theta_rad=theta, speed_mps=speed)

        def answered(response):
            if response is None or not response.valid:
                self.get_logger().error(f'AP {host} gave no update interval at step {n}; '
                                        'deciding again at the next step')
                interval_s = self.params.step_s
            else:
                interval_s = float(response.interval_s)
            self._decided(n, host, interval_s, time.perf_counter() - t0)
        self.calls.call(srv, topics.interval_service(host), request, answered)

    def _observation(self, n: int):
        channel = self.core.inputs.channel
        if not self.needs_network:
            return self._own_row_observation(n, channel)
        state = self._state(n)
        if not self.last_reported:
            return state_observation(state)
        rows = self.core.observation_rows(n, lambda j: _state_row(state, j))
        return observation(n, state.time_s, rows, state.association,
                           lambda s: capacity_mbps(s, self.params.scenario))

    def _own_row_observation(self, n, channel):
        """Only this UE's row is known (policies that need no more read no more)."""
        return own_row_observation(n, n * self.params.step_s, channel, self.params.n_ues)

    def _state(self, n: int):
        """The network of step ``n`` from the first well-formed snapshot received (or None)."""
        inputs = self.core.inputs
        while inputs.state is None and inputs.snapshots:
            msg = decode(self._snapshot_type, inputs.snapshots.pop(0), self.get_logger(),
                         n_ues=self.params.n_ues, n_aps=self.params.n_aps)
            if msg is not None and msg.step == n:
                inputs.state = snapshot_state(msg)
                self.set_subscription_waking(self._snapshot_sub, False)
        return inputs.state

    def _decided(self, n, host, interval_s, runtime_s, effect=None) -> None:
        """Book the decision, report it, then land what is due."""
        if effect is None:
            effect = n + lag_steps(self._delay_s(runtime_s), self.params.step_s)
        self.decisions.book(n, host, interval_s, effect)
        self._publish_feedback(n, self.core.inputs.channel, host, interval_s, runtime_s,
                               effect)
        self._land(n)

    def _publish_feedback(self, n, ch, host, interval_s, runtime_s, effect) -> None:
        self.feedback_sent += 1
        self.feedback_pub.publish(self._feedback_type(
            stamp=self.stamp_of(n), step=n, ue_id=self.ue, n_aps=ch.n_aps, sinr_db=ch.sinr_db,
            rate_mbps=ch.rate_mbps, x_m=ch.x_m, y_m=ch.y_m, vx_mps=ch.vx_mps,
            vy_mps=ch.vy_mps, previous_host_ap=ch.host_ap, host_ap=host,
            next_interval_s=float(interval_s), decision_runtime_s=float(runtime_s),
            effect_step=effect))

    def _delay_s(self, runtime_s: float) -> float:
        lag = self.params.runtime_lag
        if lag == 'ideal':
            return 0.0
        if lag == 'measured':
            return runtime_s
        return self.decider.ji2024_runtime_s(self.params.n_ues)

    def _land(self, n: int) -> None:
        if self.realtime:
            self.rt_land(n)
            return
        landed = self.decisions.land(n)
        channel = self.core.inputs.channel
        if self.host < 0:  # step 0: associate with the final landed host, else SSS's
            landed = [landed[-1] if landed else int(channel.host_ap)]
        elif channel.host_ap != self._host_before:
            self.get_logger().warn(f'step {n}: the simulator has host {channel.host_ap}, '
                                   f'the APs {self._host_before}', throttle_duration_sec=5.0)
        self.decisions.queue(landed, self.signalling.busy)
        self._signal_next(n)

    def _signal_next(self, n) -> None:
        """Hand over to each target in turn (an unchanged host needs no signalling)."""
        if self.signalling.busy:  # pending until its commit step: only the newest waits
            self.decisions.keep_newest()
            self._finish_step(n)
            return
        target = self.decisions.next_target(self.host)
        if target is None:
            self._finish_step(n)
            return
        self._handover(n, target, self.core.inputs.channel, lambda: self._signal_next(n))

    def _handover(self, n, target, channel, then) -> None:
        """Start the handover to ``target``; ``then()`` when it ended or turned pending."""
        def moved(ok):
            if ok:
                self.host = target
        sinr = float(np.asarray(channel.sinr_db)[target])
        self.signalling.start(n, self.host, target, float(channel.rate_mbps), sinr, moved, then)

    def _finish_step(self, n: int) -> None:
        self.done_pub.publish(self._done_type(
            stamp=self.stamp_of(n), step=n, role=self._done_type.ROLE_UE, entity_id=self.ue,
            compute_s=time.perf_counter() - self._started, feedback_sent=self.feedback_sent))
        self.core.finish(n)

    def tick(self) -> None:
        """Drive service readiness waits and timeouts, and late reports."""
        super().tick()
        self.calls.poll()
        if self.realtime:
            self.rt_tick()
        elif self.core.waiting:
            self._try_start()


def _state_row(state: NetworkState, j: int):
    from hlwnet_ros.nodes.conversions import UeRow
    return UeRow(state.sinr_db[j], float(state.rates_mbps[j]), tuple(state.positions[j]),
                 tuple(state.velocities[j]))


main = main_for(UeAgent, 'ue_agent')

if __name__ == '__main__':
    import sys
    sys.exit(main())
