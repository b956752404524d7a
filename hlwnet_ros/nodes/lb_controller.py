"""``lb_controller``: a network-centric policy (GT) deciding for all UEs at a fixed interval.

At every step it reads the snapshot (decoding it only at decision steps) and reports
``StepDone``; every ``interval_s`` (steps ``n`` with ``n % interval_steps == 0``, as the
engine's scheduler) it builds the engine's observation of the snapshot, runs the policy
and publishes a ``HostAssignment`` with the hosts, the measured runtime and the effect step
(``n`` + runtime lag). The policy's random stream is the trial's third generator
(``engine.trial_generators(seed)``), so GT makes the engine's random choices. For a
network-centric policy ``last-reported`` equals ``oracle`` (everyone reports at once), so
the snapshot is the controller's information. This is the only node that imports numba.

Realtime mode: snapshots are not waited for; after each pass of the loop the controller
takes the newest one, decides when it is due (``step >= next due``), so GT's real runtime
delays its assignment (the paper's "practical" case, measured), and sends a ``StepDone``
heartbeat every few steps.
"""

import time

import numpy as np

from hlwnet_ros.engine.observation import ObservationBuilder
from hlwnet_ros.engine.scheduler import lag_steps
from hlwnet_ros.engine.simulation import make_trial_policy
from hlwnet_ros.engine.world import trial_generators
from hlwnet_ros.errors import ConfigError
from hlwnet_ros.middleware import Node
from hlwnet_ros.nodes import topics
from hlwnet_ros.nodes.common import GraphNodeMixin
from hlwnet_ros.nodes.conversions import decode, i32_seq, raw_step, snapshot_state
from hlwnet_ros.nodes.process import main_for
from hlwnet_ros.nodes.run_params import declare_run_params


HEARTBEAT_STEPS = 10
"""Realtime: steps between two ``StepDone`` heartbeats of the controller."""


class LbController(GraphNodeMixin, Node):
    """Runs the run's network-centric policy for all UEs."""

    def __init__(self, argv=None):
        super().__init__('lb_controller', argv=argv)
        params = declare_run_params(self)
        self.init_graph_node(params)
        self.cfg = params.run_config()
        _, _, policy_rng = trial_generators(self.cfg.seed)
        self.policy = make_trial_policy(self.cfg, policy_rng)
        if self.policy.schedule != 'network':
            raise ConfigError(f'parameter policy: {params.policy!r} is user-centric; the UE '
                              'agents decide it, not lb_controller')
        self.observations = ObservationBuilder(params.condition_info)
        self.step = 0
        self._next_due = 0
        self._newest = None
        self._beat = -HEARTBEAT_STEPS
        self._candidates = []
        self._ready = False
        self._snapshot_type = self.msg_type(topics.TYPES[topics.SNAPSHOT])
        self._assign_type = self.msg_type(topics.TYPES[topics.ASSIGNMENT])
        self._done_type = self.msg_type(topics.TYPES[topics.STEP_DONE])
        self.assign_pub = self.create_publisher(self._assign_type, topics.ASSIGNMENT,
                                                topics.QOS[topics.ASSIGNMENT])
        self.done_pub = self.create_publisher(self._done_type, topics.STEP_DONE,
                                              topics.QOS[topics.STEP_DONE])
        self.create_subscription(self._snapshot_type, topics.SNAPSHOT, self.on_snapshot,
                                 topics.QOS[topics.SNAPSHOT], raw=True)
        self.subscribe_topology()
        self.get_logger().info(f'{params.policy} for {params.n_ues} UEs every '
                               f'{self.cfg.interval_steps} steps')

    def step_window(self, topic: str):
        """Lockstep: the snapshot of the step this controller works on (or the next)."""
        return self.step, self.step + 1

    def on_snapshot(self, data) -> None:
        """The step's snapshot: decide if due, then report the step done."""
        n = raw_step(data)
        if self.params.realtime:
            if n >= self.step and (self._newest is None or n >= raw_step(self._newest)):
                self._newest = data  # taken in tick, once the loop has drained the queue
            return
        if n != self.step:
            return
        started = time.perf_counter()
        if n % self.cfg.interval_steps == 0:
            msg = decode(self._snapshot_type, data, self.get_logger(),
                         n_ues=self.params.n_ues, n_aps=self.params.n_aps)
            if msg is None:
                return  # a malformed copy; the simulator's own one follows
            if not self._ready:
                self._wait_until_heard()
            self._decide(snapshot_state(msg))
        self.done_pub.publish(self._done_type(
            stamp=self.stamp_of(n), step=n, role=self._done_type.ROLE_CONTROLLER,
            entity_id=0, compute_s=time.perf_counter() - started))
        self.step = n + 1

    def tick(self) -> None:
        """Realtime: work on the newest snapshot received."""
        super().tick()
        if self._newest is None:
            return
        data, self._newest = self._newest, None
        n = raw_step(data)
        started = time.perf_counter()
        due = n >= self._next_due
        if due:
            msg = decode(self._snapshot_type, data, self.get_logger(),
                         n_ues=self.params.n_ues, n_aps=self.params.n_aps)
            if msg is None:
                return
            if not self._ready:
                self._wait_until_heard()
            self._decide(snapshot_state(msg))
            self._next_due = n + self.cfg.interval_steps
        if due or n >= self.params.n_steps - 1 or n - self._beat >= HEARTBEAT_STEPS:
            self._beat = n
            self.done_pub.publish(self._done_type(
                stamp=self.stamp_of(n), step=n, role=self._done_type.ROLE_CONTROLLER,
                entity_id=0, compute_s=time.perf_counter() - started))
        self.step = n + 1

    def _wait_until_heard(self) -> None:
        """Before the first assignment: every agent (and the recorder) reads it."""
        want = self.params.n_ues + 1 + int(self.params.expect_recorder)
        deadline = time.monotonic() + self.params.step_timeout_s
        while self.assign_pub.get_subscription_count() < want and time.monotonic() < deadline:
            time.sleep(0.002)
        self._ready = True

    def _decide(self, state) -> None:
        ues = np.arange(self.params.n_ues)
        obs = self.observations.build(state, state.association, ues)
        start = time.perf_counter()
        decision = self.policy.decide(obs, ues)
        runtime = time.perf_counter() - start
        effect = state.step + lag_steps(self._delay_s(runtime), self.params.step_s)
        self.assign_pub.publish(self._assign_type(
            stamp=self.stamp_of(state.step), step=state.step, n_ues=len(ues),
            hosts=i32_seq(decision.hosts), policy=self.params.policy,
            decision_runtime_s=runtime, iterations=int(decision.info.get('gt_passes', 0)),
            effect_step=effect))

    def _delay_s(self, runtime_s: float) -> float:
        lag = self.params.runtime_lag
        if lag == 'ideal':
            return 0.0
        if lag == 'measured':
            return runtime_s
        return float(self.policy.ji2024_runtime_s(self.params.n_ues))


main = main_for(LbController, 'lb_controller')

if __name__ == '__main__':
    import sys
    sys.exit(main())
