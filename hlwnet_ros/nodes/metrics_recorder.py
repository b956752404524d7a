"""``metrics_recorder``: the run's metrics, live, and ``summary.json`` at the end.

Subscribes (reliable, keep-all) to the topology, the per-step throughput, the UE feedback,
the host assignments, the handover events, every ``StepDone`` and every AP state, and
computes the metrics as the engine does (:mod:`.live_metrics`). Every ``publish_every``
steps, and once at the end (``is_final``), it publishes ``/hlwnet/metrics``. When every
step's throughput has arrived, with every feedback and handover event it implies (or
``finish_timeout_s`` after the last step), it writes ``<output_dir>/summary.json`` with the
keys of ``hlwnet simulate``'s JSON plus a ``graph`` section (``complete`` says whether
everything arrived), and exits with code 0.

Recording hook: every received message also goes to each sink added with
:meth:`MetricsRecorder.add_sink` as ``sink.write(topic, msg, receive_ns)``; sinks are
closed (``sink.close()``) before the summary is written. With an ``output_dir`` the node
records the whole run into a bag there (:func:`~hlwnet_ros.bags.graph_recording.record_graph`:
every topic and the AP services' introspection events) and adds the bag's ``messages``,
``messages_by_topic``, ``lost_messages`` and ``lost_messages_by_topic`` to the summary; it
subscribes to ``/hlwnet/throughput`` (which room_sim waits for before step 0) only once it
has discovered every AP's event publishers, so the bag has every call. The summary also
has ``signalling_latency_ms`` / ``signalling_latency_sim_ms`` (per handover leg, p50/p90/p99;
see :mod:`.signalling_latency`), ``signalling_attempts`` (handovers measured) and
``initial_associations``.
"""

import json
import os
import time

from hlwnet_ros.middleware import Node
from hlwnet_ros.nodes import topics
from hlwnet_ros.nodes.common import GraphNodeMixin
from hlwnet_ros.nodes.conversions import decode
from hlwnet_ros.nodes.deciders import uses_controller
from hlwnet_ros.nodes.live_metrics import LiveMetrics
from hlwnet_ros.nodes.process import main_for
from hlwnet_ros.nodes.run_params import declare_run_params

SUMMARY_FILE = 'summary.json'
TAP_MATCH_WAIT_S = 60.0  # s; longest hold of the start for the APs' event publishers
REALTIME_GRACE_S = 0.5
"""Realtime: seconds after the last step's throughput for the last events to come in."""
LOCKSTEP_QUIET_S = 0.2
"""Lockstep: the record is complete only once nothing has arrived for this long: a busy
recorder's readers can still hold the last steps' feedback and StepDone after the last
throughput was taken (seen on rclpy, whose executor takes one topic's samples before
another's)."""


class MetricsRecorder(GraphNodeMixin, Node):
    """Live metrics and the run summary."""

    finishes = True

    def __init__(self, argv=None):
        super().__init__('metrics_recorder', argv=argv)
        params = declare_run_params(self)
        self.init_graph_node(params)
        self.output_dir = self.declare_parameter(
            'output_dir', '', "folder for summary.json ('' = none)").value
        self.publish_every = self.declare_parameter(
            'publish_every', 100, 'steps between two /hlwnet/metrics messages').value
        self.finish_timeout_s = self.declare_parameter(
            'finish_timeout_s', 10.0, 'seconds to wait for late reports after the last '
            'step').value
        self.start_timeout_s = self.declare_parameter(
            'start_timeout_s', 120.0, 'seconds to wait for the first served step (the graph '
            'coming up)').value
        if params.realtime:  # background work: the signalling path runs first
            from hlwnet_ros.nodes.priority import RECORDER_NICE, set_nice
            set_nice(RECORDER_NICE)
        self.cfg = params.run_config()
        self.controlled = uses_controller(params.policy)
        self.live = LiveMetrics(self.cfg, self.controlled)
        self.sinks = []
        self.summary = None
        self._last_step_at = None
        self._last_message_at = time.monotonic()
        self._last_throughput_at = None
        """When the newest served step arrived: heartbeats keep ``_last_message_at`` fresh in
        realtime, so a simulator gone quiet is noticed by this one."""
        self._created_at = time.monotonic()
        self._metrics_type = self.msg_type(topics.TYPES[topics.METRICS])
        self.metrics_pub = self.create_publisher(self._metrics_type, topics.METRICS,
                                                 topics.QOS[topics.METRICS])
        self._subscribe()
        self._bag = None
        if self.output_dir:
            from hlwnet_ros.bags.graph_recording import record_graph
            self._bag = record_graph(self, self.output_dir, params.n_ues, params.n_aps,
                                     visualizer=params.expect_visualizer)
        self._armed_by = time.monotonic() + TAP_MATCH_WAIT_S
        self._throughput_sub = None
        self._arm()
        self.get_logger().info(f'recording {params.n_ues} UEs, {self.cfg.n_steps} steps')

    def _subscribe(self) -> None:
        qos = topics.RECORDER_QOS
        handlers = {topics.TOPOLOGY: self.on_topology,
                    topics.FEEDBACK: self.on_feedback, topics.STEP_DONE: self.on_step_done,
                    topics.HANDOVER_EVENTS: self.on_event}
        if self.controlled:
            handlers[topics.ASSIGNMENT] = self.on_assignment
        from hlwnet_ros.middleware.validation import message_validator
        check = message_validator(n_ues=self.params.n_ues, n_aps=self.params.n_aps)
        self._check = check
        for topic, handler in handlers.items():
            self.create_subscription(topics.TYPES[topic], topic, self._recording(topic, handler),
                                     topics.QOS[topic] if topic == topics.TOPOLOGY else qos,
                                     validate=check)
        for a in range(self.params.n_aps):
            self.create_subscription(topics.AP_STATE_TYPE, topics.ap_state(a),
                                     self._recording(topics.ap_state(a), self.on_ap_state),
                                     qos, validate=check)
        self._snapshot_type = self.msg_type(topics.TYPES[topics.SNAPSHOT])
        self.create_subscription(self._snapshot_type, topics.SNAPSHOT, self.on_snapshot, qos,
                                 raw=True)

    def _arm(self) -> None:
        """Subscribe to the throughput once every AP's service events can be recorded.

        room_sim starts step 0 only when this reader is there, so the bag has every call
        and reply; after ``TAP_MATCH_WAIT_S`` it goes on without the missing ones.
        """
        if self._throughput_sub is not None:
            return
        if self._bag is not None and time.monotonic() < self._armed_by:
            from hlwnet_ros.bags.graph_recording import services_unmatched
            if services_unmatched(self):
                return
        self._throughput_sub = self.create_subscription(
            topics.TYPES[topics.THROUGHPUT], topics.THROUGHPUT,
            self._recording(topics.THROUGHPUT, self.on_throughput), topics.RECORDER_QOS,
            validate=self._check)

    # --- recording hook ------------------------------------------------------------------
    def add_sink(self, sink) -> None:
        """Also pass every received message to ``sink.write(topic, msg, receive_ns)``."""
        self.sinks.append(sink)

    def _recording(self, topic, handler):
        def callback(msg):
            self._last_message_at = time.monotonic()
            for sink in self.sinks:
                sink.write(topic, msg, time.time_ns())
            handler(msg)
        return callback

    # --- messages ------------------------------------------------------------------------
    def on_snapshot(self, data) -> None:
        """Only the first snapshot is decoded: the data rates are fixed for the run."""
        if self.live.rates_known and not self.sinks:
            return
        msg = decode(self._snapshot_type, data, self.get_logger(), n_ues=self.params.n_ues,
                     n_aps=self.params.n_aps)
        if msg is None:
            return
        for sink in self.sinks:
            sink.write(topics.SNAPSHOT, msg, time.time_ns())
        if not self.live.rates_known:
            self.live.set_rates(msg.rates_mbps)

    def on_throughput(self, msg) -> None:
        """A served step."""
        self.live.count_seq(topics.THROUGHPUT, 'room_sim', msg.seq)
        self.live.on_throughput(msg)
        n = int(msg.step)
        self._last_throughput_at = time.monotonic()
        if n == self.cfg.n_steps - 1:
            self._last_step_at = time.monotonic()
        if self.publish_every > 0 and (n + 1) % self.publish_every == 0:
            self._publish_metrics(n, final=False)

    def on_feedback(self, msg) -> None:
        """A UE's update."""
        self.live.count_seq(topics.FEEDBACK, int(msg.ue_id), msg.seq)
        self.live.on_feedback(msg)

    def on_assignment(self, msg) -> None:
        """A controller round."""
        self.live.count_seq(topics.ASSIGNMENT, 'lb_controller', msg.seq)
        self.live.on_assignment(msg)

    def on_event(self, msg) -> None:
        """A handover attempt."""
        self.live.count_seq(topics.HANDOVER_EVENTS, int(msg.ue_id), msg.seq)
        self.live.on_event(msg)

    def on_step_done(self, msg) -> None:
        """A node finished a step."""
        if msg.role == msg.ROLE_UE:
            node = topics.ue_node(msg.entity_id)
        elif msg.role == msg.ROLE_CONTROLLER:
            node = topics.CONTROLLER_NODE
        else:
            return
        self.live.count_seq(topics.STEP_DONE, node, msg.seq)
        self.live.on_done(node, int(msg.step))
        if msg.role == msg.ROLE_UE:
            self.live.expect_feedback(int(msg.entity_id), int(msg.feedback_sent))

    def on_ap_state(self, msg) -> None:
        """An AP's allocation of a step."""
        node = topics.ap_node(msg.ap_id)
        self.live.count_seq(topics.AP_STATE_TYPE, node, msg.seq)
        self.live.on_done(node, int(msg.step))

    # --- the end -------------------------------------------------------------------------
    def expected_nodes(self) -> list:
        """Every node whose step reports the recorder follows."""
        nodes = [topics.ue_node(k) for k in range(self.params.n_ues)]
        nodes += [topics.ap_node(a) for a in range(self.params.n_aps)]
        return nodes + ([topics.CONTROLLER_NODE] if self.controlled else [])

    def tick(self) -> None:
        """Finish once the record is complete, or when waiting for it has timed out."""
        super().tick()
        self._arm()
        if self.summary is not None:
            return
        lost = self.live.lost_nodes(self.expected_nodes())
        realtime = self.params.realtime
        missing = self.live.missing(lost, realtime=realtime) + self._frames_missing()
        idle = time.monotonic() - self._last_message_at
        # realtime nodes beat on (AP and UE heartbeats): there the grace after the last step
        quiet = realtime or idle >= LOCKSTEP_QUIET_S
        if not missing and quiet and (not realtime or time.monotonic() - self._last_step_at
                                      >= REALTIME_GRACE_S):
            self._finish(True, missing, lost)
        elif not missing:
            return
        elif self._last_step_at is not None and \
                time.monotonic() - self._last_step_at > self.finish_timeout_s:
            self._finish(False, missing, lost)
        elif self._last_throughput_at is None:
            # before step 0 the graph is still coming up (a composed 50-UE rclpy graph took
            # more than the 70 s below): as long as room_sim waits for it
            if time.monotonic() - self._created_at > self.start_timeout_s:
                self.get_logger().error(f'no served step within {self.start_timeout_s:g} s; '
                                        'writing what arrived')
                self._finish(False, missing, lost)
        elif time.monotonic() - self._last_throughput_at > \
                2 * self.params.step_timeout_s + self.finish_timeout_s:
            # by served steps, not by any message: realtime heartbeats go on while the last
            # step's throughput never comes (lost, or room_sim gone); a throughput is a
            # message too, so a graph gone silent ends here as well
            quiet_s = time.monotonic() - self._last_throughput_at
            self.get_logger().error(f'no served step for {quiet_s:.0f} s (nothing at all for '
                                    f'{idle:.0f} s; missing: {"; ".join(missing[:3])}); '
                                    'writing what arrived')
            self._finish(False, missing, lost)

    def _frames_missing(self) -> list:
        """The visualizer's frame of the last step, while the bag has not got it."""
        if self._bag is None or not self.params.expect_visualizer:
            return []
        from hlwnet_ros.nodes.conversions import step_ns
        last = step_ns(self.cfg.n_steps - 1, self.params.step_s)
        if self._bag.last_frame_ns is not None and self._bag.last_frame_ns >= last:
            return []
        return ['the marker frame of the last step']

    def _finish(self, complete: bool, missing, lost) -> None:
        # the final Metrics is in the bag too (it is written before the close)
        self._publish_metrics(self.live.steps_recorded() - 1, final=True)
        for sink in self.sinks:
            sink.close()
        from hlwnet_ros.engine.trials import summarize
        live = self.live
        self.summary = summarize(self.cfg, [live.result()])
        self.summary['graph'] = {
            'mode': self.params.mode, 'complete': complete, 'missing': missing,
            'steps_recorded': live.steps_recorded(), 'lost_nodes': lost,
            'live': live.running_summary(), 'handover_events': live.events,
            'association_changes': live.association_changes,
        }
        self.summary['signalling_latency_ms'] = live.signalling.summary_ms()
        self.summary['signalling_latency_sim_ms'] = live.signalling.summary_sim_ms()
        self.summary['signalling_attempts'] = live.signalling.count()
        self.summary['initial_associations'] = live.signalling.initial_associations
        if self._bag is not None and self._bag.report is not None:
            self.summary.update(self._bag.report)
        # what the checks kept out of the metrics and the bag (sender_checks)
        self.summary['dropped'] = {topics.RECORDER_NODE: self.checks.report()}
        if self.output_dir:
            os.makedirs(self.output_dir, exist_ok=True)
            path = os.path.join(self.output_dir, SUMMARY_FILE)
            with open(path, 'w', encoding='utf-8') as fh:
                json.dump(self.summary, fh, indent=2)
                fh.write('\n')
        (self.get_logger().info if complete else self.get_logger().error)(
            f'run recorded ({"complete" if complete else "INCOMPLETE: " + "; ".join(missing)})'
            f': throughput {self.summary["throughput_mbps"]:.2f} Mbps')
        time.sleep(0.2)  # let the reliable writer deliver the final Metrics
        self.exit_code = 0  # an incomplete record is in the summary; the run may be degraded

    def _publish_metrics(self, step: int, final: bool) -> None:
        values = self.live.running_summary()
        msg = self._metrics_type(stamp=self.stamp_of(max(step, 0)), step=max(step, 0),
                                 n_ues=self.params.n_ues, is_final=final, **values)
        self.metrics_pub.publish(msg)  # fills seq
        # Straight into the bag: a reader of its own topic would get the last ones only
        # after the bag is closed.
        for sink in self.sinks:
            sink.write(topics.METRICS, msg, time.time_ns())


main = main_for(MetricsRecorder, 'metrics_recorder')

if __name__ == '__main__':
    import sys
    sys.exit(main())
