"""Corrupt bags: every damage is detected and named, and ``bag recover`` salvages the rest.

The fixtures are made from a small engine-recorded bag (a dozen chunks): one bit flipped inside
a chunk (zstd, where decompression may fail, and uncompressed, where only the CRC can
tell), in the first chunk's ``/hlwnet/topology`` message, ten bytes of the summary
section's schema and channel records, a garbage ``metadata.yaml``, and a ``metadata.yaml``
that points ``bag recover`` at a bag outside its folder.
"""

import hashlib
import io
import shutil
import struct

import pytest
import yaml

from hlwnet_ros.bags import integrity
from hlwnet_ros.bags.engine_bag import record_engine_run
from hlwnet_ros.bags.reader import BagReader
from hlwnet_ros.cli.main import main
from hlwnet_ros.engine.run_config import RunConfig
from hlwnet_ros.errors import CorruptBagError

CFG = RunConfig(policy='atcnn', interval_s=0.1, ues=3, duration_s=0.3, seed=0, speed_mps=5.0)
TOPOLOGY = '/hlwnet/topology'


@pytest.fixture(scope='module')
def originals(tmp_path_factory):
    """``{compression: bag folder}`` of the same engine run, a dozen chunks each."""
    root = tmp_path_factory.mktemp('intact')
    return {comp: _record(root / comp, comp) for comp in ('zstd', 'none')}


def _record(folder, compression):
    record_engine_run(CFG, folder, chunk_size=8000, compression=compression,
                      custom_data={'hlwnet_run': 'seed=0'})
    return folder


def _copy(src, dst):
    shutil.copytree(src, dst)
    mcap = dst / f'{dst.name}_0.mcap'
    (dst / f'{src.name}_0.mcap').rename(mcap)
    meta = (dst / 'metadata.yaml').read_text().replace(f'{src.name}_0.mcap', mcap.name)
    (dst / 'metadata.yaml').write_text(meta)
    return dst, mcap


def _chunks(data):
    """``[(offset of the chunk record, its end, [(topic, log time, bytes)])]`` in file order."""
    from mcap.data_stream import ReadDataStream
    from mcap.records import Channel, Chunk, Message
    from mcap.stream_reader import breakup_chunk
    out, topics, pos = [], {}, 8
    while True:
        opcode, length = struct.unpack_from('<BQ', data, pos)
        end = pos + 9 + length
        if opcode == 0x0F:  # DataEnd
            return out
        if opcode == 0x06:
            msgs = []
            for inner in breakup_chunk(Chunk.read(ReadDataStream(io.BytesIO(data[pos + 9:end])))):
                if isinstance(inner, Channel):
                    topics[inner.id] = inner.topic
                elif isinstance(inner, Message):
                    msgs.append((topics[inner.channel_id], inner.log_time, bytes(inner.data)))
            out.append((pos, end, msgs))
        pos = end


def _messages(folder):
    with BagReader(folder) as bag:
        return sorted((t, ns, bytes(d)) for t, _, ns, d in bag.raw_messages())


def _md5s(folder):
    return {p.name: hashlib.md5(p.read_bytes()).hexdigest() for p in sorted(folder.iterdir())
            if p.is_file()}


def _assert_named_by_every_command(folder, capsys, part):
    """``bag info`` (with and without --verify), ``replay --check`` and ``plot``: rc 1."""
    for argv in (['bag', 'info', str(folder)], ['bag', 'info', '--verify', str(folder)],
                 ['replay', '--check', str(folder)],
                 ['plot', str(folder), '--out', str(folder.parent / 'pics'), '--no-gif']):
        assert main(argv) == 1, argv
        err = capsys.readouterr().err
        assert part in err and 'is corrupt' in err and 'Traceback' not in err, (argv, err)
        assert 'hlwnet bag recover' in err


@pytest.mark.parametrize('compression, where', [
    ('zstd', 'first'), ('zstd', 'middle'), ('zstd', 'last'), ('none', 'middle')])
def test_a_bit_flipped_in_a_chunk_is_named_and_the_rest_salvaged(
        tmp_path, originals, capsys, compression, where):
    folder, mcap = _copy(originals[compression], tmp_path / 'bag')
    data = bytearray(mcap.read_bytes())
    chunks = _chunks(bytes(data))
    assert len(chunks) >= 10
    which = {'first': 0, 'middle': len(chunks) // 2, 'last': len(chunks) - 1}[where]
    start, end, lost = chunks[which]
    data[(start + end) // 2] ^= 0x10
    mcap.write_bytes(bytes(data))
    before = _md5s(folder)
    part = f'chunk {which + 1} of {len(chunks)} (bytes {start}-{end})'
    _assert_named_by_every_command(folder, capsys, part)

    assert main(['bag', 'recover', str(folder)]) == 0
    assert f'damaged: {part}' in capsys.readouterr().out
    assert _md5s(folder) == before  # the original is untouched
    salvaged = _messages(tmp_path / 'bag_recovered')
    expected = sorted(m for i, (_, _, msgs) in enumerate(chunks) if i != which for m in msgs)
    assert salvaged == expected and len(lost) > 0
    # intact now; its copied summary.json still counts what the dropped chunk held
    assert main(['bag', 'info', '--verify', str(tmp_path / 'bag_recovered')]) == 1
    out = capsys.readouterr().out
    assert 'verified: data section CRC ok, summary CRC ok' in out and 'counts DIFFER' in out
    assert f'total: bag {len(expected)}, summary {len(expected) + len(lost)}' in out


def test_an_altered_topology_is_detected(tmp_path, originals, capsys):
    """One bit of the latched topology (first chunk, uncompressed): decodes, but is caught."""
    from mcap.reader import make_reader
    folder, mcap = _copy(originals['none'], tmp_path / 'bag')
    data = bytearray(mcap.read_bytes())
    good = next(d for t, _, d in _chunks(bytes(data))[0][2] if t == TOPOLOGY)
    at = data.index(good)
    data[at + len(good) - 3] ^= 0x01  # in the topology's last field
    mcap.write_bytes(bytes(data))
    with open(mcap, 'rb') as fh:  # the mcap library, CRCs unchecked, reads the altered value
        altered = [m.data for _, ch, m in make_reader(fh).iter_messages(topics=[TOPOLOGY])]
    assert altered and altered[0] != good
    part = f'chunk 1 of {len(_chunks(bytes(data)))} '
    with pytest.raises(CorruptBagError, match=part):
        BagReader(folder)
    _assert_named_by_every_command(folder, capsys, part)


@pytest.mark.parametrize('needle', [b'hlwnet_msgs/msg/ChannelState', b'offered_qos_profiles'])
def test_ten_bytes_in_the_schema_or_channel_records(tmp_path, originals, capsys, needle):
    folder, mcap = _copy(originals['zstd'], tmp_path / 'bag')
    intact = _messages(folder)
    data = bytearray(mcap.read_bytes())
    summary_start = struct.unpack_from('<Q', data, len(data) - 8 - 29 + 9)[0]
    at = data.index(needle, summary_start) + 4
    data[at:at + 10] = bytes(b ^ 0xA5 for b in data[at:at + 10])
    mcap.write_bytes(bytes(data))
    _assert_named_by_every_command(folder, capsys, 'summary section')
    assert main(['bag', 'recover', str(folder)]) == 0
    out = capsys.readouterr().out
    assert f'{len(_chunks(bytes(data)))} chunks kept, 0 corrupt' in out
    assert _messages(tmp_path / 'bag_recovered') == intact  # the chunks' copies were used
    with BagReader(tmp_path / 'bag_recovered') as bag, BagReader(originals['zstd']) as ref:
        assert bag.topics() == ref.topics()


def test_garbage_metadata_yaml(tmp_path, originals, capsys):
    """The MCAP file is intact: read it; ``--verify`` flags the yaml; recover rebuilds it."""
    folder, mcap = _copy(originals['zstd'], tmp_path / 'bag')
    good = yaml.safe_load((folder / 'metadata.yaml').read_text())
    (folder / 'metadata.yaml').write_bytes(bytes(range(256)) * 8)
    assert main(['bag', 'info', str(folder)]) == 0
    assert 'metadata.yaml:     unreadable' in capsys.readouterr().out
    assert main(['bag', 'info', '--verify', str(folder)]) == 1
    assert main(['replay', '--check', str(folder)]) == 0
    assert 'Traceback' not in capsys.readouterr().err
    before = _md5s(folder)
    assert main(['bag', 'recover', str(folder)]) == 0
    assert 'metadata.yaml rebuilt' in capsys.readouterr().out
    assert _md5s(folder) == before
    rebuilt = yaml.safe_load((tmp_path / 'bag_recovered' / 'metadata.yaml').read_text())
    want, got = (d['rosbag2_bagfile_information'] for d in (good, rebuilt))
    assert got['custom_data'] == want['custom_data'] and want['custom_data']
    assert got['topics_with_message_count'] == want['topics_with_message_count']
    assert got['relative_file_paths'] == ['bag_recovered_0.mcap']
    assert main(['bag', 'info', '--verify', str(tmp_path / 'bag_recovered')]) == 0


def test_recover_never_touches_a_bag_outside_its_folder(tmp_path, originals, capsys):
    victim, victim_mcap = _copy(originals['zstd'], tmp_path / 'victim')
    evil, evil_mcap = _copy(originals['zstd'], tmp_path / 'evil')
    data = evil_mcap.read_bytes()
    chunks = _chunks(data)
    evil_mcap.write_bytes(data[:chunks[len(chunks) // 2][1] + 5])  # cut: to be rewritten
    meta = (evil / 'metadata.yaml').read_text().replace('evil_0.mcap',
                                                        '../victim/victim_0.mcap')
    (evil / 'metadata.yaml').write_text(meta)
    before = _md5s(victim)
    with pytest.raises(CorruptBagError, match='outside the bag folder'):
        BagReader(evil)
    assert main(['replay', '--check', str(evil)]) == 1
    assert 'lists ../victim/victim_0.mcap, outside' in capsys.readouterr().err
    for argv in (['bag', 'recover', str(evil)], ['bag', 'recover', str(evil), '--in-place'],
                 ['bag', 'recover', str(evil), '--in-place', '--force']):
        assert main(argv) == 0, argv
    assert _md5s(victim) == before
    with BagReader(evil) as bag:  # its own file, salvaged in place
        assert bag.mcap_path == evil_mcap and 0 < bag.message_count < len(_messages(victim))
    evil_mcap.unlink()
    assert main(['bag', 'recover', str(evil), '--in-place', '--force']) == 2
    assert 'no .mcap file' in capsys.readouterr().err and _md5s(victim) == before


def test_recover_output_folder_is_checked(tmp_path, originals, capsys):
    folder, mcap = _copy(originals['zstd'], tmp_path / 'bag')
    data = mcap.read_bytes()
    mcap.write_bytes(data[:_chunks(data)[3][1]])
    assert main(['bag', 'recover', str(folder)]) == 0
    first = _md5s(tmp_path / 'bag_recovered')
    assert main(['bag', 'recover', str(folder)]) == 2  # a previous salvage is not replaced
    assert 'is not empty' in capsys.readouterr().err
    assert _md5s(tmp_path / 'bag_recovered') == first
    assert main(['bag', 'recover', str(folder), '--overwrite']) == 0
    assert main(['bag', 'recover', str(folder), '--in-place', '--out', 'x']) == 2


def test_intact_bags_pass_every_check(originals):
    for folder in originals.values():
        check = integrity.find_damage(next(folder.glob('*.mcap')), every_chunk=True)
        chunks = len(_chunks(next(folder.glob('*.mcap')).read_bytes()))
        assert (check.damage, check.chunks, check.data_crc, check.summary_crc) == \
            ([], chunks, 'ok', 'ok')
