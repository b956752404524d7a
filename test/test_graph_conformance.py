"""``hlwnet check graph``: every node's contract on a running graph, and broken contracts.

The negative cases feed the checker a fake graph that breaks the contract on purpose.
"""

import argparse
import json

import pytest

from hlwnet_ros.graph.conformance import Check, _qos_problem, check_endpoints, check_logs
from hlwnet_ros.graph.contract import GraphShape, expectations, node_endpoints
from hlwnet_ros.middleware.qos import BEST_EFFORT_CLOCK, RELIABLE, RELIABLE_KEEP_ALL
from hlwnet_ros.middleware.testing import isolate

KINDS = {'endpoints', 'use_sim_time: reads /clock', 'use_sim_time: sim-time stamps',
         'survives malformed input'}


def test_check_graph_passes_on_a_composed_gt_graph(monkeypatch, request, tmp_path):
    """Every node kind runs (GT: lb_controller too); every check passes; exit code 0."""
    isolate(monkeypatch, request.node.name)
    from hlwnet_ros.cli import check
    args = argparse.Namespace(ues=2, policy='gt', interval=0.1, options=[], duration=1.0,
                              compose=True, out=str(tmp_path / 'run'),
                              json=str(tmp_path / 'checks.json'), overwrite=False)
    assert check.run(args) == 0
    checks = json.loads((tmp_path / 'checks.json').read_text())
    assert all(c['ok'] for c in checks)
    by_node = {}
    for c in checks:
        by_node.setdefault(c['node'], set()).add(c['what'])
    # sim, APs, UEs, controller, recorder, visualizer, graph
    assert len(by_node) == 1 + 17 + 2 + 2 + 1 + 1
    assert by_node['ue_1'] == by_node['ap_16'] == by_node['lb_controller'] == KINDS
    assert by_node['visualizer'] == KINDS - {'use_sim_time: sim-time stamps'}


def test_qos_differences_are_named():
    assert _qos_problem(RELIABLE_KEEP_ALL, RELIABLE_KEEP_ALL) == ''
    assert _qos_problem(RELIABLE(10), RELIABLE(10)) == ''
    assert 'contract reliable, volatile, keep_last(10)' in _qos_problem(RELIABLE(10),
                                                                        RELIABLE(5))
    assert 'best_effort' in _qos_problem(RELIABLE(10), BEST_EFFORT_CLOCK)


class _FakeProbe:
    """A graph where ue_0 offers its feedback writer best-effort and lacks its step writer."""

    def __init__(self, shape):
        self.shape = shape

    def _table(self, kind, topic):
        out = []
        for node in self.shape.node_names():
            name = node.lstrip('/')
            for ep in node_endpoints(name, self.shape):
                if ep.kind == kind and ep.name == topic:
                    if name == 'ue_0' and topic == '/hlwnet/step_done':
                        continue
                    qos = ep.qos
                    if name == 'ue_0' and topic == '/hlwnet/ue_feedback':
                        qos = BEST_EFFORT_CLOCK
                    out.append({'node_name': name, 'node_namespace': '/',
                                'topic_type': ep.type, 'qos': qos})
        if topic == '/clock' and kind == 'sub':
            out += [{'node_name': n.lstrip('/'), 'node_namespace': '/',
                     'topic_type': 'rosgraph_msgs/msg/Clock', 'qos': BEST_EFFORT_CLOCK}
                    for n in self.shape.node_names()]
        return out

    def get_publishers_info_by_topic(self, topic):
        return self._table('pub', topic)

    def get_subscriptions_info_by_topic(self, topic):
        return self._table('sub', topic)

    @property
    def context(self):
        probe = self

        class Cache:
            def endpoints_info(self, request_topic, writers):
                name = '/' + request_topic[3:-len('Request')]
                return [{'node_name': n.lstrip('/'), 'node_namespace': '/',
                         'topic_type': ep.type + '_Request', 'qos': None}
                        for n in probe.shape.node_names()
                        for ep in node_endpoints(n.lstrip('/'), probe.shape)
                        if ep.kind == 'srv' and ep.name == name]

        class Ctx:
            def graph_cache(self):
                return Cache()
        return Ctx()


def test_a_broken_contract_fails_naming_the_node_and_topic():
    shape = GraphShape(n_ues=2, n_aps=3, controlled=False, agents_need_snapshot=True,
                       agents_read_feedback=False, aps_need_snapshot=False)
    checks = {(c.node, c.what): c for c in check_endpoints(_FakeProbe(shape), shape)}
    bad = checks[('ue_0', 'endpoints')]
    assert not bad.ok and 'no pub /hlwnet/step_done' in bad.detail
    assert '/hlwnet/ue_feedback: QoS best_effort' in bad.detail
    assert all(c.ok for (node, _), c in checks.items() if node != 'ue_0')


def test_log_check_wants_a_drop_line_per_node():
    logs = {'ue_0': '[WARN] [1.0] [ue_0]: dropped a message on /ue_0/channel_state: ...',
            'ap_0': '[INFO] [1.0] [ap_0]: AP 0 (type 3) ready'}
    verdicts = {c.node: c.ok for c in check_logs(logs, ['ue_0', 'ap_0'])}
    assert verdicts == {'ue_0': True, 'ap_0': False}
    assert isinstance(check_logs(logs, ['ue_0'])[0], Check)


@pytest.mark.parametrize('controlled', [False, True])
def test_expectations_count_every_endpoint_once(controlled):
    shape = GraphShape(n_ues=3, n_aps=2, controlled=controlled, agents_need_snapshot=True,
                       agents_read_feedback=False, aps_need_snapshot=False)
    exp = expectations(shape)
    assert exp['publishers']['/hlwnet/step_done'] == 3 + controlled
    assert exp['subscribers']['/hlwnet/ues_done'] == 2
    assert exp['subscribers']['/hlwnet/network_snapshot'] == 3 + controlled + 1
    assert len(exp['services']) == 2 * 3 and '/clock' not in exp['subscribers']
    assert ('/lb_controller' in exp['nodes']) == controlled


def test_docs_list_every_endpoint_of_the_contract(repo_root):
    """docs/node_graph.md and msg_schemas/TOPICS.md name every topic and service."""
    shape = GraphShape(n_ues=1, n_aps=1, controlled=True, agents_need_snapshot=True,
                       agents_read_feedback=True, aps_need_snapshot=True)
    names = {ep.name.replace('ue_0', 'ue_<k>').replace('ap_0', 'ap_<k>')
             for node in shape.node_names() for ep in node_endpoints(node.lstrip('/'), shape)}
    for doc in (repo_root / 'docs' / 'node_graph.md', repo_root / 'msg_schemas' / 'TOPICS.md'):
        text = doc.read_text()
        assert [n for n in sorted(names) if f'`{n}`' not in text] == [], doc.name
