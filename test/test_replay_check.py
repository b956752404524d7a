"""``hlwnet replay``: offline metrics of a bag equal the engine's, and republishing works.

The bags come from :func:`hlwnet_ros.bags.engine_bag.record_engine_run`, which steps the
engine and records the graph's messages; its summary.json is exactly ``hlwnet simulate``'s
JSON for that trial. So ``--check`` passing here means the metrics recomputed from the
messages alone reproduce the engine's own numbers.
"""

import json
import shutil

import numpy as np
import pytest

from hlwnet_ros.bags.engine_bag import record_engine_run
from hlwnet_ros.bags.loss import SeqTracker
from hlwnet_ros.bags.offline_metrics import check_bag, compare, offline_metrics
from hlwnet_ros.bags.reader import BagReader
from hlwnet_ros.bags.writer import BagRecorder
from hlwnet_ros.engine.run_config import RunConfig
from hlwnet_ros.errors import BagError, ConfigError
from hlwnet_ros.middleware.msg_types import registry
from hlwnet_ros.middleware.testing import isolate

CONFIGS = {
    'user': dict(policy='atcnn-lr'),
    'network': dict(policy='atcnn', interval_s=0.1),
}


def _config(kind, seed):
    return RunConfig(ues=6, duration_s=0.6, seed=seed, speed_mps=5.0, **CONFIGS[kind])


@pytest.fixture(scope='module')
def bags(tmp_path_factory):
    """``{(kind, seed): (bag folder, summary)}`` of small engine runs."""
    out = {}
    for kind in CONFIGS:
        for seed in (0, 1):
            folder = tmp_path_factory.mktemp(f'{kind}{seed}') / 'run'
            out[(kind, seed)] = folder, record_engine_run(_config(kind, seed), folder)
    return out


@pytest.mark.parametrize('seed', [0, 1])
@pytest.mark.parametrize('kind', list(CONFIGS))
def test_offline_metrics_equal_the_engine(bags, kind, seed):
    folder, summary = bags[(kind, seed)]
    result = check_bag(folder)
    assert result.equal, result.differences
    assert {'throughput_mbps', 'handovers', 'lb_executions_per_ue', 'mean_update_interval_s',
            'decision_runtime_s', 'lost_messages', 'messages_by_topic'} <= set(result.compared)
    assert summary['handovers']['total'] > 0  # the comparison covers real handovers
    assert result.offline['association_changes'] == {k: int(v) for k, v in
                                                     summary['handovers'].items()}
    assert result.offline['lost_messages'] == 0


@pytest.mark.parametrize('seed', [0, 1])
def test_recording_is_deterministic(tmp_path, bags, seed):
    folder, summary = bags[('user', seed)]
    again = record_engine_run(_config('user', seed), tmp_path / 'again')
    keep = ('throughput_mbps', 'per_ue_throughput_mbps', 'handovers', 'messages_by_topic')
    assert {k: again[k] for k in keep} == {k: summary[k] for k in keep}
    with BagReader(folder) as a, BagReader(tmp_path / 'again') as b:
        assert [_without_runtime(a, row) for row in a.raw_messages()] == \
            [_without_runtime(b, row) for row in b.raw_messages()]


def _without_runtime(bag, row):
    """A message row with its wall-clock ``decision_runtime_s`` zeroed (not deterministic)."""
    topic, typename, log_ns, data = row
    if typename.endswith(('UeFeedback', 'HostAssignment')):
        msg = bag.decode(typename, data)
        msg.decision_runtime_s = 0.0
        data = msg.serialize()
    return topic, log_ns, bytes(data)


def test_differences_name_the_key(tmp_path, bags):
    folder, summary = bags[('network', 0)]
    bad = json.loads(json.dumps(summary))
    bad['throughput_mbps'] *= 1.001
    bad['handovers']['hho'] += 1
    bad['per_ue_throughput_mbps'][2] += 1.0
    bad['messages_by_topic']['/clock'] += 1
    del bad['satisfaction']
    result = compare(bad, offline_metrics(folder))
    text = '\n'.join(result.differences)
    assert not result.equal
    for key in ('throughput_mbps:', 'handovers.hho', 'per_ue_throughput_mbps[2]',
                'messages_by_topic./clock', 'satisfaction: missing'):
        assert key in text
    assert 'handovers.vho' not in text


def test_cli_check_exit_codes(tmp_path, bags, capsys):
    import hlwnet_ros.cli.main as cli_main
    if 'hlwnet_ros.cli.replay' not in cli_main.COMMANDS:
        cli_main.COMMANDS = cli_main.COMMANDS + ('hlwnet_ros.cli.replay',)
    src, summary = bags[('user', 0)]
    folder = tmp_path / 'copy'
    shutil.copytree(src, folder)
    assert cli_main.main(['replay', str(folder), '--check']) == 0
    assert 'equal summary.json' in capsys.readouterr().out
    doc = json.loads((folder / 'summary.json').read_text())
    doc['satisfaction'] = 0.5
    (folder / 'summary.json').write_text(json.dumps(doc))
    assert cli_main.main(['replay', str(folder), '--check']) == 1
    assert 'satisfaction: summary 0.5' in capsys.readouterr().err
    (folder / 'summary.json').unlink()
    assert cli_main.main(['replay', str(folder), '--check']) == 2
    assert 'summary.json' in capsys.readouterr().err
    assert cli_main.main(['replay', str(folder), '--rate', '0']) == 2


def _copy_bag(src, dst, skip):
    """Copy a bag message by message, leaving out those ``skip(topic, log_ns)`` picks."""
    with BagReader(src) as bag:
        rec = BagRecorder(dst)
        for info in bag.topics():
            rec.add_topic(info.name, info.type, offered_qos_profiles=list(info.qos_profiles))
        for topic, _, log_ns, data in bag.raw_messages(order='file'):
            if not skip(topic, log_ns):
                rec.write(topic, data, log_ns)
    return rec


def test_a_dropped_message_is_a_lost_message(tmp_path, bags):
    src, summary = bags[('user', 0)]
    dropped = []

    def skip(topic, log_ns):
        if topic == '/ue_2/channel_state' and len(dropped) < 3 and log_ns >= 500_000_000:
            dropped.append(log_ns)
            return True
        return False
    rec = _copy_bag(src, tmp_path / 'lossy', skip)
    rec.close(summary)
    assert rec.report()['lost_messages_by_topic'] == {'/ue_2/channel_state': 3}
    result = check_bag(tmp_path / 'lossy')
    assert result.offline['lost_messages'] == 3
    assert result.offline['lost_messages_by_topic'] == {'/ue_2/channel_state': 3}
    assert any(line.startswith('messages_by_topic./ue_2/channel_state')
               for line in result.differences)


def test_a_missing_step_counts_as_zero_throughput(tmp_path, bags):
    src, summary = bags[('network', 0)]
    rec = _copy_bag(src, tmp_path / 'gap', lambda topic, log_ns: topic == '/hlwnet/throughput'
                    and log_ns == 300_000_000)
    rec.close(summary)
    result = check_bag(tmp_path / 'gap')
    thr = result.offline['throughput_mbps']
    with BagReader(src) as bag:
        per_step = [float(np.sum(m.throughput_mbps)) for _, _, m in
                    bag.messages(['/hlwnet/throughput'])]
    assert len(per_step) == 60
    assert thr == pytest.approx((sum(per_step) - per_step[30]) / 60)
    assert result.offline['lost_messages_by_topic'] == {'/hlwnet/throughput': 1}
    assert any(line.startswith('throughput_mbps') for line in result.differences)


def test_seq_tracker_counts_gaps_per_publisher():
    reg = registry()
    t = SeqTracker(reg)
    assert t.add_topic('/hlwnet/step_done', 'hlwnet_msgs/msg/StepDone')
    assert not t.add_topic('/clock', 'rosgraph_msgs/msg/Clock')
    sd = reg.message_class('hlwnet_msgs/msg/StepDone')
    for ue in range(3):  # three publishers on one topic, each numbering 1, 2, 3, ...
        for seq in (1, 2, 3, 5, 6) if ue == 1 else (1, 2, 3, 4):
            t.observe('/hlwnet/step_done', sd(seq=seq, role=1, entity_id=ue).serialize())
    t.observe('/clock', b'\x00\x01\x00\x00' + bytes(8))
    assert t.report() == {'lost_messages': 1,
                          'lost_messages_by_topic': {'/hlwnet/step_done': 1}}
    assert t.publishers('/hlwnet/step_done') == 3
    t.observe_seq('/x', (), 4)          # numbers 1..3 never arrived
    t.observe_seq('/x', (), 2)          # ... one of them late
    t.observe_seq('/x', (), 1)          # and another: gap closes to 1
    t.observe_seq('/x', (), 5)
    t.observe_seq('/x', (), 1)          # a restart (numbers begin again)
    t.observe_seq('/x', (), 2)
    t.observe_seq('/x', (), 2)          # a duplicate
    assert t.lost_by_topic()['/x'] == 1
    assert (t.restarts, t.duplicates) == (1, 1)


def test_service_events_count_losses_per_client_and_request_event():
    """A missing REQUEST_RECEIVED is a loss; a missing response event (no reply) is not."""
    reg = registry()
    srv = 'hlwnet_msgs/srv/AdmitHandover'
    event, info = reg.message_class(srv + '_Event'), reg.message_class(
        'service_msgs/msg/ServiceEventInfo')
    request = reg.message_class(srv + '_Request')
    topic = '/ap_3/admit_handover/_service_event'
    t = SeqTracker(reg)
    assert t.add_topic(topic, srv + '_Event')
    for client in (1, 2):
        gid = np.array([client] + [0] * 15, dtype=np.uint8)
        for seq in range(1, 6):
            for kind in range(4):
                if (client, seq, kind) in ((2, 3, 1), (1, 4, 2), (1, 4, 3)):
                    continue  # client 2's third request never arrived; client 1's 4th: no reply
                msg = event(info=info(event_type=kind, client_gid=gid, sequence_number=seq),
                            request=[request(ue_id=client)] if kind < 2 else [])
                t.observe(topic, msg.serialize())
    assert t.report() == {'lost_messages': 1, 'lost_messages_by_topic': {topic: 1}}
    assert t.publishers(topic) == 4  # (REQUEST_SENT, REQUEST_RECEIVED) x two clients


@pytest.fixture
def cyclone(monkeypatch, request):
    """The Cyclone DDS backend on this test's own domain."""
    isolate(monkeypatch, request.node.name)
    from hlwnet_ros.middleware import cyclone_backend as module
    yield module
    module.shutdown()


def test_replay_republishes_the_recorded_bytes_with_clock(cyclone, bags):
    from hlwnet_ros.bags.replay import Replayer
    from hlwnet_ros.middleware import qos
    folder, summary = bags[('network', 1)]
    node = cyclone.Node('listener', argv=[])
    got = {'/hlwnet/throughput': [], '/clock': [], '/hlwnet/topology': []}
    types = {'/hlwnet/throughput': 'hlwnet_msgs/msg/StepThroughput',
             '/clock': 'rosgraph_msgs/msg/Clock', '/hlwnet/topology': 'hlwnet_msgs/msg/Topology'}
    profiles = {'/clock': qos.BEST_EFFORT(1000), '/hlwnet/topology':
                qos.TRANSIENT_LOCAL_TOPOLOGY, '/hlwnet/throughput': qos.RELIABLE_KEEP_ALL}
    for topic, typ in types.items():
        node.create_subscription(typ, topic, got[topic].append, profiles[topic], raw=True)
    player = Replayer(folder, node=node, rate=50.0, delay_s=0.5,
                      topics=list(types) + ['/hlwnet/host_assignment'])
    stats = player.run()
    assert node.wait_for(lambda: len(got['/hlwnet/throughput']) == 60, 10.0)
    with BagReader(folder) as bag:
        recorded = [bytes(d) for _, _, _, d in bag.raw_messages(['/hlwnet/throughput'])]
    assert [bytes(d) for d in got['/hlwnet/throughput']] == recorded
    assert stats['published']['/hlwnet/host_assignment'] == 6
    assert len(got['/hlwnet/topology']) == 1
    assert len(got['/clock']) >= 30  # best effort: nearly all arrive on loopback
    assert 0.59 / 50 <= stats['wall_s'] <= 10.0
    assert stats['sim_s'] == pytest.approx(0.59)


def test_replay_rejects_a_bad_rate():
    from hlwnet_ros.bags.replay import check_rate
    for bad in (0, -1, 1e6, 'fast', float('nan')):
        with pytest.raises(ConfigError, match='--rate'):
            check_rate(bad)
    assert check_rate('2.5') == 2.5


def test_missing_summary_is_a_bag_error(tmp_path, bags):
    src, _ = bags[('user', 1)]
    shutil.copytree(src, tmp_path / 'b')
    (tmp_path / 'b' / 'summary.json').unlink()
    with pytest.raises(BagError, match='summary.json'):
        check_bag(tmp_path / 'b')
    assert np.isfinite(offline_metrics(tmp_path / 'b')['throughput_mbps'])
