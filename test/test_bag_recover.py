"""``hlwnet bag recover``: a bag cut off by SIGKILL is readable again up to its last chunk."""

import signal
import time

import numpy as np
import pytest
import yaml

from hlwnet_ros.bags.reader import BagReader
from hlwnet_ros.bags.recover import recover
from hlwnet_ros.bags.writer import BagRecorder
from hlwnet_ros.errors import BagError
from hlwnet_ros.middleware.msg_types import registry
from test_bag_writer import _open_with_mcap, _open_with_rosbags, start_recorder

P = 'hlwnet_msgs/msg/'


@pytest.fixture(scope='module')
def unfinished(tmp_path_factory):
    """(bytes of an unfinalised MCAP file with 600 messages in ~30 chunks, its folder)."""
    folder = tmp_path_factory.mktemp('src') / 'src'
    reg = registry()
    cs = reg.message_class(P + 'ChannelState')
    time_type = reg.message_class('builtin_interfaces/msg/Time')
    rec = BagRecorder(folder, chunk_size=4000)
    rec.add_topic('/ue_0/channel_state', P + 'ChannelState')
    for step in range(600):
        rec.write('/ue_0/channel_state', cs(
            seq=step + 1, stamp=time_type(sec=0, nanosec=step * 10 ** 6), step=step, n_aps=17,
            sinr_db=np.arange(17.0), capacity_mbps=np.full(17, step)).serialize())
    rec.flush()
    data = rec.mcap_path.read_bytes()
    rec.close()
    return data


def _damaged_bag(tmp_path, data):
    folder = tmp_path / 'cut'
    folder.mkdir()
    (folder / 'cut_0.mcap').write_bytes(data)
    return folder


def _complete_messages(data):
    """Messages the mcap library's own stream reader gets out of ``data`` before it fails."""
    import io
    from mcap.records import Message
    from mcap.stream_reader import StreamReader
    n = 0
    try:
        for record in StreamReader(io.BytesIO(data), validate_crcs=True).records:
            n += isinstance(record, Message)
    except Exception:  # noqa: BLE001 - the cut: any error ends the stream
        pass
    return n


def _seqs(folder):
    with BagReader(folder) as bag:
        return [m.seq for _, _, m in bag.messages()]


@pytest.mark.parametrize('fraction', [1.0, 0.97, 0.6, 0.31, 0.05])
def test_a_truncated_file_keeps_every_complete_chunk(tmp_path, unfinished, fraction):
    cut = unfinished[:int(len(unfinished) * fraction)]
    folder = _damaged_bag(tmp_path, cut)
    with pytest.raises(BagError, match='recover'):
        BagReader(folder)
    report = recover(folder, in_place=True)
    assert report['status'] == 'recovered'
    seqs = _seqs(folder)
    assert seqs == list(range(1, len(seqs) + 1))  # a prefix: nothing lost in between
    assert report['messages'] == len(seqs) == _complete_messages(cut)
    if fraction == 1.0:
        assert len(seqs) == 600
    info = yaml.safe_load((folder / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert info['message_count'] == len(seqs)
    assert info['topics_with_message_count'][0]['message_count'] == len(seqs) or not seqs


def test_a_corrupt_chunk_is_dropped_and_counted(tmp_path, unfinished):
    import struct
    data = bytearray(unfinished)
    pos = 8
    while True:  # walk the records to a chunk in the second half of the file
        opcode, length = struct.unpack_from('<BQ', data, pos)
        if opcode == 0x06 and pos > len(data) // 2:
            break
        pos += 9 + length
    data[pos + 9 + length - 10] ^= 0xFF  # inside its compressed records
    folder = _damaged_bag(tmp_path, bytes(data))
    report = recover(folder, in_place=True)
    assert report['chunks_corrupt'] >= 1
    assert 0 < report['messages'] < 600
    assert len(set(_seqs(folder))) == report['messages']


def test_an_intact_bag_is_left_alone_and_metadata_can_be_rebuilt(tmp_path):
    from test_bag_writer import _tiny_bag
    rec = _tiny_bag(tmp_path / 'b')
    rec.close()
    before = rec.mcap_path.read_bytes()
    assert recover(tmp_path / 'b')['status'] == 'intact'
    assert not (tmp_path / 'b_recovered').exists()
    (tmp_path / 'b' / 'metadata.yaml').unlink()
    report = recover(tmp_path / 'b', in_place=True)
    assert report['status'] == 'metadata_rebuilt' and report['messages'] == 10
    assert rec.mcap_path.read_bytes() == before
    assert recover(tmp_path / 'b', force=True, in_place=True)['status'] == 'recovered'
    with BagReader(tmp_path / 'b') as bag:
        assert bag.message_count == 10


def test_not_an_mcap_file_is_a_bag_error(tmp_path):
    folder = tmp_path / 'junk'
    folder.mkdir()
    (folder / 'junk_0.mcap').write_bytes(b'hello world' * 10)
    with pytest.raises(BagError, match='magic'):
        recover(folder)
    with pytest.raises(BagError, match='no bag'):
        recover(tmp_path / 'missing')


def test_sigkill_then_recover_gives_a_valid_bag(tmp_path):
    proc = start_recorder(tmp_path / 'run')
    time.sleep(1.5)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL
    with pytest.raises(BagError, match='not finalised'):
        BagReader(tmp_path / 'run')
    report = recover(tmp_path / 'run', in_place=True)
    assert report['status'] == 'recovered' and report['messages'] > 0
    foreign = _open_with_rosbags(tmp_path / 'run')
    header, summary, decoded, _ = _open_with_mcap(tmp_path / 'run' / 'run_0.mcap')
    assert len(foreign) == len(decoded) == summary.statistics.message_count == \
        report['messages']
    steps = sorted({m.step for t, _, m in foreign if t == '/hlwnet/throughput'})
    assert steps == list(range(len(steps))) and len(steps) >= 1
    done = [m for t, _, m in foreign if t == '/hlwnet/step_done']
    assert {(m.role, m.entity_id) for m in done} == {(r, e) for r in (1, 2) for e in range(20)}


def test_cli_recover_reports_what_it_kept(tmp_path, unfinished, capsys):
    from hlwnet_ros.cli.main import main
    folder = _damaged_bag(tmp_path, unfinished[:len(unfinished) // 2])
    assert main(['bag', 'recover', str(folder)]) == 0
    out = capsys.readouterr().out
    assert 'recovered' in out and 'chunks kept' in out
    assert main(['bag', 'recover', str(tmp_path / 'nothing')]) == 2
