"""``room_sim``: the physical world of the run, and the lockstep clock.

Owns physics, mobility and traffic (the engine's :class:`~hlwnet_ros.engine.world.World`
inside a :class:`~.sim_runner.GraphTrialRunner`). Each step ``n``:

1. publishes ``/clock``, the ``NetworkSnapshot`` and every ``/ue_<k>/channel_state``
   (with the association in effect before this step's landings);
2. **UE phase**: waits until every UE agent (and ``lb_controller``) sent ``StepDone`` for
   ``n``, each UE that was due its ``UeFeedback`` and a controller its ``HostAssignment``;
3. publishes ``StepDone`` (role simulator) on ``/hlwnet/ues_done``;
4. **AP phase**: waits for every ``/ap_<k>/state`` of ``n``;
5. books the decisions, lands them, computes each UE's throughput from the APs' shares,
   publishes ``StepThroughput`` and advances the world.

A node that misses a phase for ``step_timeout_s`` is declared lost (logged, and reported
in ``room_sim.json``); the run goes on without it: a lost UE agent's UE, and every UE of a
lost AP, get zero throughput from then on. Before step 0 it waits (up to
``start_timeout_s``) until every expected endpoint is matched. It exits after the last step.

``mode = realtime``: no barrier; the wall clock paces the steps and each is served at its
deadline with what has arrived (:mod:`.realtime_pacing`).

The step's state machines are pure cores: lockstep's phases, expected reports and decisions
are :class:`~hlwnet_ros.network.lockstep_step.LockstepStep`, realtime's bookkeeping is
:class:`~hlwnet_ros.network.realtime_step.RealtimeStep`. This node declares the parameters,
creates the endpoints, turns each message into a call on its core and publishes what the
core says. Its own ``phase``: ``'start'`` (waiting for the graph), ``'steps'``,
``'finishing'`` (lingering after the last step), ``'done'``.
"""

import json
import os
import time

import numpy as np

from hlwnet_ros.errors import HlwnetError
from hlwnet_ros.middleware import Node
from hlwnet_ros.network.lockstep_step import (AP_STATE, APS, ASSIGNMENT, DONE, FEEDBACK, UES,
                                              LockstepStep, assignment_decision,
                                              feedback_decision)
from hlwnet_ros.nodes import topics
from hlwnet_ros.nodes.common import (UNKNOWN_NODE, GraphNodeMixin, endpoint_node_name,
                                     graph_node_names)
from hlwnet_ros.nodes.conversions import (ap_view, channel_state_msg, f64_seq, i32_seq,
                                          snapshot_msg, u8_seq)
from hlwnet_ros.nodes.deciders import AGENT_DECIDERS, uses_controller
from hlwnet_ros.nodes.process import main_for
from hlwnet_ros.nodes.realtime_pacing import RealtimeSimMixin
from hlwnet_ros.nodes.run_params import declare_run_params
from hlwnet_ros.nodes.sim_runner import GraphTrialRunner

REPORT_FILE = 'room_sim.json'


class RoomSim(RealtimeSimMixin, GraphNodeMixin, Node):
    """The simulator node (see the module docstring)."""

    finishes = True

    def __init__(self, argv=None):
        super().__init__('room_sim', argv=argv)
        params = declare_run_params(self)
        self.init_graph_node(params)
        self.output_dir = self.declare_parameter(
            'output_dir', '', "folder for room_sim.json ('' = none)").value
        self.start_timeout_s = self.declare_parameter(
            'start_timeout_s', 120.0, 'seconds to wait for the graph before step 0').value
        self.linger_s = self.declare_parameter(
            'linger_s', 1.0, 'seconds to keep delivering after the last step').value
        self.start_delay_s = self.declare_parameter(
            'start_delay_s', 0.0, 'seconds to hold step 0 once the graph is matched '
            '(a window for checks)').value
        self._matched_at = None
        self.cfg = params.run_config()
        self.runner = GraphTrialRunner(
            self.cfg, self.cfg.seed, follow_aps=params.realtime or params.signalling_delay_s > 0,
            check_schedule=not params.realtime)
        self.controlled = uses_controller(params.policy)
        self.ue_nodes = [topics.ue_node(k) for k in range(params.n_ues)]
        self.ap_nodes = [topics.ap_node(a) for a in range(params.n_aps)]
        self.controller = topics.CONTROLLER_NODE if self.controlled else None
        self.lockstep = None if params.realtime else LockstepStep(
            self.ue_nodes, self.ap_nodes, self.controller, params.step_timeout_s)
        self.phase = 'start'
        self._created = time.monotonic()
        self._finish_at = None
        self._wall = {'first_step': None, 'last_step': None}
        self._step_wall_s = []
        self._step_started = 0.0
        self.init_realtime()
        self._make_endpoints()
        self._publish_topology()
        self.get_logger().info(f'{params.mode}: {params.n_ues} UEs, {params.n_aps} APs, '
                               f'{params.policy}, '
                               f'{self.runner.n_steps} steps; waiting for the graph')

    # --- endpoints ----------------------------------------------------------------------
    def _make_endpoints(self) -> None:
        p, qos, types = self.params, topics.QOS, topics.TYPES
        self._types = {name: self.msg_type(types[name]) for name in
                       (topics.SNAPSHOT, topics.THROUGHPUT, topics.UES_DONE, topics.TOPOLOGY)}
        self._clock_type = self.msg_type(topics.CLOCK_TYPE)
        self._channel_type = self.msg_type(topics.CHANNEL_STATE_TYPE)
        self.pubs = {name: self.create_publisher(self._types[name], name, qos[name])
                     for name in self._types}
        self.clock_pub = self.create_publisher(self._clock_type, topics.CLOCK,
                                               qos[topics.CLOCK])
        self.channel_pubs = [self.create_publisher(self._channel_type,
                                                   topics.channel_state(k),
                                                   topics.CHANNEL_STATE_QOS)
                             for k in range(p.n_ues)]
        from hlwnet_ros.middleware.validation import message_validator
        check = message_validator(n_ues=p.n_ues, n_aps=p.n_aps)
        self.subs = {
            topics.STEP_DONE: self.create_subscription(
                types[topics.STEP_DONE], topics.STEP_DONE, self.on_step_done,
                qos[topics.STEP_DONE], validate=check),
            topics.FEEDBACK: self.create_subscription(
                types[topics.FEEDBACK], topics.FEEDBACK, self.on_feedback,
                qos[topics.FEEDBACK], validate=check)}
        if self.controlled:
            self.subs[topics.ASSIGNMENT] = self.create_subscription(
                types[topics.ASSIGNMENT], topics.ASSIGNMENT, self.on_assignment,
                qos[topics.ASSIGNMENT], validate=check)
        self.ap_subs = [self.create_subscription(topics.AP_STATE_TYPE, topics.ap_state(a),
                                                 self.on_ap_state, topics.AP_STATE_READER_QOS,
                                                 validate=check)
                        for a in range(p.n_aps)]

    def _publish_topology(self) -> None:
        from hlwnet_ros.physics.geometry import ap_positions, ap_types
        sc = self.params.scenario
        self.pubs[topics.TOPOLOGY].publish(self._types[topics.TOPOLOGY](
            stamp=self.stamp_of(0), n_aps=sc.n_aps, n_ues=self.params.n_ues,
            wifi_index=sc.wifi_index, ap_positions_m=f64_seq(ap_positions(sc)),
            ap_types=u8_seq(ap_types(sc)), room_length_m=sc.room_length_m,
            room_width_m=sc.room_width_m, room_height_m=sc.room_height_m, step_s=sc.step_s,
            scenario_name=sc.name, physics_hash=sc.physics_hash(),
            scenario_json=json.dumps(sc.to_dict(), sort_keys=True),
            run_json=json.dumps(self.cfg.to_dict(), sort_keys=True, default=str)))

    # --- what the graph must offer before step 0 ----------------------------------------
    def unmatched(self) -> list:
        """The endpoint matches still missing before step 0, as readable strings."""
        p = self.params
        rec = int(p.expect_recorder)
        bag = rec * bool(self.output_dir)  # the recorder's bag also reads these raw
        needs_snapshot = getattr(AGENT_DECIDERS.get(p.policy), 'needs_network', False)
        want_readers = [(pub, 1 + bag, f'readers of {topics.channel_state(k)} (ue_{k})')
                        for k, pub in enumerate(self.channel_pubs)]
        want_readers += [
            (self.pubs[topics.SNAPSHOT], p.n_ues * needs_snapshot + int(self.controlled)
             + p.n_aps * (p.scenario.allocation == 'pf') + rec, topics.SNAPSHOT),
            (self.pubs[topics.UES_DONE], p.n_aps + bag, f'{p.n_aps + bag} readers of '
             f'{topics.UES_DONE}')]
        out = [f'{what} ({count}/{n} matched)' for pub, n, what in want_readers
               if (count := self._graph_readers(pub, n)) < n]
        out += self._throughput_readers_missing()
        want_writers = [(self.subs[topics.STEP_DONE], p.n_ues + int(self.controlled)),
                        (self.subs[topics.FEEDBACK], p.n_ues)]
        if self.controlled:
            want_writers.append((self.subs[topics.ASSIGNMENT], 1))
        out += [f'{n} writers on {sub.topic_name} ({sub.get_publisher_count()} matched)'
                for sub, n in want_writers if sub.get_publisher_count() < n]
        out += [f'the writer of {topics.ap_state(a)} (ap_{a})'
                for a, sub in enumerate(self.ap_subs) if sub.get_publisher_count() < 1]
        return out

    def _graph_readers(self, pub, want: int) -> int:
        """Matched readers of ``pub`` that belong to this graph (at most what is matched).

        A user's listener on the topic is matched too: counted, it would stand in for a
        graph reader that is not there yet (the recorder's, say) and step 0 would begin
        without it. The node names are asked only once the count alone would pass.
        """
        count = pub.get_subscription_count()
        if count < want:
            return count
        ours = graph_node_names(self.params.n_ues, self.params.n_aps)
        foreign = [name for name in map(endpoint_node_name,
                                        self.get_subscriptions_info_by_topic(pub.topic_name))
                   if name not in ours and name != UNKNOWN_NODE]
        return count - len(foreign)

    def _throughput_readers_missing(self) -> list:
        """The recorder's and the visualizer's throughput readers, by node name.

        Both create that reader last (once the rest of their inputs matched), so step 0
        waits for it; by name, since any other reader (a probe, ``ros2 topic echo``)
        must not stand in for theirs.
        """
        p = self.params
        want = [topics.RECORDER_NODE] * p.expect_recorder + \
            [topics.VISUALIZER_NODE] * p.expect_visualizer
        if not want or self.pubs[topics.THROUGHPUT].get_subscription_count() < len(want):
            return [f'the reader of {topics.THROUGHPUT} of {n}' for n in want]
        readers = set(map(endpoint_node_name,
                          self.get_subscriptions_info_by_topic(topics.THROUGHPUT)))
        return [f'the reader of {topics.THROUGHPUT} of {n}' for n in want if n not in readers]

    # --- reports from the graph ----------------------------------------------------------
    @property
    def core(self):
        """The mode's core: :class:`LockstepStep` or :class:`RealtimeStep` (lost nodes)."""
        return self.rt if self.realtime else self.lockstep

    def step_window(self, topic: str):
        """Lockstep: reports of the step the barrier is in (or the next)."""
        step = self.lockstep.step or 0
        return step, step + 1

    def on_step_done(self, msg) -> None:
        """A node finished its part of a step."""
        if self.realtime:
            self.rt_on_step_done(msg)
        elif msg.role == msg.ROLE_UE:
            self.lockstep.report(msg.step, DONE, topics.ue_node(msg.entity_id))
        elif msg.role == msg.ROLE_CONTROLLER:
            self.lockstep.report(msg.step, DONE, topics.CONTROLLER_NODE)

    def on_feedback(self, msg) -> None:
        """A UE reported its update (its decision)."""
        if self.realtime:
            self.rt_on_feedback(msg)
            return
        self.lockstep.report(msg.step, FEEDBACK, topics.ue_node(msg.ue_id), feedback_decision(
            msg.ue_id, msg.host_ap, msg.next_interval_s, msg.decision_runtime_s,
            msg.effect_step))

    def on_assignment(self, msg) -> None:
        """The controller decided for all UEs."""
        if self.realtime:
            self.rt_on_assignment(msg)
            return
        self.lockstep.report(msg.step, ASSIGNMENT, topics.CONTROLLER_NODE, assignment_decision(
            self.params.n_ues, msg.hosts, msg.decision_runtime_s, msg.effect_step))

    def on_ap_state(self, msg) -> None:
        """An AP allocated the step."""
        if self.realtime:
            self.rt_on_ap_state(msg)
            return
        self.lockstep.report(msg.step, AP_STATE, topics.ap_node(msg.ap_id), msg)

    # --- the loop ------------------------------------------------------------------------
    def tick(self) -> None:
        """Advance the phase machine (runs after every spin)."""
        super().tick()
        if self.phase == 'start':
            self._start()
        elif self.phase == 'steps':
            self.rt_tick() if self.realtime else self._lockstep_tick()
        elif self.phase == 'finishing' and time.monotonic() >= self._finish_at:
            if self.realtime:  # the UEs' last heartbeats (steps skipped) came in meanwhile
                self._write_report(self.report())
            self.phase = 'done'
            self.exit_code = 0

    def _start(self) -> None:
        missing = self.unmatched()
        if not missing:
            self._matched_at = self._matched_at or time.monotonic()
            if time.monotonic() - self._matched_at < self.start_delay_s:
                return
            self._wall['first_step'] = time.monotonic()
            self.phase = 'steps'
            (self.rt_begin_run if self.realtime else self._begin_step)()
            return
        if time.monotonic() - self._created > self.start_timeout_s:
            raise HlwnetError(f'the graph did not come up within {self.start_timeout_s:g} s; '
                              f'missing: {"; ".join(missing[:10])}'
                              + (f' (+{len(missing) - 10} more)' if len(missing) > 10 else ''))

    def _publish_inputs(self) -> int:
        """Publish the current step's clock, snapshot and channel states; return the step."""
        runner = self.runner
        n = runner.world.step
        state = runner.world.state()
        hosts = runner.association.hosts.copy()
        now = self.stamp_of(n)
        self._step_started = time.perf_counter()
        self.clock_pub.publish(self._clock_type(clock=now))
        self.pubs[topics.SNAPSHOT].publish(snapshot_msg(self._types[topics.SNAPSHOT], state,
                                                        hosts, now))
        for k, pub in enumerate(self.channel_pubs):
            pub.publish(channel_state_msg(self._channel_type, state, k, hosts[k], now))
        return n

    # --- lockstep --------------------------------------------------------------------------
    def _begin_step(self) -> None:
        """Publish the step's clock, snapshot and channel states; open the UE phase."""
        n = self._publish_inputs()
        self.lockstep.begin(n, self.runner.scheduler.due(n))

    def _lockstep_tick(self) -> None:
        """Log the nodes the barrier gave up on; publish what a closed phase calls for."""
        lost, closed = self.lockstep.poll()
        if lost:
            self.get_logger().error(f'step {self.lockstep.step}: no report from '
                                    f'{", ".join(lost)} for '
                                    f'{self.lockstep.barrier.timeout_s:g} s; '
                                    'declared lost, going on without them')
        if closed == UES:
            n = self.lockstep.step
            done = self._types[topics.UES_DONE]
            self.pubs[topics.UES_DONE].publish(done(stamp=self.stamp_of(n), step=n,
                                                    role=done.ROLE_SIMULATOR))
        elif closed == APS:
            self._serve(self.lockstep.decisions, self.lockstep.ap_states())
            if self.runner.done:
                self._finish()
            else:
                self._begin_step()

    # --- serving (both modes) ----------------------------------------------------------------
    def _serve(self, decisions, ap_states: dict) -> int:
        """Perform the step with ``decisions`` and ``{ap_id: ApState}``; publish its throughput."""
        runner = self.runner
        hosts, shares = ap_view(ap_states, self.params.n_ues)
        shares[self.core.lost_ues()] = 0.0  # a UE whose agent is gone receives nothing
        n = runner.step_with(decisions, hosts, shares)
        self._step_wall_s.append(time.perf_counter() - self._step_started)
        thr = runner.last_throughput
        self.pubs[topics.THROUGHPUT].publish(self._types[topics.THROUGHPUT](
            stamp=self.stamp_of(n), step=n, n_ues=len(thr), throughput_mbps=f64_seq(thr),
            association=i32_seq(runner.last_hosts), network_throughput_mbps=float(thr.sum())))
        return n

    def _finish(self) -> None:
        self._wall['last_step'] = time.monotonic()
        report = self.report()
        self.get_logger().info(
            f'served {report["steps_served"]} steps in {report["lockstep_wall_s"]:.2f} s; '
            f'throughput {report["throughput_mbps"]:.2f} Mbps; lost: '
            f'{", ".join(report["lost"]) or "none"}; association mismatches '
            f'{report["association_mismatches"]}')
        self._write_report(report)
        if self.realtime:
            self.rt.finish()
        self.phase = 'finishing'
        self._finish_at = time.monotonic() + self.linger_s

    def _write_report(self, report: dict) -> None:
        if self.output_dir:
            os.makedirs(self.output_dir, exist_ok=True)
            with open(os.path.join(self.output_dir, REPORT_FILE), 'w', encoding='utf-8') as fh:
                json.dump(report, fh, indent=2)

    def report(self) -> dict:
        """What the simulator saw of the run (room_sim.json)."""
        runner = self.runner
        result = runner.metrics.result(self.cfg.seed)
        wall = (self._wall['last_step'] or time.monotonic()) - (self._wall['first_step'] or 0)
        return {
            'steps_served': runner.steps_served, 'n_steps': runner.n_steps,
            'lockstep_wall_s': wall,
            'steps_per_s': runner.steps_served / wall if wall > 0 else None,
            'step_wall_us': _spread(self._step_wall_s),
            'lost': dict(self.core.lost),
            'association_mismatches': runner.association_mismatches,
            'effect_mismatches': runner.effect_mismatches,
            'schedule_mismatches': runner.schedule_mismatches,
            'stray_reports': 0 if self.realtime else self.lockstep.barrier.stray,
            'dropped': self.checks.report(),
            'throughput_mbps': result.throughput_mbps,
            'handovers': {'hho': result.hho, 'vho': result.vho},
            'signalling_delay_ms': self.params.signalling_delay_s * 1e3,
            'signalling_jitter_ms': self.params.signalling_jitter_s * 1e3,
            **self.rt_report(wall),
        }


def _spread(seconds) -> dict:
    """Median, min and max of step durations, microseconds (None when there are none)."""
    if not seconds:
        return {'median': None, 'min': None, 'max': None}
    us = np.asarray(seconds) * 1e6
    return {'median': float(np.median(us)), 'min': float(us.min()), 'max': float(us.max())}


main = main_for(RoomSim, 'room_sim')

if __name__ == '__main__':
    import sys
    sys.exit(main())
