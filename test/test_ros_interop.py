"""Interop with ROS 2 code no one here wrote: rclpy, its serialization, rosidl's type hashes.

The ROS side is the Jazzy wheels of the venv and hlwnet_msgs as colcon built it
(``make venv``); every check here reads ROS's own artefacts (``rclpy.serialization``, the
rosidl-generated classes, ``share/<pkg>/msg/<Name>.json``), never this project's readers.
(a) a plain rclpy node subscribed to a Cyclone-backed graph, (b) the Cyclone backend
consuming a plain rclpy publisher, (c) a recorded bag decoded by rclpy with rosidl's
hashes, (d) a cross-vendor service call.
"""

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
import yaml

from hlwnet_ros.engine.run_config import RunConfig
from hlwnet_ros.graph.orchestrator import RunOptions, run_graph
from hlwnet_ros.middleware import backend, ros_env

pytestmark = pytest.mark.skipif(not backend.rclpy_available(),
                                reason='the ROS 2 Jazzy wheels and hlwnet_msgs are not built '
                                       '(make venv)')


def share_dirs():
    """Every ament prefix's ``share/`` (hlwnet_msgs' install, then the venv's wheels)."""
    env = ros_env.process_environment()
    return [Path(p) / 'share' for p in env['AMENT_PREFIX_PATH'].split(os.pathsep) if p]


def rosidl_hash(type_name: str) -> str:
    """The RIHS01 hash rosidl generated for ``pkg/msg/Name`` (from its ``.json``).

    A service's messages (``pkg/srv/Name_Event`` ...) are in the service's ``Name.json``.
    """
    pkg, kind, name = type_name.split('/')
    if kind == 'srv':
        name = name.rsplit('_', 1)[0] if name.endswith(('_Request', '_Response', '_Event')) \
            else name
    for share in share_dirs():
        path = share / pkg / kind / f'{name}.json'
        if path.is_file():
            hashes = json.loads(path.read_text())['type_hashes']
            return next(h['hash_string'] for h in hashes if h['type_name'] == type_name)
    raise AssertionError(f'no rosidl description of {type_name} under {share_dirs()}')


def run_ros_script(script: str, *args, timeout=120, env=None):
    """Run ``script`` in a fresh interpreter with the ROS environment; its stdout as JSON."""
    full_env = ros_env.process_environment(env if env is not None else os.environ)
    result = subprocess.run([sys.executable, '-c', textwrap.dedent(script), *map(str, args)],
                            capture_output=True, text=True, timeout=timeout, env=full_env)
    assert result.returncode == 0, result.stderr[-3000:]
    return json.loads(result.stdout.strip().splitlines()[-1])


@pytest.fixture(scope='module')
def cyclone_bag(tmp_path_factory):
    """A composed 3-UE ms-atcnn run recorded on the Cyclone backend (its own domain)."""
    out = tmp_path_factory.mktemp('interop') / 'run'
    mp = pytest.MonkeyPatch()
    from hlwnet_ros.middleware.testing import domain_for
    mp.setenv('ROS_DOMAIN_ID', str(domain_for('test_ros_interop_bag')))
    mp.setenv(backend.ENV, 'cyclonedds')
    mp.delenv('CYCLONEDDS_URI', raising=False)
    try:
        cfg = RunConfig(policy='ms-atcnn', ues=3, speed_mps=5.0, duration_s=1.0, seed=4)
        outcome = run_graph(cfg, RunOptions(out_dir=str(out), compose=True,
                                            step_timeout_s=20.0), log=lambda text: None)
    finally:
        import hlwnet_ros.middleware as mw
        mw.shutdown()
        mp.undo()
    assert outcome.exit_code == 0, outcome.message
    return out


DESERIALIZE_ALL = '''
import json, sys, importlib
from mcap.reader import make_reader
from rclpy.serialization import deserialize_message
counts, failures = {}, []
with open(sys.argv[1], 'rb') as fh:
    reader = make_reader(fh)
    classes = {}
    for schema, channel, message in reader.iter_messages():
        pkg, kind, name = schema.name.split('/')
        key = schema.name
        if key not in classes:
            try:
                classes[key] = getattr(importlib.import_module(pkg + '.' + kind), name)
            except (ImportError, AttributeError) as exc:
                classes[key] = None
                failures.append(f'{key}: no rosidl class ({exc})')
        cls = classes[key]
        if cls is None:
            continue
        try:
            deserialize_message(message.data, cls)
        except Exception as exc:
            failures.append(f'{channel.topic} seq {message.sequence}: {exc}')
            continue
        counts[channel.topic] = counts.get(channel.topic, 0) + 1
print(json.dumps({'counts': counts, 'failures': failures[:20]}))
'''


def message_topics(bag: Path):
    """``{topic: (type, hash, count)}`` of the bag's metadata.yaml, message types only."""
    info = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    topics = {}
    for entry in info['topics_with_message_count']:
        meta = entry['topic_metadata']
        topics[meta['name']] = (meta['type'], meta['type_description_hash'],
                                entry['message_count'])
    return topics


def test_every_message_of_a_bag_deserializes_with_rclpy(cyclone_bag):
    """(c) rclpy's own deserializer reads every message of every ``/msg/`` topic."""
    mcap_file = next(cyclone_bag.glob('*.mcap'))
    got = run_ros_script(DESERIALIZE_ALL, mcap_file)
    topics = message_topics(cyclone_bag)
    assert got['failures'] == []
    expected = {t: n for t, (_, _, n) in topics.items() if n}
    assert got['counts'] == expected
    assert sum(expected.values()) > 1000 and '/hlwnet/topology' in expected
    assert sum(n for t, n in expected.items() if t.endswith('/_service_event')) >= 4


def test_bag_type_hashes_are_rosidls(cyclone_bag):
    """(c) metadata.yaml's and the MCAP channels' RIHS01 hashes equal rosidl's."""
    from mcap.reader import make_reader
    topics = message_topics(cyclone_bag)
    checked = events = 0
    for topic, (type_name, type_hash, _) in topics.items():
        assert type_hash == rosidl_hash(type_name), topic
        checked += 1
        events += topic.endswith('/_service_event')
        if topic.endswith('/_service_event'):  # as ros2 bag record --all-services names it
            assert type_name.startswith('hlwnet_msgs/srv/') and type_name.endswith('_Event')
    with open(next(cyclone_bag.glob('*.mcap')), 'rb') as fh:
        summary = make_reader(fh).get_summary()
    for channel in summary.channels.values():
        schema = summary.schemas[channel.schema_id]
        assert channel.metadata['topic_type_hash'] == rosidl_hash(schema.name), channel.topic
    assert checked >= 10 and events == 3 * 17


EVENT_BYTES = '''
import json, sys
from mcap.reader import make_reader
from rclpy.serialization import deserialize_message, serialize_message
import hlwnet_msgs.srv as srv
out = {'events': 0, 'differ': [], 'types': {}}
with open(sys.argv[1], 'rb') as fh:
    for schema, channel, message in make_reader(fh).iter_messages():
        if not channel.topic.endswith('/_service_event'):
            continue
        event = deserialize_message(message.data, getattr(srv, schema.name.split('/')[2]))
        again = serialize_message(event)
        ours = bytes(message.data)
        # rclpy leaves its padding bytes unset (garbage); ours are 0
        if len(again) != len(ours) or any(a != b and b != 0 for a, b in zip(again, ours)):
            out['differ'].append(channel.topic)
        shape = (int(event.info.event_type), len(event.request), len(event.response))
        key = ' '.join(map(str, shape))
        out['types'][key] = out['types'].get(key, 0) + 1
        out['events'] += 1
print(json.dumps(out))
'''


def test_service_events_of_the_cyclone_backend_are_rclpys_bytes(cyclone_bag):
    """The Cyclone backend's introspection events: rclpy re-serializes them to the same bytes.

    Each call gives four events (REQUEST_SENT/RECEIVED with the request, RESPONSE_SENT/
    RECEIVED with the response), as rcl's introspection in the CONTENTS state.
    """
    got = run_ros_script(EVENT_BYTES, next(cyclone_bag.glob('*.mcap')))
    assert got['differ'] == [] and got['events'] >= 4
    calls = got['types']['0 1 0']
    assert got['types'] == {'0 1 0': calls, '1 1 0': calls, '2 0 1': calls, '3 0 1': calls}


def test_rosidl_classes_and_the_cyclone_cdr_agree(tmp_path):
    """One message serialized by rclpy and by the Cyclone backend: each decodes the other's.

    rmw_fastrtps' buffer can end with a few bytes past the CDR data (12 here, not zeroed),
    so the check is our bytes as a prefix of rclpy's and each decode of the other's.
    """
    from hlwnet_ros.middleware.cyclone_backend import get_message_type
    snapshot = get_message_type('hlwnet_msgs/msg/NetworkSnapshot')
    time_type = get_message_type('builtin_interfaces/msg/Time')
    ours = snapshot(seq=7, stamp=time_type(sec=1, nanosec=5), step=3, n_ues=2, n_aps=2,
                    sinr_db=[1.5, -2.0, 3.25, 40.0], association=[1, -1],
                    positions_m=[0.5, 9.5, 2.0, 3.0])
    got = run_ros_script('''
        import array, json, sys
        from rclpy.serialization import deserialize_message, serialize_message
        from hlwnet_msgs.msg import NetworkSnapshot
        from builtin_interfaces.msg import Time
        m = NetworkSnapshot(seq=7, stamp=Time(sec=1, nanosec=5), step=3, n_ues=2, n_aps=2,
                            sinr_db=array.array('d', [1.5, -2.0, 3.25, 40.0]),
                            association=array.array('i', [1, -1]),
                            positions_m=array.array('d', [0.5, 9.5, 2.0, 3.0]))
        theirs = deserialize_message(bytes.fromhex(sys.argv[1]), NetworkSnapshot)
        print(json.dumps({'hex': serialize_message(m).hex(), 'equal': theirs == m}))
    ''', ours.serialize().hex())
    assert got['equal']  # rclpy decodes our CDR to the message it builds itself
    assert bytes.fromhex(got['hex']).startswith(ours.serialize())
    assert snapshot.deserialize(bytes.fromhex(got['hex'])) == ours


LISTENER = '''
import json, sys, time
import rclpy
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy)
import importlib

spec = json.loads(sys.argv[1])
rclpy.init(domain_id=int(spec['domain']))
node = rclpy.create_node('plain_rclpy_listener')
counts, seqs, finals, heard = {}, {}, [], [0.0]

def profile(kind):
    if kind == 'best_effort':
        return QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
    return QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE,
                      durability=(DurabilityPolicy.TRANSIENT_LOCAL if kind == 'latched'
                                  else DurabilityPolicy.VOLATILE))

def on(topic):
    def cb(msg):
        heard[0] = time.monotonic()
        counts[topic] = counts.get(topic, 0) + 1
        if hasattr(msg, 'seq'):
            seqs.setdefault(topic, []).append(msg.seq)
        if topic == '/hlwnet/metrics' and msg.is_final:
            finals.append(time.monotonic())
    return cb

for topic, (type_name, kind) in spec['topics'].items():
    pkg, sub, name = type_name.split('/')
    cls = getattr(importlib.import_module(pkg + '.' + sub), name)
    node.create_subscription(cls, topic, on(topic), profile(kind))
print('ready', flush=True)
nodes, services = set(), set()
deadline = time.monotonic() + spec['timeout']
last_look = 0.0
# done a second after the final Metrics once nothing more comes (a busy host delivers late)
while time.monotonic() < deadline and not (finals and time.monotonic() > max(finals[0],
                                                                             heard[0]) + 1.0):
    rclpy.spin_once(node, timeout_sec=0.05)
    if time.monotonic() - last_look > 0.5:
        last_look = time.monotonic()
        nodes |= {ns.rstrip('/') + '/' + n for n, ns in node.get_node_names_and_namespaces()}
        services |= {n for n, _ in node.get_service_names_and_types()}
print(json.dumps({'counts': counts, 'seqs': seqs, 'nodes': sorted(nodes),
                  'services': sorted(services), 'final': bool(finals)}))
'''


def test_a_plain_rclpy_node_follows_a_cyclone_graph(tmp_path, monkeypatch):
    """(a) Every topic reaches a plain rclpy node losslessly; every node and service listed."""
    from hlwnet_ros.middleware.testing import domain_for, isolate
    from hlwnet_ros.nodes import topics as t
    domain = isolate(monkeypatch, 'test_a_plain_rclpy_node_follows_a_cyclone_graph')
    assert domain == domain_for('test_a_plain_rclpy_node_follows_a_cyclone_graph')
    monkeypatch.setenv(backend.ENV, 'cyclonedds')
    n_ues = 3
    kinds = {t.CLOCK: 'best_effort', t.TOPOLOGY: 'latched'}
    watched = {topic: (type_name, kinds.get(topic, 'reliable'))
               for topic, type_name in t.TYPES.items()}
    watched.update({t.channel_state(k): (t.CHANNEL_STATE_TYPE, 'reliable')
                    for k in range(n_ues)})
    spec = {'domain': domain, 'topics': watched, 'timeout': 150}
    env = ros_env.process_environment()
    listener = subprocess.Popen([sys.executable, '-c', LISTENER, json.dumps(spec)],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                env=env)
    try:
        assert listener.stdout.readline().strip() == 'ready', listener.stderr.read()[-2000:]
        cfg = RunConfig(policy='ms-atcnn', ues=n_ues, speed_mps=5.0, duration_s=2.0, seed=2)
        outcome = run_graph(cfg, RunOptions(out_dir=str(tmp_path / 'run'),
                                            step_timeout_s=20.0), log=lambda text: None)
        assert outcome.exit_code == 0, outcome.message
        out, err = listener.communicate(timeout=60)
    finally:
        if listener.poll() is None:
            listener.kill()
            listener.wait()
        import hlwnet_ros.middleware as mw
        mw.shutdown()
    assert listener.returncode == 0, err[-3000:]
    got = json.loads(out.strip().splitlines()[-1])
    bag = message_topics(tmp_path / 'run')
    assert got['final']
    for topic, (type_name, kind) in watched.items():
        recorded = bag[topic][2] if topic in bag else 0  # e.g. no controller, no assignments
        if kind == 'best_effort':
            assert 0 < got['counts'].get(topic, 0) <= cfg.n_steps, topic
            continue
        assert got['counts'].get(topic, 0) == recorded, topic
        if topic not in (t.FEEDBACK, t.HANDOVER_EVENTS, t.STEP_DONE, t.UES_DONE) and \
                type_name.startswith(t.PKG):  # the standard types (markers) have no seq
            # one writer: its seq runs 1, 2, 3, ... without a gap
            assert got['seqs'].get(topic, []) == list(range(1, recorded + 1)), topic
    expected_nodes = {'/room_sim', '/metrics_recorder', *(f'/ap_{a}' for a in range(17)),
                      *(f'/ue_{k}' for k in range(n_ues))}
    assert expected_nodes <= set(got['nodes'])
    expected_services = {name(a) for a in range(17)
                         for name in (t.admit_service, t.release_service, t.interval_service)}
    assert expected_services <= set(got['services'])


TALKER = '''
import sys, time
import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy, HistoryPolicy
from rosgraph_msgs.msg import Clock
from hlwnet_msgs.msg import Ping, StepDone
rclpy.init(domain_id=int(sys.argv[1]))
node = rclpy.create_node('plain_rclpy_talker')
clock = node.create_publisher(Clock, '/clock', QoSProfile(depth=1,
                              reliability=ReliabilityPolicy.BEST_EFFORT))
done = node.create_publisher(StepDone, '/hlwnet/step_done',
                             QoSProfile(history=HistoryPolicy.KEEP_ALL))
ready = []
# The reader side matches a writer later than the writer side matches the reader; a volatile
# reader misses what was written in between. So the listener says when it sees this writer.
node.create_subscription(Ping, '/interop/ready', ready.append, 10)
deadline = time.monotonic() + 60
while not ready and time.monotonic() < deadline:
    rclpy.spin_once(node, timeout_sec=0.05)
if not ready:
    sys.exit('the listener never said it was ready')
for step in range(1, 201):
    msg = Clock()
    msg.clock.sec, msg.clock.nanosec = divmod(step * 10_000_000, 1_000_000_000)
    clock.publish(msg)
    done.publish(StepDone(seq=step, step=step, role=StepDone.ROLE_UE, entity_id=7))
    time.sleep(0.002)
time.sleep(2.0)
'''


def test_the_cyclone_backend_reads_a_plain_rclpy_publisher(monkeypatch):
    """(b) ``/clock`` and a hlwnet_msgs topic from rclpy arrive decoded on the Cyclone side."""
    from hlwnet_ros.middleware.cyclone_backend import Node, shutdown
    from hlwnet_ros.middleware.qos import BEST_EFFORT_CLOCK, RELIABLE, RELIABLE_KEEP_ALL
    from hlwnet_ros.middleware.testing import isolate
    domain = isolate(monkeypatch, 'test_the_cyclone_backend_reads_a_plain_rclpy_publisher')
    talker = subprocess.Popen([sys.executable, '-c', TALKER, str(domain)],
                              stderr=subprocess.PIPE, text=True,
                              env=ros_env.process_environment())
    steps, clocks = [], []
    try:
        node = Node('cyclone_listener', argv=[], domain_id=domain)
        node.create_subscription('hlwnet_msgs/msg/StepDone', '/hlwnet/step_done',
                                 lambda m: steps.append((m.seq, m.step, m.entity_id)),
                                 RELIABLE_KEEP_ALL)
        node.create_subscription('rosgraph_msgs/msg/Clock', '/clock',
                                 lambda m: clocks.append(m.clock.sec * 10**9 + m.clock.nanosec),
                                 BEST_EFFORT_CLOCK)
        ping = node.create_publisher('hlwnet_msgs/msg/Ping', '/interop/ready', RELIABLE(10))
        assert node.wait_for(lambda: node.count_publishers('/hlwnet/step_done') == 1
                             and node.count_publishers('/clock') == 1
                             and ping.get_subscription_count() == 1, 60.0)
        assert node.wait_for(lambda: (ping.publish(ping.msg_type(origin='cyclone')) or
                                      bool(steps)), 30.0)
        node.wait_for(lambda: len(steps) == 200, 60.0)
    finally:
        shutdown()
        talker.wait(120)
    assert talker.returncode == 0, talker.stderr.read()[-2000:]
    assert steps == [(k, k, 7) for k in range(1, 201)]
    assert clocks and all(c % 10_000_000 == 0 for c in clocks) and clocks == sorted(clocks)


CLIENT = '''
import json, sys, time
import rclpy
from hlwnet_msgs.srv import GetUpdateInterval
rclpy.init(domain_id=int(sys.argv[1]))
node = rclpy.create_node('plain_rclpy_client')
client = node.create_client(GetUpdateInterval, sys.argv[2])
found = client.wait_for_service(timeout_sec=30.0)
future = client.call_async(GetUpdateInterval.Request(ue_id=1, speed_mps=2.0))
deadline = time.monotonic() + float(sys.argv[3])
while not future.done() and time.monotonic() < deadline:
    rclpy.spin_once(node, timeout_sec=0.05)
print(json.dumps({'found': found, 'replied': future.done()}))
'''


def test_a_rclpy_client_gets_no_reply_from_a_cyclone_service(monkeypatch):
    """(d) Services do not cross vendors: the request reaches no callback, no reply comes.

    rmw_cyclonedds (and this backend, wire-compatible with it) carries the request id in
    the payload (a 24-byte header before the request); Fast DDS carries it in RTPS inline
    QoS and sizes its history for the bare request, so it drops the larger sample
    ("Change payload size ... larger than the history payload size"). The service is
    listed, so ``wait_for_service`` succeeds; the call itself never completes. The graph
    therefore never mixes backends across a service (ROS2_INTEROP.md section 2.2).
    """
    from hlwnet_ros.middleware.cyclone_backend import Node, shutdown
    from hlwnet_ros.middleware.testing import isolate
    domain = isolate(monkeypatch, 'test_a_rclpy_client_gets_no_reply_from_a_cyclone_service')
    calls = []
    node = Node('ap_0', argv=[], domain_id=domain)

    def serve(request, response):
        calls.append(request.ue_id)
        response.ue_id, response.valid, response.interval_s = request.ue_id, True, 0.5
        return response
    node.create_service('hlwnet_msgs/srv/GetUpdateInterval', '/ap_0/get_update_interval',
                        serve)
    client = subprocess.Popen([sys.executable, '-c', CLIENT, str(domain),
                               '/ap_0/get_update_interval', '5'],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                              env=ros_env.process_environment())
    try:
        node.wait_for(lambda: client.poll() is not None, 60.0)
    finally:
        shutdown()
    out, err = client.communicate(timeout=30)
    got = json.loads(out.strip().splitlines()[-1])
    assert got == {'found': True, 'replied': False}, err[-2000:]
