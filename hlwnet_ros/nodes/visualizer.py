"""``visualizer``: the run as ROS markers, for RViz, Foxglove, Lichtblick and the bag.

Reads what the graph publishes anyway (the network snapshot for the UEs' positions and the
data rates, the per-step throughput for the hosts and the throughput, the handover events,
every ``StepDone`` for the lost-agent rule of :mod:`hlwnet_ros.viz.lost_agents`) and
publishes, in frame ``room``:

* ``/hlwnet/markers`` (``visualization_msgs/msg/MarkerArray``) and ``/hlwnet/ue_poses``
  (``geometry_msgs/msg/PoseArray``): one frame every ``marker_rate_hz`` of sim time and one
  at the last step (the step is 10 ms, so 10 Hz is one frame every 10 steps; a rate that
  does not divide the step rounds to the nearest whole number of steps, at least 1); a
  handover attempt that finishes after the last frame gets a frame of its own;
* ``/hlwnet/satisfaction`` (``std_msgs/msg/Float64``): every step's mean satisfaction
  ``min(rho C / R, 1)`` over the UEs, one sample per step (the Metrics message carries the
  running mean only).

Not part of the lockstep barrier: the simulator waits only for its throughput reader before
step 0 (``expect_visualizer``), so the lockstep results are those of a graph without it.
Building a frame is :class:`hlwnet_ros.viz.markers.MarkerScene` (pure); this node only
wires it to the topics.
"""

import collections
import time

import numpy as np

from hlwnet_ros.middleware import Node
from hlwnet_ros.nodes import topics
from hlwnet_ros.nodes.common import GraphNodeMixin
from hlwnet_ros.nodes.conversions import decode
from hlwnet_ros.nodes.process import main_for
from hlwnet_ros.nodes.run_params import declare_run_params

ARM_WAIT_S = 60.0
"""Longest wait for the handover-event writers before the throughput reader is created."""
WAIT_STEPS, WAIT_S = 20, 2.0
"""How long a frame waits for its snapshot (another writer: it may come later), in served
steps and in wall seconds."""


def frame_every(rate_hz: float, step_s: float) -> int:
    """Steps between two frames at ``rate_hz`` of sim time (nearest whole number, >= 1)."""
    return max(1, int(round(1.0 / (rate_hz * step_s))))


class Visualizer(GraphNodeMixin, Node):
    """The marker publisher (see the module docstring)."""

    def __init__(self, argv=None):
        super().__init__(topics.VISUALIZER_NODE, argv=argv)
        params = declare_run_params(self)
        self.init_graph_node(params)
        if params.realtime:  # background work, as the recorder's: the signalling path first
            from hlwnet_ros.nodes.priority import RECORDER_NICE, set_nice
            set_nice(RECORDER_NICE)
        rate = self.declare_parameter(
            'marker_rate_hz', 10.0, 'marker frames per second of sim time',
            lambda v: None if v > 0 else 'must be > 0').value
        self.lifetime_s = self.declare_parameter(
            'handover_marker_s', 1.0, 'sim seconds a handover marker stays').value
        self.every = frame_every(rate, params.step_s)
        fox_host = self.declare_parameter(
            'foxglove_host', '127.0.0.1', 'interface of the Foxglove WebSocket server').value
        fox_port = self.declare_parameter(
            'foxglove_port', -1, 'port of the Foxglove WebSocket server (-1: none, 0: any)',
            lambda v: None if -1 <= v <= 65535 else 'must be -1 (off) or a port 0..65535').value
        from hlwnet_ros.viz.lost_agents import LostAgents
        from hlwnet_ros.viz.markers import MarkerScene, Room
        self.scene = MarkerScene(Room.of(params.scenario), self.msg_type, self.lifetime_s)
        self.lost = LostAgents(params.n_ues, params.step_timeout_s, time.monotonic())
        self.n_steps = params.n_steps
        self.rates = None
        self.snapshots = {}
        """Decoded snapshots of frame steps not drawn yet, by step."""
        self._waiting = collections.deque()
        self._blocked_at = None
        """Throughput messages not handled yet (waiting for the rates or a snapshot)."""
        self.pending = []
        self.frames = 0
        self._last_frame_step = None
        self._last_input = None
        self._make_endpoints()
        self._armed_by = time.monotonic() + ARM_WAIT_S
        self._throughput_sub = None
        self._arm()
        self.foxglove = None
        self._forwarding = False
        if fox_port >= 0:
            from hlwnet_ros.viz.foxglove_server import LIVE_TOPICS, FoxgloveServer
            self._live_types = {t: topics.TYPES[t] for t in LIVE_TOPICS}
            self.foxglove = FoxgloveServer(self._live_types, fox_host, fox_port)
            self.get_logger().info(f'Foxglove WebSocket: ws://{fox_host}:{self.foxglove.port}')
        self.get_logger().info(f'one marker frame every {self.every} steps')

    def _make_endpoints(self) -> None:
        from hlwnet_ros.bags.cdr_peek import Peeker
        from hlwnet_ros.middleware.msg_types import registry
        from hlwnet_ros.viz.markers import HandoverMark
        self._mark = HandoverMark.of
        self._snapshot_type = self.msg_type(topics.TYPES[topics.SNAPSHOT])
        self._float_type = self.msg_type(topics.TYPES[topics.SATISFACTION])
        self.pubs = {name: self.create_publisher(topics.TYPES[name], name, topics.QOS[name])
                     for name in topics.VISUALIZER_TOPICS}
        qos = topics.RECORDER_QOS
        from hlwnet_ros.middleware.validation import message_validator
        self._check = message_validator(n_ues=self.params.n_ues, n_aps=self.params.n_aps)
        self._peek_snapshot = Peeker(registry(), topics.TYPES[topics.SNAPSHOT], ('step',))
        self.create_subscription(self._snapshot_type, topics.SNAPSHOT, self.on_snapshot, qos,
                                 raw=True)
        self._events_sub = self.create_subscription(
            topics.TYPES[topics.HANDOVER_EVENTS], topics.HANDOVER_EVENTS, self.on_event, qos,
            validate=self._check)
        done = topics.TYPES[topics.STEP_DONE]
        self._peek_done = Peeker(registry(), done, ('role', 'entity_id', 'step'))
        self._role_ue = self.msg_type(done).ROLE_UE
        self.create_subscription(done, topics.STEP_DONE, self.on_step_done, qos, raw=True)

    def _arm(self) -> None:
        """Read the throughput once every UE's event writer matched (or after a wait).

        room_sim holds step 0 until this reader is there, so no early handover is missed.
        """
        if self._throughput_sub is not None:
            return
        if self._events_sub.get_publisher_count() < self.params.n_ues and \
                time.monotonic() < self._armed_by:
            return
        self._throughput_sub = self.create_subscription(
            topics.TYPES[topics.THROUGHPUT], topics.THROUGHPUT, self.on_throughput,
            topics.RECORDER_QOS, validate=self._check)

    # --- inputs ----------------------------------------------------------------------------
    def on_snapshot(self, data) -> None:
        """Decode the snapshots of frame steps only (and the first, for the data rates)."""
        key = self._peek_snapshot.key(data)
        step = key[0] if key else None
        if self.rates is not None and step is not None and not self._frame_step(step):
            return
        msg = decode(self._snapshot_type, data, self.get_logger(), n_ues=self.params.n_ues,
                     n_aps=self.params.n_aps)
        if msg is None:
            return
        if self.rates is None:
            self.rates = np.asarray(msg.rates_mbps, dtype=float)
        if self._frame_step(int(msg.step)):
            self.snapshots[int(msg.step)] = msg
        self._drain()

    def on_step_done(self, data) -> None:
        """An agent's step report: it is alive."""
        key = self._peek_done.key(data)
        if key and key[0] == self._role_ue:
            self.lost.heard(int(key[1]), int(key[2]), time.monotonic())

    def on_event(self, msg) -> None:
        """A finished handover attempt: drawn in the next frame."""
        if 0 <= msg.ue_id < self.params.n_ues and -1 <= msg.to_ap < self.params.n_aps:
            self.pending.append(self._mark(msg))

    def on_throughput(self, msg) -> None:
        """A served step: its satisfaction sample, and a frame when one is due."""
        n = int(msg.step)
        if self.foxglove is not None and not self._forwarding:  # the run has started
            from hlwnet_ros.viz.foxglove_server import forward_topics
            forward_topics(self, self.foxglove, self._live_types)
            self._forwarding = True
        self.lost.served(n)
        self._waiting.append(msg)
        self._drain()

    def _drain(self) -> None:
        """Handle the waiting steps in order, as far as their rates and snapshots allow."""
        while self._waiting and self.rates is not None:
            n = int(self._waiting[0].step)
            snap = self.snapshots.pop(n, None)
            if snap is None and self._frame_step(n):
                self._blocked_at = self._blocked_at or time.monotonic()
                if len(self._waiting) <= WAIT_STEPS and \
                        time.monotonic() - self._blocked_at < WAIT_S:
                    return
                self.get_logger().warn(f'no snapshot of step {n}: its frame is skipped',
                                       throttle_duration_sec=1.0)
            for old in [s for s in self.snapshots if s < n]:
                del self.snapshots[old]
            self._blocked_at = None
            self._serve(self._waiting.popleft(), snap)

    def _serve(self, msg, snap) -> None:
        """The step's satisfaction sample; its frame when it has one."""
        from hlwnet_ros.viz.markers import satisfaction
        n = int(msg.step)
        sat = satisfaction(np.asarray(msg.throughput_mbps, dtype=float), self.rates)
        self.pubs[topics.SATISFACTION].publish(self._float_type(data=sat))
        if snap is None:
            return
        from hlwnet_ros.viz.markers import FrameInput
        pos = np.asarray(snap.positions_m, dtype=float).reshape(-1, 2)
        vel = np.asarray(snap.velocities_mps, dtype=float).reshape(-1, 2)
        self._last_input = FrameInput(
            step=n, time_s=n * self.params.step_s, positions=pos,
            hosts=np.asarray(msg.association, dtype=np.int64),
            network_throughput_mbps=float(msg.network_throughput_mbps), satisfaction=sat,
            lost=self.lost.lost(time.monotonic()), velocities=vel)
        self._publish_frame()

    def _frame_step(self, n: int) -> bool:
        return n % self.every == 0 or n == self.n_steps - 1

    def _publish_frame(self) -> None:
        inp = self._last_input
        inp.events, self.pending = self.pending, []
        markers, poses = self.scene.frame(inp)
        self.pubs[topics.MARKERS].publish(markers)
        self.pubs[topics.UE_POSES].publish(poses)
        self.frames += 1
        self._last_frame_step = inp.step

    def tick(self) -> None:
        """Arm the throughput reader; draw the attempts that finished after the last frame."""
        super().tick()
        self._arm()
        self._drain()
        if self.pending and self._last_frame_step == self.n_steps - 1:
            self._publish_frame()


main = main_for(Visualizer, topics.VISUALIZER_NODE)

if __name__ == '__main__':
    import sys
    sys.exit(main())
