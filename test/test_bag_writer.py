"""BagRecorder: real messages over the middleware into a rosbag2 MCAP bag, read by others.

The end-to-end test publishes on loopback (its own DDS domain), records with raw
subscriptions (a service's introspection events too), and opens the bag with rosbags and
with mcap + mcap_ros2, neither of which we wrote (through the name shims of
:mod:`hlwnet_ros.bags.foreign_readers`).
"""

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from hlwnet_ros.bags import schemas
from hlwnet_ros.bags.reader import BagReader
from hlwnet_ros.bags.writer import BagRecorder
from hlwnet_ros.errors import BagError, ConfigError
from hlwnet_ros.middleware import qos
from hlwnet_ros.middleware.msg_types import registry
from hlwnet_ros.middleware.testing import isolate

P = 'hlwnet_msgs/msg/'


@pytest.fixture
def cyclone(monkeypatch, request):
    """The Cyclone DDS backend on this test's own domain."""
    isolate(monkeypatch, request.node.name)
    from hlwnet_ros.middleware import cyclone_backend as module
    yield module
    module.shutdown()


def _stamp(reg, step):
    return reg.message_class('builtin_interfaces/msg/Time')(sec=step // 100,
                                                            nanosec=(step % 100) * 10 ** 7)


def _open_with_rosbags(folder):
    from hlwnet_ros.bags.foreign_readers import rosbags_messages
    return list(rosbags_messages(Path(folder)))


def _open_with_mcap(mcap_path):
    from mcap.reader import make_reader
    from mcap.stream_reader import StreamReader
    from hlwnet_ros.bags.foreign_readers import mcap_ros2_decoder_factory
    with open(mcap_path, 'rb') as fh:
        reader = make_reader(fh, decoder_factories=[mcap_ros2_decoder_factory()])
        header = reader.get_header()
        summary = reader.get_summary()
        decoded = [(ch.topic, msg.log_time, obj)
                   for _, ch, msg, obj in reader.iter_decoded_messages()]
        fh.seek(0)
        records = sum(1 for _ in StreamReader(fh, validate_crcs=True).records)
    return header, summary, decoded, records


def test_end_to_end_publish_record_and_read_with_foreign_readers(cyclone, tmp_path):
    reg = registry()
    talker = cyclone.Node('room_sim', argv=[])
    ap = cyclone.Node('ap_3', argv=[])
    ue = cyclone.Node('ue_1', argv=[])
    recorder = cyclone.Node('metrics_recorder', argv=[])
    rec = BagRecorder(tmp_path / 'run')
    topics = {'/clock': ('rosgraph_msgs/msg/Clock', qos.BEST_EFFORT_CLOCK),
              '/ue_1/channel_state': (P + 'ChannelState', qos.RELIABLE(10)),
              '/hlwnet/step_done': (P + 'StepDone', qos.RELIABLE_KEEP_ALL)}
    for topic, (typ, profile) in topics.items():
        rec.add_topic(topic, typ, profile)
        recorder.create_subscription(typ, topic, lambda data, t=topic: rec.write(t, data),
                                     qos.RELIABLE_KEEP_ALL if profile.reliable else profile,
                                     raw=True)
    from hlwnet_ros.middleware.service_introspection import configure
    events = rec.add_service('/ap_3/admit_handover', 'hlwnet_msgs/srv/AdmitHandover')
    assert events == '/ap_3/admit_handover/_service_event'
    recorder.create_subscription('hlwnet_msgs/srv/AdmitHandover_Event', events,
                                 lambda data: rec.write(events, data), qos.RELIABLE_KEEP_ALL,
                                 raw=True)
    srv_type = reg.service_type('hlwnet_msgs/srv/AdmitHandover')

    def admit(request, response):
        response.ue_id, response.ap_id, response.accepted = request.ue_id, 3, True
        return response
    configure(ap, ap.create_service(srv_type, '/ap_3/admit_handover', admit))
    client = ue.create_client(srv_type, '/ap_3/admit_handover')
    configure(ue, client)
    state_pub = talker.create_publisher(P + 'ChannelState', '/ue_1/channel_state',
                                        qos.RELIABLE(10))
    done_pubs = [node.create_publisher(P + 'StepDone', '/hlwnet/step_done',
                                       qos.RELIABLE_KEEP_ALL) for node in (ap, ue)]
    clock_pub = talker.create_publisher('rosgraph_msgs/msg/Clock', '/clock',
                                        qos.BEST_EFFORT_CLOCK)
    pubs = [state_pub, clock_pub, *done_pubs]
    assert talker.wait_for(lambda: all(p.get_subscription_count() >= 1 for p in pubs), 10.0)
    assert ue.wait_for(client.service_is_ready, 10.0)
    assert ue.wait_for(lambda: client.introspection.matched() >= 1, 10.0)
    cs, sd = reg.message_class(P + 'ChannelState'), reg.message_class(P + 'StepDone')
    clock = reg.message_class('rosgraph_msgs/msg/Clock')
    n_steps = 30
    for step in range(n_steps):
        stamp = _stamp(reg, step)
        clock_pub.publish(clock(clock=stamp))
        state_pub.publish(cs(stamp=stamp, step=step, ue_id=1, n_aps=17,
                             sinr_db=np.linspace(-5, 40, 17), capacity_mbps=np.ones(17) * step,
                             host_ap=3))
        for role, pub in zip((2, 1), done_pubs):
            pub.publish(sd(stamp=stamp, step=step, role=role, entity_id=1 if role == 1 else 3))
        talker.wait_for(lambda: False, 0.002)
    future = client.call_async(srv_type.Request(ue_id=1, to_ap=3, stamp=_stamp(reg, 29),
                                                step=29, rate_mbps=50.0))
    assert ue.wait_for(future.done, 10.0)
    want = {'/ue_1/channel_state': n_steps, '/hlwnet/step_done': 2 * n_steps, events: 4}
    assert recorder.wait_for(
        lambda: all(rec.message_counts()[t] >= n for t, n in want.items()), 10.0)
    rec.close({'run': 'e2e'})
    assert rec.report()['lost_messages'] == 0
    counts = rec.message_counts()
    assert {t: counts[t] for t in want} == want

    foreign = _open_with_rosbags(tmp_path / 'run')
    assert len(foreign) == sum(counts.values())
    states = [m for t, _, m in foreign if t == '/ue_1/channel_state']
    assert [m.seq for m in states] == list(range(1, n_steps + 1))
    assert [m.step for m in states] == list(range(n_steps))
    assert np.allclose(states[-1].capacity_mbps, np.ones(17) * (n_steps - 1))
    # log time = sim time: the message's own stamp
    logs = {m.step: log for t, log, m in foreign if t == '/ue_1/channel_state'}
    assert logs[25] == 250_000_000
    calls = [m for t, _, m in foreign if t == events]
    assert sorted(int(m.info.event_type) for m in calls) == [0, 1, 2, 3]
    assert {int(m.info.sequence_number) for m in calls} == {1}
    assert len({bytes(m.info.client_gid) for m in calls}) == 1  # as rmw_cyclonedds: one GID
    (request,) = [m.request[0] for m in calls if m.info.event_type == 0]
    assert (request.ue_id, request.to_ap, request.rate_mbps, request.seq) == (1, 3, 50.0, 1)
    (reply,) = [m.response[0] for m in calls if m.info.event_type == 3]
    assert reply.accepted and reply.ap_id == 3

    header, summary, decoded, records = _open_with_mcap(rec.mcap_path)
    assert header.profile == 'ros2'
    assert len(decoded) == summary.statistics.message_count == len(foreign)
    assert records > len(decoded)
    mcap_calls = [obj for t, _, obj in decoded if t == events]
    assert [len(o.request) + 2 * len(o.response) for o in mcap_calls] == [1, 1, 2, 2]
    assert mcap_calls[0].request[0].rate_mbps == 50.0
    mcap_states = [obj for t, _, obj in decoded if t == '/ue_1/channel_state']
    assert [o.seq for o in mcap_states] == list(range(1, n_steps + 1))
    assert list(mcap_states[3].sinr_db) == pytest.approx(list(np.linspace(-5, 40, 17)))
    assert yaml.safe_load((tmp_path / 'run' / 'metadata.yaml').read_text())[
        'rosbag2_bagfile_information']['message_count'] == len(foreign)


def _tiny_bag(folder, compression='zstd', n=5):
    reg = registry()
    rec = BagRecorder(folder, compression=compression)
    rec.add_topic('/hlwnet/throughput', P + 'StepThroughput', qos.RELIABLE(10))
    rec.add_topic('/clock', 'rosgraph_msgs/msg/Clock', qos.BEST_EFFORT_CLOCK)
    thr, clock = reg.message_class(P + 'StepThroughput'), reg.message_class(
        'rosgraph_msgs/msg/Clock')
    for step in range(n):
        rec.write('/clock', clock(clock=_stamp(reg, step)).serialize())
        rec.write('/hlwnet/throughput', thr(seq=step + 1, stamp=_stamp(reg, step), step=step,
                                            n_ues=2, throughput_mbps=[1.0, 2.0],
                                            association=[0, 16]).serialize())
    return rec


@pytest.mark.parametrize('compression', ['zstd', 'none'])
def test_file_layout_is_what_rosbag2_writes(tmp_path, compression):
    rec = _tiny_bag(tmp_path / 'b', compression)
    rec.close()
    reg = registry()
    header, summary, _, _ = _open_with_mcap(rec.mcap_path)
    assert rec.mcap_path.name == 'b_0.mcap'
    assert header.profile == 'ros2'
    assert {s.encoding for s in summary.schemas.values()} == {'ros2msg'}
    assert {c.message_encoding for c in summary.channels.values()} == {'cdr'}
    assert {c.compression for c in summary.chunk_indexes} == {
        'zstd' if compression == 'zstd' else ''}
    for ch in summary.channels.values():
        schema = summary.schemas[ch.schema_id]
        assert ch.metadata['topic_type_hash'] == reg.type_hash(schema.name)
        assert yaml.safe_load(ch.metadata['offered_qos_profiles'])[0]['history'] == 'keep_last'
    text = next(s for s in summary.schemas.values() if s.name.endswith('StepThroughput'))
    text = text.data.decode()
    assert text.startswith('# Throughput every UE received')  # the .msg file, comments kept
    assert f'{"=" * 80}\nMSG: builtin_interfaces/msg/Time\nint32 sec' in text
    meta = yaml.safe_load((tmp_path / 'b' / 'metadata.yaml').read_text())
    info = meta['rosbag2_bagfile_information']
    assert info['version'] == 9 and info['storage_identifier'] == 'mcap'
    assert info['relative_file_paths'] == ['b_0.mcap']
    assert info['duration']['nanoseconds'] == 40_000_000
    entry = {t['topic_metadata']['name']: t for t in info['topics_with_message_count']}
    clock = entry['/clock']['topic_metadata']
    assert clock['offered_qos_profiles'][0]['reliability'] == 'best_effort'
    assert clock['type_description_hash'] == reg.type_hash('rosgraph_msgs/msg/Clock')
    assert entry['/hlwnet/throughput']['message_count'] == 5
    with BagReader(tmp_path / 'b') as bag:
        stored = bag.stored_metadata()['rosbag2_bagfile_information']
    assert stored['message_count'] == info['message_count'] == 10


def test_service_events_have_the_event_message_as_schema():
    """The ``_Event`` message itself (not the .srv text), halves named as their fields say."""
    reg = registry()
    text = schemas.msgdef(reg, 'hlwnet_msgs/srv/AdmitHandover_Event')
    sections = text.split('=' * 80 + '\n')
    assert sections[0] == ('service_msgs/ServiceEventInfo info\n'
                           'hlwnet_msgs/AdmitHandover_Request[<=1] request\n'
                           'hlwnet_msgs/AdmitHandover_Response[<=1] response\n')
    names = [part.splitlines()[0] for part in sections[1:]]
    assert names == ['MSG: service_msgs/msg/ServiceEventInfo', 'MSG: builtin_interfaces/msg/Time',
                     'MSG: hlwnet_msgs/AdmitHandover_Request',
                     'MSG: hlwnet_msgs/AdmitHandover_Response']
    assert '---' not in text and 'int64 sequence_number' in sections[1]
    assert sections[3].splitlines()[1].startswith('# UE -> target AP')  # .srv comments kept
    # bags of earlier versions: the halves as msg/ aliases still resolve
    alias = schemas.service_half_alias('hlwnet_msgs/srv/AdmitHandover', '_Request')
    assert schemas.real_type(reg, alias) == 'hlwnet_msgs/srv/AdmitHandover_Request'
    assert schemas.real_type(reg, P + 'StepDone') == P + 'StepDone'


def test_log_time_defaults_to_the_stamp_then_the_latest_stamp(tmp_path):
    reg = registry()
    rec = _tiny_bag(tmp_path / 'b')
    events = rec.add_service('/ap_0/release', 'hlwnet_msgs/srv/ReleaseHandover')
    info = reg.message_class('service_msgs/msg/ServiceEventInfo')(stamp=_stamp(reg, 7))
    event = reg.message_class('hlwnet_msgs/srv/ReleaseHandover_Event')(info=info)
    rec.write(events, event.serialize())  # a service event: its info.stamp
    half = 'hlwnet_msgs/srv/ReleaseHandover_Response'  # as bags of earlier versions had it
    rec.add_topic('/ap_0/release/response', half)
    rec.write('/ap_0/release/response', reg.message_class(half)(seq=1).serialize())  # no stamp
    rec.write('/hlwnet/throughput', b'\x00\x01\x00\x00' + bytes(40), log_time_ns=123)
    rec.close()
    with BagReader(tmp_path / 'b') as bag:
        logs = [(t, log) for t, _, log, _ in bag.raw_messages(order='file')]
    assert (events, 70_000_000) in logs
    assert ('/ap_0/release/response', 70_000_000) in logs
    assert ('/hlwnet/throughput', 123) in logs


def test_bad_use_raises_clear_errors(tmp_path):
    rec = _tiny_bag(tmp_path / 'b')
    with pytest.raises(ConfigError, match='StepThroughput'):
        rec.add_topic('/clock', P + 'StepThroughput')
    assert rec.add_topic('/clock', 'rosgraph_msgs/msg/Clock') == rec.add_topic(
        '/clock', 'rosgraph_msgs/Clock')
    with pytest.raises(BagError, match='add_topic'):
        rec.write('/nope', b'\x00\x01\x00\x00')
    with pytest.raises(BagError, match='unknown_msgs'):
        rec.add_topic('/x', 'unknown_msgs/msg/Nothing')
    rec.close()
    rec.close()  # idempotent
    with pytest.raises(BagError, match='closed'):
        rec.write('/clock', b'\x00\x01\x00\x00')
    with pytest.raises(ConfigError, match='already holds a bag'):
        BagRecorder(tmp_path / 'b')
    (tmp_path / 'run' / 'logs').mkdir(parents=True)  # other files of a run are fine
    (tmp_path / 'run' / 'params.yaml').write_text('x: 1\n')
    BagRecorder(tmp_path / 'run').close()
    BagRecorder(tmp_path / 'run', overwrite=True).close()
    assert (tmp_path / 'run' / 'params.yaml').is_file()
    with pytest.raises(ConfigError, match='compression'):
        BagRecorder(tmp_path / 'c', compression='bz2')
    with pytest.raises(ConfigError, match='folder'):
        BagRecorder(tmp_path / 'x.mcap')


def test_summary_gets_the_counts_and_losses(tmp_path):
    import json
    rec = _tiny_bag(tmp_path / 'b')
    rec.close({'throughput_mbps': 3.0})
    doc = json.loads((tmp_path / 'b' / 'summary.json').read_text())
    assert doc['throughput_mbps'] == 3.0
    assert doc['messages'] == 10
    assert doc['messages_by_topic'] == {'/clock': 5, '/hlwnet/throughput': 5}
    assert doc['lost_messages'] == 0 and doc['lost_messages_by_topic'] == {}


RECORDER_SCRIPT = textwrap.dedent('''
    import sys, time
    from hlwnet_ros.bags.bench import step_messages
    from hlwnet_ros.bags.writer import BagRecorder
    from hlwnet_ros.middleware.msg_types import registry
    reg = registry()
    rec = BagRecorder(sys.argv[1], flush_interval_s=0.2)
    step = 0
    batch = step_messages(reg, 0)
    for topic, typ, _ in batch:
        rec.add_topic(topic, typ)
    print('ready', flush=True)
    while True:
        for topic, _, data in step_messages(reg, step):
            rec.write(topic, data)
        step += 1
        time.sleep(0.005)
''')


def start_recorder(folder):
    """A subprocess recording a synthetic 20-UE stream into ``folder`` until signalled."""
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parent.parent))
    proc = subprocess.Popen([sys.executable, '-c', RECORDER_SCRIPT, str(folder)], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == 'ready', proc.stderr.read()
    return proc


def test_sigint_leaves_a_finalised_bag(tmp_path):
    proc = start_recorder(tmp_path / 'run')
    time.sleep(1.0)
    proc.send_signal(signal.SIGINT)
    proc.wait(timeout=30)
    with BagReader(tmp_path / 'run') as bag:
        count = bag.message_count
        steps = [m.step for _, _, m in bag.messages(['/hlwnet/throughput'])]
    assert count > 80
    assert steps == list(range(len(steps)))
    meta = yaml.safe_load((tmp_path / 'run' / 'metadata.yaml').read_text())
    assert meta['rosbag2_bagfile_information']['message_count'] == count


def test_bag_sink_declares_topics_and_reports(tmp_path):
    from hlwnet_ros.bags.sink import BagSink
    reg = registry()
    rec = BagRecorder(tmp_path / 'sink')
    sink = BagSink(rec, qos_of={'/hlwnet/step_done': qos.RELIABLE_KEEP_ALL}.get,
                   types={'/clock': 'rosgraph_msgs/msg/Clock'})
    sd = reg.message_class(P + 'StepDone')
    clock = reg.message_class('rosgraph_msgs/msg/Clock')
    for step in range(4):
        sink.write('/hlwnet/step_done', sd(seq=step + 1, stamp=_stamp(reg, step), step=step),
                   time.time_ns())
        sink.write('/clock', clock(clock=_stamp(reg, step)).serialize(), time.time_ns())
    with pytest.raises(BagError, match='undeclared'):
        sink.write('/raw', b'\x00\x01\x00\x00')
    sink.close()
    sink.close()
    sink.write('/clock', clock(clock=_stamp(reg, 9)).serialize())
    assert sink.late == 1
    assert sink.report['messages_by_topic'] == {'/clock': 4, '/hlwnet/step_done': 4}
    assert sink.report['lost_messages'] == 0
    with BagReader(tmp_path / 'sink') as bag:
        topics = {t.name: t for t in bag.topics()}
        logs = [log for _, _, log, _ in bag.raw_messages(['/hlwnet/step_done'])]
    assert topics['/hlwnet/step_done'].qos_profiles[0]['history'] == 'keep_all'
    assert logs == [0, 10_000_000, 20_000_000, 30_000_000]


def test_bench_rows_have_the_bench_layout():
    from hlwnet_ros.bags import bench
    rows = bench.run(quick=True)
    assert [r['name'] for r in rows] == ['bag-write', 'bag-close']
    for r in rows:
        assert r['ues'] == 20 and r['messages'] == 50 * 80 and r['per'] == 'message'
        assert 0 < r['min_us'] <= r['median_us'] <= r['max_us'] and r['cpu_us'] > 0
