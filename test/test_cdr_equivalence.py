"""CDR bytes of our DDS path equal rosbags' ``serialize_cdr`` for every message type.

Three layers are compared on seeded random messages: the generated codecs against rosbags
(both directions), the codecs against cyclonedds' own IdlStruct serializer, and the bytes a
Cyclone DDS reader actually receives from our publishers and service clients.
"""

import string
import time

import numpy as np
import pytest

from hlwnet_ros.middleware.cdr import PRIMITIVES, CdrError
from hlwnet_ros.middleware.msg_types import TypeRegistry
from hlwnet_ros.middleware.testing import isolate

STANDARD = ['builtin_interfaces/msg/Time', 'rosgraph_msgs/msg/Clock', 'std_msgs/msg/String',
            'rmw_dds_common/msg/ParticipantEntitiesInfo', 'service_msgs/msg/ServiceEventInfo']
SEEDS = [0, 1, 2]
_INT_RANGES = {'int8': (-2**7, 2**7), 'uint8': (0, 2**8), 'byte': (0, 2**8), 'char': (0, 2**8),
               'int16': (-2**15, 2**15), 'uint16': (0, 2**16), 'int32': (-2**31, 2**31),
               'uint32': (0, 2**32), 'int64': (-2**63, 2**63), 'uint64': (0, 2**64)}


@pytest.fixture(scope='module')
def reg(repo_root):
    """A registry over the repository's msg_schemas."""
    return TypeRegistry(repo_root / 'msg_schemas')


def _all_types():
    reg = TypeRegistry()
    srv = [s + part for s in reg.services for part in ('_Request', '_Response', '_Event')]
    return reg.messages + srv + STANDARD


ALL_TYPES = _all_types()


def _scalar(ftype, rng):
    if ftype.kind == 'string':
        n = int(rng.integers(0, (ftype.string_bound or 12) + 1))
        return ''.join(rng.choice(list(string.ascii_letters + ' /_')) for _ in range(n))
    if ftype.name == 'bool':
        return bool(rng.integers(0, 2))
    if ftype.name in _INT_RANGES:
        lo, hi = _INT_RANGES[ftype.name]
        return int(rng.integers(lo, hi, dtype=np.int64 if hi <= 2**63 else np.uint64))
    value = rng.normal(scale=1e3)
    return float(np.float32(value)) if ftype.name == 'float32' else float(value)


def _length(ftype, rng):
    if ftype.array == 'fixed':
        return ftype.length
    return int(rng.integers(0, (ftype.length or 6) + 1))


def random_message(reg, typename, rng):
    """A message of ``typename`` with every field drawn from ``rng``."""
    kwargs = {}
    for name, ftype in reg.fields(typename):
        if ftype.array:
            n = _length(ftype, rng)
            if ftype.kind == 'prim':
                dtype = PRIMITIVES[ftype.name][2]
                values = [_scalar(ftype, rng) for _ in range(n)]
                kwargs[name] = np.array(values, dtype=dtype)
            elif ftype.kind == 'msg':
                kwargs[name] = [random_message(reg, ftype.name, rng) for _ in range(n)]
            else:
                kwargs[name] = [_scalar(ftype, rng) for _ in range(n)]
        elif ftype.kind == 'msg':
            kwargs[name] = random_message(reg, ftype.name, rng)
        else:
            kwargs[name] = _scalar(ftype, rng)
    return reg.message_class(typename)(**kwargs)


def to_rosbags(reg, msg):
    """The same message as a rosbags object."""
    cls = reg.typestore.types[msg.__msgtype__]
    kwargs = {}
    for name, ftype in msg._field_types:
        value = getattr(msg, name)
        if ftype.kind == 'msg':
            value = ([to_rosbags(reg, v) for v in value] if ftype.array
                     else to_rosbags(reg, value))
        elif ftype.kind == 'prim' and ftype.array:
            value = np.asarray(value, dtype=PRIMITIVES[ftype.name][2])
        kwargs[name] = value
    return cls(**kwargs)


def rosbags_bytes(reg, msg):
    """Serialize ``msg`` with rosbags' CDR encoder."""
    return bytes(reg.typestore.serialize_cdr(to_rosbags(reg, msg), msg.__msgtype__))


@pytest.mark.parametrize('seed', SEEDS)
@pytest.mark.parametrize('typename', ALL_TYPES)
def test_codec_bytes_equal_rosbags(reg, typename, seed):
    """Serialize equals rosbags byte for byte; deserialize inverts both."""
    msg = random_message(reg, typename, np.random.default_rng(seed))
    ours = msg.serialize()
    theirs = rosbags_bytes(reg, msg)
    assert ours == theirs
    assert type(msg).deserialize(theirs) == msg
    back = reg.typestore.deserialize_cdr(ours, typename)
    assert bytes(reg.typestore.serialize_cdr(back, typename)) == ours


@pytest.mark.parametrize('typename', ALL_TYPES)
def test_codec_bytes_equal_cyclone_idl(reg, typename):
    """The cyclonedds IdlStruct of the type decodes our bytes and re-encodes them unchanged."""
    from hlwnet_ros.middleware.cyclone_backend.idl_types import IdlTypes
    idl = IdlTypes(reg).get(typename)
    ours = random_message(reg, typename, np.random.default_rng(7)).serialize()
    assert idl.deserialize(ours).serialize(use_version_2=False) == ours


def test_empty_sequences_and_alignment(reg):
    """Empty float64 sequences get no padding; the next field follows the count directly."""
    snap = reg.message_class('hlwnet_msgs/msg/NetworkSnapshot')()
    assert snap.serialize() == rosbags_bytes(reg, snap)
    state = reg.message_class('hlwnet_msgs/msg/ChannelState')(n_aps=3, sinr_db=[1.0, 2.0, 3.0])
    assert state.serialize() == rosbags_bytes(reg, state)


def test_two_dimensional_arrays_are_flattened(reg):
    """A (N, A) matrix given for a flattened field is stored row-major."""
    snap = reg.message_class('hlwnet_msgs/msg/NetworkSnapshot')(
        n_ues=2, n_aps=3, sinr_db=np.arange(6.0).reshape(2, 3))
    assert snap.sinr_db.tolist() == [0.0, 1.0, 2.0, 3.0, 4.0, 5.0]
    assert type(snap).deserialize(snap.serialize()).sinr_db.tolist() == snap.sinr_db.tolist()


@pytest.mark.parametrize('cut', [5, 13, 40])
def test_truncated_bytes_raise_cdr_error(reg, cut):
    """Truncated input is a CdrError (a subscription drops it), never a crash or garbage."""
    cls = reg.message_class('hlwnet_msgs/msg/ChannelState')
    data = cls(n_aps=4, sinr_db=np.ones(4), capacity_mbps=np.ones(4)).serialize()
    with pytest.raises(CdrError):
        cls.deserialize(data[:cut])


def test_big_endian_header_is_rejected(reg):
    """Only little-endian plain CDR is accepted."""
    cls = reg.message_class('hlwnet_msgs/msg/StepDone')
    with pytest.raises(CdrError, match='little-endian'):
        cls.deserialize(b'\x00\x00\x00\x00' + bytes(40))


def test_bad_field_value_names_the_field(reg):
    """A value the field cannot hold is reported with the field's name."""
    msg = reg.message_class('hlwnet_msgs/msg/StepDone')(role=300)
    with pytest.raises(ValueError, match="'role'"):
        msg.serialize()


@pytest.fixture
def node(monkeypatch, request):
    """A Cyclone DDS node on this test's own domain."""
    from hlwnet_ros.middleware import cyclone_backend as mw
    isolate(monkeypatch, request.node.name)
    n = mw.Node('cdr_probe', argv=[])
    yield n
    mw.shutdown()


def test_dds_path_bytes_equal_rosbags(reg, node):
    """What a DDS reader receives from our publishers is rosbags' CDR (plus 4-byte padding)."""
    from hlwnet_ros.middleware.qos import RELIABLE_KEEP_ALL
    received, sent = {}, {}
    rng = np.random.default_rng(3)
    for i, typename in enumerate(reg.messages + STANDARD):
        topic = f'/cdr/t{i}'
        cls = node.context.registry.message_class(typename)
        node.create_subscription(cls, topic, lambda data, t=typename: received.setdefault(t, data),
                                 RELIABLE_KEEP_ALL, raw=True)
        pub = node.create_publisher(cls, topic, RELIABLE_KEEP_ALL)
        msg = random_message(node.context.registry, typename, rng)
        assert node.wait_for(lambda: pub.get_subscription_count() == 1, 5.0)
        pub.publish(msg)  # fills msg.seq where the type has one
        sent[typename] = rosbags_bytes(reg, msg)
    assert node.wait_for(lambda: len(received) == len(sent), 10.0)
    for typename, expected in sent.items():
        got = received[typename]
        assert got[:len(expected)] == expected, typename
        assert len(got) % 4 == 0 and set(got[len(expected):]) <= {0}


def test_service_wire_format_matches_rmw_cyclonedds(reg, node):
    """Requests are encapsulation + {uint64 guid, int64 seq} + the rosbags body."""
    from cyclonedds._clayer import ddspy_take
    from cyclonedds.sub import DataReader

    from hlwnet_ros.middleware.cyclone_backend.entities import ANY_STATE, dds_qos
    from hlwnet_ros.middleware.qos import SERVICES
    srv = node.context.registry.service_type('hlwnet_msgs/srv/GetUpdateInterval')
    ctx = node.context
    spy = DataReader(ctx.participant, ctx.topic('rq/ap_0/get_update_intervalRequest',
                                                srv.Request.__msgtype__, True),
                     qos=dds_qos(SERVICES))
    client = node.create_client(srv, '/ap_0/get_update_interval')
    assert node.wait_for(lambda: client._io.writer.get_publication_matched_status()
                         .current_count == 1, 5.0)
    request = srv.Request(ue_id=4, sinr_db=12.5, theta_rad=1.0, speed_mps=2.0)
    client.call_async(request)
    deadline, samples = time.monotonic() + 5, []
    while not samples and time.monotonic() < deadline:
        samples = ddspy_take(spy._ref, ANY_STATE, 4)
        time.sleep(0.01)
    data = samples[0][0]
    guid = int.from_bytes(data[4:12], 'little')
    assert guid == client._io.writer.instance_handle & 0xFFFF_FFFF_FFFF_FFFF
    assert int.from_bytes(data[12:20], 'little', signed=True) == 1 == request.seq
    body = rosbags_bytes(reg, request)[4:]
    assert data[20:20 + len(body)] == body
