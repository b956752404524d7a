"""Record an engine run (no node graph) into a bag, with the graph's topics and messages.

:func:`record_engine_run` steps a :class:`~hlwnet_ros.engine.simulation.TrialRunner` and
writes, per step, what the graph's nodes publish (msg_schemas/TOPICS.md): ``/clock``, every
``/ue_<k>/channel_state``, the network snapshot, the step throughput, UE feedback (or the
controller's host assignment), handover events with their AdmitHandover call (the four
service introspection events on ``/ap_<k>/admit_handover/_service_event``, as the UE's
client and the AP's server publish them), and each UE's step completion; then
``summary.json`` holds exactly what ``hlwnet simulate`` reports for that trial plus the
bag's counts (``decision_runtime_s`` of a user-centric policy over the per-UE feedback, as
the graph books it, not over the engine's calls). So
the bag tooling (info, replay, ``--check``, plots) can be exercised and trusted without the
node graph: the offline metrics of such a bag must equal the engine's.
"""

import struct

import numpy as np

from hlwnet_ros.bags.writer import BagRecorder
from hlwnet_ros.middleware.msg_types import registry as default_registry

P = 'hlwnet_msgs/msg/'
ROLE_UE = 1
KIND = {'hho': 1, 'vho': 2}


class _Publisher:
    """Serializes messages with per-publisher sequence numbers into the recorder."""

    def __init__(self, rec, reg):
        self.rec, self.reg = rec, reg
        self.seq = {}
        self.time_type = reg.message_class('builtin_interfaces/msg/Time')

    def stamp(self, ns):
        return self.time_type(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)

    def put(self, topic, typename, publisher=None, **fields):
        msg = self.reg.message_class(typename)(**fields)
        if hasattr(msg, 'seq'):
            msg.seq = self.next_seq(topic, publisher)
        self.rec.write(topic, msg.serialize())
        return msg

    def next_seq(self, topic, publisher):
        key = (topic, publisher)
        self.seq[key] = self.seq.get(key, 0) + 1
        return self.seq[key]

    def call(self, service, srv_type, ue, stamp, request, response):
        """The four introspection events of one call of UE ``ue``'s client."""
        from hlwnet_ros.middleware.service_introspection import (REQUEST_EVENTS,
                                                                 event_topic)
        reg = self.reg
        request.seq = self.next_seq(service, ('client', ue))
        response.seq = self.next_seq(service, 'server')
        gid = np.frombuffer(struct.pack('<QQ', ue + 1, 0), np.uint8)  # one client per UE
        event_type = reg.message_class(srv_type + '_Event')
        info_type = reg.message_class('service_msgs/msg/ServiceEventInfo')
        for kind in range(4):
            info = info_type(event_type=kind, stamp=stamp, client_gid=gid,
                             sequence_number=request.seq)
            event = event_type(info=info)
            if kind in REQUEST_EVENTS:
                event.request = [request]
            else:
                event.response = [response]
            self.rec.write(event_topic(service), event.serialize())


def _declare(rec, n_ues, n_aps, network):
    from hlwnet_ros.middleware.qos import (BEST_EFFORT_CLOCK, RELIABLE, RELIABLE_KEEP_ALL,
                                           TRANSIENT_LOCAL_TOPOLOGY)
    rec.add_topic('/clock', 'rosgraph_msgs/msg/Clock', BEST_EFFORT_CLOCK)
    rec.add_topic('/hlwnet/topology', P + 'Topology', TRANSIENT_LOCAL_TOPOLOGY)
    for ue in range(n_ues):
        rec.add_topic(f'/ue_{ue}/channel_state', P + 'ChannelState', RELIABLE(10))
    rec.add_topic('/hlwnet/network_snapshot', P + 'NetworkSnapshot', RELIABLE(10))
    rec.add_topic('/hlwnet/throughput', P + 'StepThroughput', RELIABLE(10))
    if network:
        rec.add_topic('/hlwnet/host_assignment', P + 'HostAssignment', RELIABLE_KEEP_ALL)
    else:
        rec.add_topic('/hlwnet/ue_feedback', P + 'UeFeedback', RELIABLE_KEEP_ALL)
    rec.add_topic('/hlwnet/handover_events', P + 'HandoverEvent', RELIABLE_KEEP_ALL)
    rec.add_topic('/hlwnet/step_done', P + 'StepDone', RELIABLE_KEEP_ALL)
    for ap in range(n_aps):
        rec.add_service(f'/ap_{ap}/admit_handover', 'hlwnet_msgs/srv/AdmitHandover')


def _topology(pub, cfg, n_ues):
    import json
    from hlwnet_ros.physics import geometry
    sc = cfg.scenario
    pub.put('/hlwnet/topology', P + 'Topology', n_aps=sc.n_aps, n_ues=n_ues,
            wifi_index=sc.wifi_index, ap_positions_m=geometry.ap_positions(sc),
            ap_types=geometry.ap_types(sc).astype(np.uint8),
            room_length_m=sc.room_length_m, room_width_m=sc.room_width_m,
            room_height_m=sc.room_height_m, step_s=sc.step_s, scenario_name='engine',
            physics_hash=sc.physics_hash(), scenario_json=json.dumps(sc.to_dict()),
            run_json=json.dumps({k: v for k, v in cfg.to_dict().items() if k != 'scenario'}),
            stamp=pub.stamp(0))


def _channel_and_snapshot(pub, state, hosts, stamp):
    n_ues, n_aps = state.sinr_db.shape
    for ue in range(n_ues):
        pub.put(f'/ue_{ue}/channel_state', P + 'ChannelState', stamp=stamp, step=state.step,
                ue_id=ue, n_aps=n_aps, sinr_db=state.sinr_db[ue],
                capacity_mbps=state.capacity_mbps[ue], rate_mbps=state.rates_mbps[ue],
                x_m=state.positions[ue, 0], y_m=state.positions[ue, 1],
                vx_mps=state.velocities[ue, 0], vy_mps=state.velocities[ue, 1],
                host_ap=int(hosts[ue]))
    pub.put('/hlwnet/network_snapshot', P + 'NetworkSnapshot', stamp=stamp, step=state.step,
            n_ues=n_ues, n_aps=n_aps, sinr_db=state.sinr_db, capacity_mbps=state.capacity_mbps,
            rates_mbps=state.rates_mbps, association=hosts, positions_m=state.positions,
            velocities_mps=state.velocities)


def _decisions(pub, runner, state, due, before, after, stamp):
    n = state.step
    step_s = runner.scenario.step_s
    runtime = runner.metrics.runtimes_s[-1] if len(due) else 0.0
    if runner.policy.schedule == 'network':
        if len(due):
            pub.put('/hlwnet/host_assignment', P + 'HostAssignment', stamp=stamp, step=n,
                    n_ues=len(after), hosts=after, policy=runner.cfg.policy,
                    decision_runtime_s=runtime)
        return []
    for ue in due:
        pub.put('/hlwnet/ue_feedback', P + 'UeFeedback', publisher=int(ue), stamp=stamp,
                step=n, ue_id=int(ue), n_aps=state.sinr_db.shape[1],
                sinr_db=state.sinr_db[ue], rate_mbps=state.rates_mbps[ue],
                x_m=state.positions[ue, 0], y_m=state.positions[ue, 1],
                vx_mps=state.velocities[ue, 0], vy_mps=state.velocities[ue, 1],
                previous_host_ap=int(before[ue]), host_ap=int(after[ue]),
                next_interval_s=float(runner.scheduler.next_due[ue] - n) * step_s,
                decision_runtime_s=runtime)
    return [runtime] * len(due)


def _handovers(pub, runner, n, before, after, stamp, attempts):
    from hlwnet_ros.network.handover import classify
    if n == 0:
        return
    for ue in np.flatnonzero(before != after):
        kind = classify(before[ue], after[ue], runner.scenario)
        if kind is None:
            continue
        ue, to = int(ue), int(after[ue])
        attempts[ue] += 1
        hid = (ue << 32) | attempts[ue]
        srv = 'hlwnet_msgs/srv/AdmitHandover'
        request = pub.reg.message_class(srv + '_Request')(
            handover_id=hid, stamp=stamp, step=n, ue_id=ue, from_ap=int(before[ue]), to_ap=to,
            rate_mbps=1.0)
        response = pub.reg.message_class(srv + '_Response')(
            handover_id=hid, ue_id=ue, ap_id=to, accepted=True)
        pub.call(f'/ap_{to}/admit_handover', srv, ue, stamp, request, response)
        pub.put('/hlwnet/handover_events', P + 'HandoverEvent', publisher=ue,
                handover_id=hid, stamp=stamp, step=n, ue_id=ue, from_ap=int(before[ue]),
                to_ap=to, kind=KIND[kind], outcome=0)


def record_engine_run(cfg, path, seed=None, **recorder_options) -> dict:
    """Run trial ``seed`` (default ``cfg.seed``) of ``cfg`` and record it into ``path``.

    Returns:
        The summary written to ``summary.json`` (``hlwnet simulate``'s keys + counts).
    """
    from hlwnet_ros.engine.simulation import TrialRunner
    from hlwnet_ros.engine.trials import summarize
    seed = cfg.seed if seed is None else seed
    runner = TrialRunner(cfg.replace(trials=1, seed=seed), seed)
    reg = default_registry()
    sc = cfg.scenario
    step_ns = int(round(sc.step_s * 1e9))
    with BagRecorder(path, reg, **recorder_options) as rec:
        _declare(rec, cfg.ues, sc.n_aps, runner.policy.schedule == 'network')
        pub = _Publisher(rec, reg)
        _topology(pub, cfg, cfg.ues)
        attempts = np.zeros(cfg.ues, dtype=np.int64)
        feedback_runtimes = []
        while not runner.done:
            state = runner.world.state()
            stamp = pub.stamp(state.step * step_ns)
            due = runner.scheduler.due(state.step)
            before = runner.association.hosts.copy()
            runner.step()
            after = runner.association.hosts.copy()
            pub.put('/clock', 'rosgraph_msgs/msg/Clock', clock=stamp)
            _channel_and_snapshot(pub, state, after, stamp)
            feedback_runtimes += _decisions(pub, runner, state, due, before, after, stamp)
            _handovers(pub, runner, state.step, before, after, stamp, attempts)
            pub.put('/hlwnet/throughput', P + 'StepThroughput', stamp=stamp, step=state.step,
                    n_ues=cfg.ues, throughput_mbps=runner.last_throughput, association=after,
                    network_throughput_mbps=float(runner.last_throughput.sum()))
            for ue in range(cfg.ues):
                pub.put('/hlwnet/step_done', P + 'StepDone', publisher=ue, stamp=stamp,
                        step=state.step, role=ROLE_UE, entity_id=ue)
        result = runner.metrics.result(seed)
        summary = summarize(cfg.replace(trials=1, seed=seed), [result])
        if runner.policy.schedule == 'user':
            # the graph books one decision per UE feedback, the engine one per call
            from hlwnet_ros.engine.metrics import runtime_summary
            summary['decision_runtime_s'] = runtime_summary(feedback_runtimes)
        rec.flush()
        summary.update(rec.report())
        rec.close(summary)
    return summary
