"""Property tests of message decoding: every hlwnet_msgs type, random valid and invalid input.

* Random valid messages of every project message type and service half serialize with our
  CDR codec to exactly the bytes rosbags writes, and decode identically both ways.
* Random byte strings never crash the decoder: it returns a message or raises a clear
  ``ValueError`` (``CdrError`` for framing problems), never an IndexError, struct.error ...
* Malformed field values (NaN, wrong array sizes, unknown AP/UE ids) are rejected by
  ``check_message``; a bag's reader skips such messages.
"""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hlwnet_ros.middleware.cdr import PRIMITIVES, CdrError
from hlwnet_ros.middleware.msg_types import registry
from hlwnet_ros.middleware.validation import check_message

REG = registry()
TYPES = REG.messages + [s + half for s in REG.services for half in ('_Request', '_Response')]
SETTINGS = settings(max_examples=25, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow])
INT_BOUNDS = {'int8': 7, 'int16': 15, 'int32': 31, 'int64': 63}


def _scalar(ftype):
    name = ftype.name
    if ftype.kind == 'string':
        chars = st.characters(blacklist_categories=('Cs',), blacklist_characters='\x00')
        return st.text(chars, max_size=ftype.string_bound or 12)
    if name == 'bool':
        return st.booleans()
    if name in ('float32', 'float64'):
        return st.floats(allow_nan=False, width=32 if name == 'float32' else 64)
    if name in INT_BOUNDS:
        bits = INT_BOUNDS[name]
        return st.integers(-2 ** bits, 2 ** bits - 1)
    size = PRIMITIVES[name][1]
    return st.integers(0, 2 ** (8 * size) - 1)


def _field(ftype):
    one = message_strategy(ftype.name) if ftype.kind == 'msg' else _scalar(ftype)
    if not ftype.array:
        return one
    if ftype.array == 'fixed':
        many = st.lists(one, min_size=ftype.length, max_size=ftype.length)
    else:
        many = st.lists(one, max_size=ftype.length or 6)
    if ftype.kind == 'prim':
        dtype = PRIMITIVES[ftype.name][2]
        return many.map(lambda values: np.array(values, dtype=dtype))
    return many


def message_strategy(typename):
    """Random valid instances of ``typename`` (our classes)."""
    cls = REG.message_class(typename)
    fields = {name: _field(ftype) for name, ftype in REG.fields(typename)}
    return st.fixed_dictionaries(fields).map(lambda kw: cls(**kw))


def to_rosbags(typename, msg):
    """The rosbags object holding the same values as our ``msg``."""
    kwargs = {}
    for name, ftype in REG.fields(typename):
        value = getattr(msg, name)
        if ftype.kind == 'msg':
            value = ([to_rosbags(ftype.name, v) for v in value] if ftype.array
                     else to_rosbags(ftype.name, value))
        kwargs[name] = value
    return REG.typestore.types[typename](**kwargs)


def same(typename, ours, theirs):
    """Field-by-field equality of our message and a rosbags one."""
    for name, ftype in REG.fields(typename):
        a, b = getattr(ours, name), getattr(theirs, name)
        if ftype.kind == 'msg':
            pairs = zip(a, b) if ftype.array else [(a, b)]
            if ftype.array and len(a) != len(b):
                return False
            if not all(same(ftype.name, x, y) for x, y in pairs):
                return False
        elif ftype.kind == 'prim' and ftype.array:
            if not np.array_equal(np.asarray(a), np.asarray(b)):
                return False
        elif a != b:
            return False
    return True


@pytest.mark.parametrize('typename', TYPES)
@SETTINGS
@given(data=st.data())
def test_random_valid_messages_round_trip_like_rosbags(typename, data):
    msg = data.draw(message_strategy(typename))
    ours = msg.serialize()
    theirs = bytes(REG.typestore.serialize_cdr(to_rosbags(typename, msg), typename))
    assert ours == theirs
    assert type(msg).deserialize(ours) == msg
    assert same(typename, msg, REG.typestore.deserialize_cdr(ours, typename))


@pytest.mark.parametrize('typename', TYPES)
@SETTINGS
@given(body=st.binary(max_size=160), header=st.sampled_from([b'\x00\x01\x00\x00', b'']))
def test_random_bytes_never_crash_the_decoder(typename, body, header):
    cls = REG.message_class(typename)
    try:
        msg = cls.deserialize(header + body)
    except (CdrError, UnicodeDecodeError) as exc:  # a clear ValueError naming the problem
        assert str(exc)
        return
    assert isinstance(msg, cls)


def test_invalid_utf8_in_a_string_is_a_cdr_error():
    ping = REG.message_class('hlwnet_msgs/msg/Ping')
    data = ping(origin='ab').serialize()
    cut = data.find(b'ab')
    with pytest.raises(CdrError):
        ping.deserialize(data[:cut] + b'\xff\xfe' + data[cut + 2:])


def _good_state(**changes):
    fields = dict(step=3, ue_id=2, n_aps=4, sinr_db=np.zeros(4), capacity_mbps=np.ones(4),
                  rate_mbps=50.0, host_ap=1)
    fields.update(changes)
    return REG.message_class('hlwnet_msgs/msg/ChannelState')(**fields)


@SETTINGS
@given(index=st.integers(0, 3), bad=st.sampled_from([math.nan, math.inf, -math.inf]),
       field=st.sampled_from(['sinr_db', 'capacity_mbps']))
def test_non_finite_values_are_rejected(index, bad, field):
    assert check_message(_good_state(), n_ues=5, n_aps=4) is None
    arr = np.zeros(4)
    arr[index] = bad
    reason = check_message(_good_state(**{field: arr}), n_ues=5, n_aps=4)
    assert reason and field in reason
    assert check_message(_good_state(rate_mbps=bad), n_ues=5, n_aps=4)


@SETTINGS
@given(size=st.integers(0, 9).filter(lambda n: n != 4))
def test_wrong_sizes_are_rejected(size):
    reason = check_message(_good_state(sinr_db=np.zeros(size)), n_ues=5, n_aps=4)
    assert reason and 'sinr_db' in reason


@SETTINGS
@given(ue=st.integers(-2 ** 31, 2 ** 31 - 1), ap=st.integers(-2 ** 31, 2 ** 31 - 1))
def test_unknown_ids_are_rejected(ue, ap):
    verdict = check_message(_good_state(ue_id=ue, host_ap=ap), n_ues=5, n_aps=4)
    assert (verdict is None) == (0 <= ue < 5 and -1 <= ap < 4)
    hosts = REG.message_class('hlwnet_msgs/msg/StepThroughput')(
        n_ues=2, throughput_mbps=np.ones(2), association=[0, ap])
    assert (check_message(hosts, n_ues=2, n_aps=4) is None) == (-1 <= ap < 4)


def test_a_bag_reader_skips_malformed_messages(tmp_path):
    from hlwnet_ros.bags import run_record
    from hlwnet_ros.bags.engine_bag import record_engine_run
    from hlwnet_ros.bags.reader import BagReader
    from hlwnet_ros.bags.writer import BagRecorder
    from hlwnet_ros.engine.run_config import RunConfig
    record_engine_run(RunConfig(policy='atcnn-lr', ues=3, duration_s=0.1, seed=1),
                      tmp_path / 'good')
    thr = REG.message_class('hlwnet_msgs/msg/StepThroughput')
    with BagReader(tmp_path / 'good') as bag, BagRecorder(tmp_path / 'bad') as rec:
        for info in bag.topics():
            rec.add_topic(info.name, info.type)
        for topic, _, log_ns, data in bag.raw_messages(order='file'):
            rec.write(topic, data, log_ns)
        nan = thr(step=99, n_ues=3, throughput_mbps=[1.0, math.nan, 1.0], association=[0, 0, 0])
        rec.write('/hlwnet/throughput', nan.serialize())
        rec.write('/hlwnet/throughput', thr(step=98, n_ues=3, throughput_mbps=[1.0],
                                            association=[0, 0, 0]).serialize())
        rec.write('/hlwnet/throughput', b'\x00\x01\x00\x00\x01')
    with BagReader(tmp_path / 'bad') as bag:
        record = run_record.from_bag(bag)
    assert record.malformed == {'/hlwnet/throughput': 3}
    assert list(record.steps) == list(range(10))
