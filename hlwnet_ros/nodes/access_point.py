"""``access_point``: one AP of the network (parameter ``ap_id``; 16 = WiFi in ji2024).

Serves ``/ap_<k>/admit_handover`` (the first leg of a handover, or a UE's initial
association), ``/ap_<k>/release`` (the last leg) and ``/ap_<k>/get_update_interval`` (the
MSNN of this AP's type, MODEL.md section 8.1). It keeps the set of attached UEs; when the
simulator announces on ``/hlwnet/ues_done`` that every UE has finished step ``n``, it
allocates its time (TDMA shares of ``network.allocation``) and publishes ``/ap_<k>/state``
for step ``n``, which is also its step completion for the lockstep barrier. In realtime
the simulator announces each step as it begins; with equal shares the AP publishes its
state (stamped with the newest step it was told of) whenever it changes, and every
:data:`RT_HEARTBEAT_S` as a heartbeat, and the announcements do not wake it; with
proportional fairness (shares change every step) it publishes for every step it is told
of (skipping any it fell behind on).

With an emulated backhaul delay (:mod:`.signalling_delay`) an admitted UE joins the
allocation only from its commit: in lockstep from the commit step (the first step at least
the delay after the request, in sim time), in realtime once the wall clock passed the
commit time. The reply goes out at once (a service answers in its callback), carrying the
commit step and time; the UE acts on it at the commit.

Run: ``ros2 run hlwnet_ros access_point --ros-args -r __node:=ap_3 -p ap_id:=3
--params-file run.yaml``.
"""

import math
import time

import numpy as np

from hlwnet_ros.middleware import Node
from hlwnet_ros.middleware.clock import from_msg, to_msg, wall_msg
from hlwnet_ros.middleware.qos import RELIABLE
from hlwnet_ros.network.allocation import pf_shares
from hlwnet_ros.network.ap_membership import OK, ApMembership
from hlwnet_ros.nodes import topics
from hlwnet_ros.nodes.common import GraphNodeMixin, check_id
from hlwnet_ros.nodes.conversions import decode, f64_seq, i32_seq
from hlwnet_ros.nodes.process import main_for
from hlwnet_ros.nodes.run_params import declare_run_params
from hlwnet_ros.nodes.signalling_delay import commit_step, handover_delay_s
from hlwnet_ros.physics.geometry import ap_types

RT_HEARTBEAT_S = 0.1
"""Realtime: the longest an AP stays silent (its state goes out on every change anyway)."""


class AccessPoint(GraphNodeMixin, Node):
    """Admission, release, MSNN and TDMA allocation of one access point."""

    def __init__(self, argv=None):
        super().__init__('access_point', argv=argv)
        params = declare_run_params(self)
        self.init_graph_node(params)
        self.ap_id = check_id('ap_id', self.declare_parameter(
            'ap_id', -1, 'index of this AP (0-based; the WiFi AP is the last)').value,
            params.n_aps, 'AP index')
        self.ap_type = int(ap_types(params.scenario)[self.ap_id])
        self.members = ApMembership(self.ap_id, params.n_ues)
        """Who this AP serves (the pure core: admissions, releases, commits)."""
        self.next_step = 0
        self._told = 0
        """Realtime: the newest step the simulator announced (this AP's sim time)."""
        self._pending_step = None
        self._snapshots = {}
        self._msnn = None
        self._msnn_error = None
        from hlwnet_ros.nodes.deciders import AGENT_DECIDERS
        if getattr(AGENT_DECIDERS.get(params.policy), 'asks_msnn', False):
            self._load_msnn()  # fail at start, not at the first update
        self._state_type = self.msg_type(topics.AP_STATE_TYPE)
        self.state_pub = self.create_publisher(self._state_type, topics.ap_state(self.ap_id),
                                               topics.AP_STATE_QOS)
        self._admit_type = self.srv_type(topics.ADMIT_TYPE)
        release = self.srv_type(topics.RELEASE_TYPE)
        services = [
            self.create_service(self._admit_type, topics.admit_service(self.ap_id),
                                self.on_admit),
            self.create_service(release, topics.release_service(self.ap_id), self.on_release),
            self.create_service(self.srv_type(topics.INTERVAL_TYPE),
                                topics.interval_service(self.ap_id), self.on_interval)]
        if params.expect_recorder and self.declare_parameter(
                'output_dir', '', "the run's folder: with a bag recorded there, the services "
                "publish their calls on <service>/_service_event ('' = no bag)").value:
            from hlwnet_ros.middleware.service_introspection import configure
            for service in services:
                configure(self, service)
        from hlwnet_ros.middleware.validation import message_validator
        self.pf = params.scenario.allocation == 'pf'
        self.rt_event_driven = params.realtime and not self.pf
        ues_done_qos = topics.QOS[topics.UES_DONE]
        if self.rt_event_driven:
            # only the newest announcement counts (see on_ues_done), and it is read at an
            # admission or a release: a backlog of the steps slept through would be decoded
            # inside the handover legs being timed (~15 us each, up to 10 of them)
            ues_done_qos = RELIABLE(1)
        self._ues_done_sub = self.create_subscription(
            topics.TYPES[topics.UES_DONE], topics.UES_DONE, self.on_ues_done,
            ues_done_qos, validate=message_validator(params.n_ues, params.n_aps))
        self._rt_dirty = True
        """Realtime: the state changed (or a heartbeat is due) since it was last published."""
        self._rt_begun = False
        """Realtime: the simulator has announced a step (nothing is published before)."""
        if params.realtime:  # on the handover path: admissions and releases wait for it
            from hlwnet_ros.nodes.priority import AP_NICE, set_nice
            set_nice(AP_NICE)
        if self.rt_event_driven:
            # realtime with equal shares: the state only changes with admissions, releases
            # and commits, so it goes out then (and as a heartbeat); the per-step
            # announcement is read when needed and wakes nobody
            self.set_subscription_waking(self._ues_done_sub, False)
            self.create_timer(RT_HEARTBEAT_S, self._rt_heartbeat)
        if self.pf:  # proportional fairness needs this step's capacities and rates
            self._snapshot_type = self.msg_type(topics.TYPES[topics.SNAPSHOT])
            self.create_subscription(self._snapshot_type, topics.SNAPSHOT, self.on_snapshot,
                                     topics.QOS[topics.SNAPSHOT], raw=True)
        self.subscribe_topology()
        self.get_logger().info(f'AP {self.ap_id} (type {self.ap_type}) ready')

    # --- services ---------------------------------------------------------------------
    def on_admit(self, request, response):
        """Admit a UE (first leg of a handover); no admission limit (as the engine)."""
        ue = int(request.ue_id)
        again = self.members.repeated('admit', ue, request.handover_id)
        if again is not None:
            return again
        received_ns = time.time_ns()
        self._rt_catch_up()
        problem = self.members.admission_problem(ue, int(request.to_ap), request.rate_mbps,
                                                 request.sinr_db)
        response.handover_id, response.ue_id, response.ap_id = (
            request.handover_id, request.ue_id, self.ap_id)
        response.ap_received = to_msg(received_ns, self._time_type)
        response.ap_received_sim = self._sim_received(request)
        response.accepted = problem == OK
        response.reason = getattr(response, 'REASON_' + problem.upper())
        if response.accepted:
            self.members.admit(ue, self._commit(request, response, received_ns))
            self._rt_dirty = True
        response.n_attached = self.members.n_attached
        return self.members.remember('admit', ue, request.handover_id, response)

    def _commit(self, request, response, received_ns: int):
        """Fill the reply's commit; the commit step or wall ns, or None for at once."""
        p = self.params
        delay = 0.0
        if request.from_ap >= 0:  # an initial association is not delayed
            delay = handover_delay_s(p.signalling_delay_s, p.signalling_jitter_s, p.seed,
                                     self.ap_id, int(request.handover_id))
        response.commit_step = int(request.step)
        if delay <= 0.0:
            response.ap_committed = wall_msg(self)
            response.ap_committed_sim = response.ap_received_sim
            return None
        if p.realtime:
            at_ns = received_ns + int(round(delay * 1e9))
            if self.rt_event_driven:
                self._rt_wake_at(delay)
            response.ap_committed = to_msg(at_ns, self._time_type)
            sim_ns = from_msg(response.ap_received_sim) + int(round(delay * p.rtf * 1e9))
            response.ap_committed_sim = to_msg(sim_ns, self._time_type)
            return at_ns
        step = commit_step(int(request.step), delay, p.step_s)
        response.commit_step = step
        response.ap_committed = wall_msg(self)
        response.ap_committed_sim = self.stamp_of(step)
        return step

    def _sim_received(self, request):
        """Sim time of a request's arrival: lockstep messages take no sim time."""
        if self.params.realtime:
            return self.stamp_of(self._told)
        return request.request_sent_sim

    def on_release(self, request, response):
        """Let a UE go (last leg of a handover)."""
        ue = int(request.ue_id)
        again = self.members.repeated('release', ue, request.handover_id)
        if again is not None:
            return again
        self._rt_catch_up()
        response.handover_id, response.ue_id = request.handover_id, request.ue_id
        response.released = self.members.release(ue, int(request.ap_id))
        if response.released:
            self._rt_dirty = True
            response.old_ap_released = wall_msg(self)
            response.old_ap_released_sim = (self.stamp_of(self._told) if self.params.realtime
                                            else request.release_sent_sim)
        response.n_attached = self.members.n_attached
        return self.members.remember('release', ue, request.handover_id, response)

    def on_interval(self, request, response):
        """The next update interval of a UE hosted here, from this AP type's MSNN."""
        response.ue_id, response.ap_id, response.ap_type = (
            request.ue_id, self.ap_id, self.ap_type)
        inputs = (float(request.sinr_db), float(request.theta_rad), float(request.speed_mps))
        valid = (0 <= request.ue_id < self.params.n_ues and all(map(math.isfinite, inputs))
                 and 0.0 <= inputs[1] <= math.pi + 1e-9 and inputs[2] >= 0.0)
        model = self._load_msnn(strict=False) if valid else None
        response.valid = model is not None
        response.interval_s = model.interval_s(*inputs) if model is not None else 0.0
        return response

    def _load_msnn(self, strict=True):
        """This AP type's MSNN (loaded once); with ``strict=False`` ``None`` if it fails."""
        if self._msnn is None and self._msnn_error is None:
            from hlwnet_ros.errors import ModelFileError
            from hlwnet_ros.learning.msnn_labels import DEFAULT_CRITERION
            from hlwnet_ros.nodes.msnn_numpy import PyMsnn
            options = self.params.policy_options
            try:
                self._msnn = PyMsnn.load(options.get('msnn_criterion', DEFAULT_CRITERION),
                                         self.ap_type, options.get('msnn_models'),
                                         self.params.scenario)
            except ModelFileError as exc:
                if strict:
                    raise
                self._msnn_error = str(exc)
                self.get_logger().error(f'no MSNN to answer get_update_interval: {exc}')
        return self._msnn

    # --- lockstep -----------------------------------------------------------------------
    def on_snapshot(self, data) -> None:
        """Keep the snapshot of the step being allocated (proportional fairness only)."""
        msg = decode(self._snapshot_type, data, self.get_logger(), n_ues=self.params.n_ues,
                     n_aps=self.params.n_aps)
        if msg is not None and msg.step >= self.next_step:
            self._snapshots[int(msg.step)] = msg
            self._try_publish()

    def step_window(self, topic: str):
        """Lockstep: the step this AP allocates next (or the one after)."""
        return self.next_step, self.next_step + 1

    def on_ues_done(self, msg) -> None:
        """Every UE has finished step ``msg.step`` (realtime: it began): allocate, publish."""
        if msg.role != msg.ROLE_SIMULATOR:
            return
        if self.params.realtime:  # published in tick: only the newest of a backlog
            if not self._rt_begun:
                self._rt_begin()
            if msg.step >= self.next_step:
                self._told = max(self._told, int(msg.step))
                self._pending_step = self._told
            return
        if msg.step != self.next_step:
            return
        self._pending_step = int(msg.step)
        self._try_publish()

    def tick(self) -> None:
        """Realtime: publish the state of the newest step announced (when it changed)."""
        super().tick()
        if self.rt_event_driven:
            if self._rt_dirty:
                self._rt_catch_up()  # stamp the state with the newest step announced
                if self._rt_begun:
                    self._pending_step = self._told
                    self._rt_dirty = False
                    self._try_publish()
        elif self.params.realtime and self._pending_step is not None:
            self._try_publish()

    def _rt_begin(self) -> None:
        """Realtime, at the first step: the signalling threads go first from now on.

        Not earlier: under SCHED_FIFO the receive thread would also go first with the
        discovery traffic of start-up, which every other process needs the cores for.
        """
        self._rt_begun = True
        from hlwnet_ros.nodes.priority import AP_FIFO_PRIORITY, alone, set_fifo, \
            signalling_threads
        if alone():  # not in a composed graph (see nodes/priority.py)
            error = set_fifo(signalling_threads(), AP_FIFO_PRIORITY)
            if error:
                self.get_logger().info(f'realtime: signalling threads at normal priority '
                                       f'({error})')

    def _rt_catch_up(self) -> None:
        """Realtime: read the step announcements that did not wake us (the AP's sim time)."""
        if self.rt_event_driven:
            self.deliver_pending(self._ues_done_sub)

    def _rt_heartbeat(self) -> None:
        """Realtime: publish the state now and then, so room_sim knows this AP is alive."""
        self._rt_dirty = True

    def _rt_wake_at(self, delay_s: float) -> None:
        """Realtime: wake the loop when a delayed admission commits (one-shot wall timer)."""
        def fire():
            self._rt_dirty = True
        self.one_shot_timer(delay_s, fire)

    def _try_publish(self) -> None:
        step = self._pending_step
        if step is None or (self.pf and step not in self._snapshots):
            return
        self.members.commit_due(time.time_ns() if self.params.realtime else step)
        ues = self.members.members()
        shares = self._shares(step, ues)
        self.state_pub.publish(self._state_type(
            stamp=self.stamp_of(step), step=step, ap_id=self.ap_id, ap_type=self.ap_type,
            n_attached=len(ues), attached_ues=i32_seq(ues), time_share=f64_seq(shares),
            handovers_admitted=self.members.admitted, handovers_released=self.members.released))
        self._pending_step = None
        self.next_step = step + 1
        self._snapshots = {s: m for s, m in self._snapshots.items() if s > step}

    def _shares(self, step: int, ues: np.ndarray) -> np.ndarray:
        """TDMA shares of the attached UEs (``network.allocation``, restricted to this AP)."""
        if not len(ues):
            return np.zeros(0)
        if not self.pf:
            return np.full(len(ues), 1.0 / len(ues))
        snap = self._snapshots[step]
        cap = np.asarray(snap.capacity_mbps, dtype=float).reshape(snap.n_ues, snap.n_aps)
        rates = np.asarray(snap.rates_mbps, dtype=float)
        return pf_shares(np.zeros(len(ues), dtype=np.int64), cap[ues, self.ap_id], rates[ues])


main = main_for(AccessPoint, 'access_point')

if __name__ == '__main__':
    import sys
    sys.exit(main())
