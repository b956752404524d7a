"""``hlwnet check graph``: start a small graph and verify every node's contract.

For each node of a small lockstep run (default: 2 UEs, GT, so all five node kinds run):

* **endpoints** - every topic and service of :mod:`.contract` is offered by that node, with
  the contract's type and QoS (reliability, durability, history);
* **use_sim_time** - started with ``use_sim_time:=true``, the node reads ``/clock`` (a
  best-effort reader) and stamps its messages with simulation time (``step * step_s``);
* **malformed input** - each node's inputs receive messages that fail validation
  (arrays inconsistent with their sizes, NaN, ids out of range), before step 0 and again
  during the run; the node must log the drop, stay alive, and the run must complete.

The simulator holds step 0 for ``start_delay_s`` after the graph is matched, so the
endpoint checks and the first injection happen on a fully discovered, idle graph.
"""

import re
import time
from dataclasses import dataclass
from pathlib import Path


from hlwnet_ros.graph.contract import GraphShape, node_endpoints
from hlwnet_ros.nodes import topics as T
from hlwnet_ros.nodes.conversions import step_ns

START_DELAY_S = 4.0


@dataclass
class Check:
    """One verdict."""

    node: str
    what: str
    ok: bool
    detail: str = ''


def _qos_problem(want, got) -> str:
    if got is None:
        return 'QoS unknown'
    same = (want.reliability == got.reliability and want.durability == got.durability
            and want.history == got.history and (want.keep_all or want.depth == got.depth))
    return '' if same else f'QoS {got.describe()}, contract {want.describe()}'


def _infos(probe, ep):
    """Endpoint infos of a topic (dicts on Cyclone DDS; rclpy's objects converted)."""
    if ep.kind == 'srv':
        cache = getattr(getattr(probe, 'context', None), 'graph_cache', None)
        if cache is not None:  # Cyclone DDS: the request reader, with its QoS
            from hlwnet_ros.middleware.names import dds_service_topics
            request, _ = dds_service_topics(ep.name)
            return cache().endpoints_info(request, writers=False)
        return [{'node_name': name, 'node_namespace': ns, 'topic_type': types[0] + '_Request',
                 'qos': None}  # rclpy: servers by node (no QoS for service endpoints)
                for name, ns in probe.get_node_names_and_namespaces()
                for srv, types in probe.get_service_names_and_types_by_node(name, ns)
                if srv == ep.name and types]
    getter = probe.get_publishers_info_by_topic if ep.kind == 'pub' else \
        probe.get_subscriptions_info_by_topic
    out = []
    for info in getter(ep.name):
        if isinstance(info, dict):
            out.append(info)
        else:  # rclpy TopicEndpointInfo: QoS is not compared there
            out.append({'node_name': info.node_name, 'node_namespace': info.node_namespace,
                        'topic_type': info.topic_type, 'qos': None})
    return out


def check_endpoints(probe, shape: GraphShape) -> list:
    """One endpoints check and one ``/clock`` check per node."""
    checks = []
    for fq in shape.node_names():
        node = fq.lstrip('/')
        problems = []
        for ep in node_endpoints(node, shape):
            mine = [i for i in _infos(probe, ep) if i['node_name'] == node]
            if not mine:
                problems.append(f'no {ep.kind} {ep.name}')
                continue
            info = mine[0]
            want_type = ep.type + ('_Request' if ep.kind == 'srv' else '')
            if info['topic_type'] != want_type:
                problems.append(f'{ep.name} has type {info["topic_type"]}, not {want_type}')
            if ep.qos is not None and info['qos'] is not None:
                problem = _qos_problem(ep.qos, info['qos'])
                if problem:
                    problems.append(f'{ep.name}: {problem}')
        checks.append(Check(node, 'endpoints', not problems, '; '.join(problems)))
        clock = [i for i in _infos(probe, _clock_ep()) if i['node_name'] == node]
        # the recorder has a second, reliable, reader: the bag's
        ok = any(i['qos'] is None or not i['qos'].reliable for i in clock)
        checks.append(Check(node, 'use_sim_time: reads /clock', ok,
                            '' if ok else 'no best-effort /clock reader'))
    return checks


def _clock_ep():
    from hlwnet_ros.graph.contract import Endpoint
    return Endpoint('sub', T.CLOCK, T.CLOCK_TYPE)


class Injector:
    """Sends malformed messages (that fail validation) to every node's inputs.

    Cyclone DDS checks serialized samples against their type on both ends, so undecodable
    bytes never reach a node through it; what can reach one is well-formed CDR with bad
    content: arrays that disagree with their sizes, NaN, ids out of range. They carry the
    run's id (``run_id``), so they reach the nodes' checks for malformed content rather than
    being dropped as another run's.
    """

    def __init__(self, probe, shape: GraphShape, run_id: int = 0):
        self.probe = probe
        self.run_id = run_id
        n, a = shape.n_ues, shape.n_aps
        from hlwnet_ros.middleware import get_message_type as mt
        nan3 = [float('nan')] * 3  # lists: rosidl's classes take no numpy arrays
        nan_a = [float('nan')] * a
        zeros = [0.0] * a
        done, fb = mt(T.TYPES[T.STEP_DONE]), mt(T.TYPES[T.FEEDBACK])
        cs, aps = mt(T.CHANNEL_STATE_TYPE), mt(T.AP_STATE_TYPE)
        self.samples = {
            T.UES_DONE: [done(step=0, role=5, compute_s=float('nan'))],
            T.STEP_DONE: [done(step=0, role=1, compute_s=float('nan'))],
            T.FEEDBACK: [fb(step=0, ue_id=0, n_aps=a, sinr_db=nan3),
                         fb(step=0, ue_id=n + 5, n_aps=a, sinr_db=zeros)],
            T.THROUGHPUT: [mt(T.TYPES[T.THROUGHPUT])(step=0, n_ues=n, throughput_mbps=[1.0])],
            T.SNAPSHOT: [mt(T.TYPES[T.SNAPSHOT])(step=0, n_ues=n, n_aps=a, sinr_db=nan3)],
            T.ASSIGNMENT: [mt(T.TYPES[T.ASSIGNMENT])(step=0, n_ues=n, hosts=[0]),
                           mt(T.TYPES[T.ASSIGNMENT])(step=0, n_ues=n, hosts=[a + 3] * n)],
        }
        for k in range(n):
            self.samples[T.channel_state(k)] = [
                cs(step=0, ue_id=k, n_aps=a, sinr_db=nan3),
                cs(step=0, ue_id=k, n_aps=a, sinr_db=nan_a, capacity_mbps=zeros),
                cs(step=0, ue_id=n + 7, n_aps=a, sinr_db=zeros, capacity_mbps=zeros)]
        for i in range(a):
            self.samples[T.ap_state(i)] = [aps(step=0, ap_id=i, n_attached=3,
                                               attached_ues=[0])]
        self.pubs = {topic: probe.create_publisher(type(msgs[0]), topic,
                                                   T.QOS.get(topic, T.CHANNEL_STATE_QOS))
                     for topic, msgs in self.samples.items()}

    def wait_matched(self, timeout_s: float = 10.0) -> None:
        """Until every injection publisher reaches a reader (or the timeout)."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline and any(p.get_subscription_count() < 1
                                                  for p in self.pubs.values()):
            self.probe.wait_for(lambda: False, 0.05)

    def send(self) -> int:
        """Every malformed sample once; returns how many were sent."""
        count = 0
        for topic, msgs in self.samples.items():
            for msg in msgs:
                msg.run_id = self.run_id
                self.pubs[topic].publish(msg)
                count += 1
        return count


class StampWatch:
    """Checks that the nodes' messages carry simulation-time stamps of their step."""

    def __init__(self, probe, step_s: float):
        self.step_s = step_s
        self.bad = {}
        self.seen = {}
        self.steps = 0
        self.on_step = None
        from hlwnet_ros.middleware import get_message_type
        probe.create_subscription(get_message_type(T.TYPES[T.STEP_DONE]), T.STEP_DONE,
                                  self._done, T.RECORDER_QOS)
        probe.create_subscription(get_message_type(T.TYPES[T.THROUGHPUT]), T.THROUGHPUT,
                                  self._throughput, T.RECORDER_QOS)
        self._ap_type = get_message_type(T.AP_STATE_TYPE)
        self.probe = probe

    def watch_aps(self, n_aps: int) -> None:
        """Also watch every AP's state."""
        for a in range(n_aps):
            self.probe.create_subscription(self._ap_type, T.ap_state(a),
                                           lambda m: self._check(T.ap_node(m.ap_id), m),
                                           T.RECORDER_QOS)

    def _check(self, node, msg) -> None:
        if msg.step > 10 ** 6:
            return
        self.seen[node] = self.seen.get(node, 0) + 1
        got = int(msg.stamp.sec) * 10 ** 9 + int(msg.stamp.nanosec)
        if got != step_ns(int(msg.step), self.step_s):
            self.bad.setdefault(node, f'step {msg.step} stamped {got} ns')

    def _done(self, msg) -> None:
        if msg.role == 1:
            self._check(T.ue_node(msg.entity_id), msg)
        elif msg.role == 3:
            self._check(T.CONTROLLER_NODE, msg)

    def _throughput(self, msg) -> None:
        self._check(T.SIM_NODE, msg)
        self.steps += 1
        if self.on_step is not None:
            self.on_step(int(msg.step))


def check_logs(log_text: dict, nodes) -> list:
    """Every node logged dropping a malformed message (and so received one and went on)."""
    checks = []
    for node in nodes:
        text = log_text.get(node, '')
        ok = re.search(rf'\[{re.escape(node)}\]: dropped', text) is not None
        checks.append(Check(node, 'survives malformed input', ok,
                            '' if ok else 'no "dropped" line in its log'))
    return checks


def read_logs(out_dir) -> dict:
    """``{node: log text}``; a composed run's one log stands for every node."""
    logs = {p.stem: p.read_text(errors='replace') for p in Path(out_dir, 'logs').glob('*.log')}
    if 'hlwnet_compose' in logs:
        return _ComposeLogs(logs['hlwnet_compose'])
    return logs


class _ComposeLogs(dict):
    def __init__(self, text):
        super().__init__()
        self.text = text

    def get(self, key, default=None):
        return self.text


def run_check(cfg, opts, log=print):
    """Run the conformance checks on ``cfg``'s graph; returns ``(exit_code, checks)``."""
    from hlwnet_ros.graph import orchestrator
    from hlwnet_ros.graph.orchestrator import run_graph
    shape = orchestrator.graph_shape(cfg, opts.markers)
    state = {}

    def on_discovered(probe):
        state['checks'] = check_endpoints(probe, shape)
        watch = StampWatch(probe, cfg.scenario.step_s)
        watch.watch_aps(shape.n_aps)
        # run id 0 (not the run's): with the run's, a malformed raw snapshot sent before
        # step 0 would set its sender's seq base in the readers that decode it later
        injector = Injector(probe, shape)
        injector.wait_matched()
        state['sent'] = injector.send()

        def mid_run(step):
            if step == 2:
                state['sent'] += injector.send()
        watch.on_step = mid_run
        state['watch'] = watch
    opts.on_discovered = on_discovered
    opts.extra_params = dict(opts.extra_params, start_delay_s=START_DELAY_S)
    outcome = run_graph(cfg, opts, log=log)
    checks = list(state.get('checks', []))
    checks.append(Check('graph', 'run completes with every node alive', outcome.exit_code == 0,
                        outcome.message))
    watch = state.get('watch')
    if watch is not None:
        for fq in shape.node_names():
            node = fq.lstrip('/')
            if node in (T.RECORDER_NODE, T.VISUALIZER_NODE):  # its stamps: Header.stamp
                continue
            ok = watch.seen.get(node, 0) > 0 and node not in watch.bad
            detail = watch.bad.get(node, '' if ok else 'no stamped message seen')
            checks.append(Check(node, 'use_sim_time: sim-time stamps', ok, detail))
    checks += check_logs(read_logs(opts.out_dir), [n.lstrip('/') for n in shape.node_names()])
    return (0 if all(c.ok for c in checks) else 1), checks


def format_checks(checks) -> str:
    """A PASS/FAIL table."""
    lines = [f'{"node":<18} {"check":<36} result']
    for c in checks:
        lines.append(f'{c.node:<18} {c.what:<36} {"PASS" if c.ok else "FAIL"}'
                     + (f'  {c.detail}' if c.detail and not c.ok else ''))
    failed = sum(not c.ok for c in checks)
    lines.append(f'{len(checks) - failed}/{len(checks)} checks passed')
    return '\n'.join(lines)
