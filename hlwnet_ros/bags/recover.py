"""``hlwnet bag recover``: make a bag readable again after its recorder was killed.

A recorder killed by SIGKILL leaves an MCAP file without summary section, indexes or
footer, possibly cut in the middle of a record, and a ``metadata.yaml`` with stale counts.
Recovery reads the records in file order (the ``mcap`` library's record classes and chunk
decoder), keeps every schema, channel, metadata record and message of every *complete*
chunk whose CRC holds, stops at the first truncated record, and rewrites the file with
the ``mcap`` writer: fresh chunks, message indexes, statistics and summary. Then it
regenerates ``metadata.yaml`` (and the ``rosbag2`` metadata record) from what was kept.
No ``mcap`` CLI is needed (``mcap recover`` does the same for the file alone).
"""

import io
import struct
from dataclasses import dataclass, field

from hlwnet_ros.bags import layout, metadata
from hlwnet_ros.errors import BagError

MAGIC = b'\x89MCAP0\r\n'
_RECORD_HEAD = struct.Struct('<BQ')


@dataclass
class Salvage:
    """What a sequential read of a (possibly truncated) MCAP file found."""

    profile: str = 'ros2'
    schemas: dict = field(default_factory=dict)
    channels: dict = field(default_factory=dict)
    messages: list = field(default_factory=list)
    metadata: list = field(default_factory=list)
    attachments: list = field(default_factory=list)
    compression: str = ''
    chunks_kept: int = 0
    chunks_corrupt: int = 0
    finalised: bool = False
    """A footer was found: the file was closed properly."""
    bytes_read: int = 0
    """Bytes up to the end of the last complete record."""


def salvage(data: bytes) -> Salvage:
    """Read every complete record of the MCAP bytes ``data`` (see the module docstring)."""
    from mcap.opcode import Opcode
    if not data.startswith(MAGIC):
        raise BagError('not an MCAP file (bad magic bytes)')
    out = Salvage()
    pos = len(MAGIC)
    while pos + _RECORD_HEAD.size <= len(data):
        opcode, length = _RECORD_HEAD.unpack_from(data, pos)
        end = pos + _RECORD_HEAD.size + length
        if end > len(data):
            break  # the record was cut off by the kill
        body = data[pos + _RECORD_HEAD.size:end]
        if opcode == Opcode.FOOTER:
            out.finalised = True
            out.bytes_read = min(len(data), end + len(MAGIC))  # the closing magic
            break
        _take(out, opcode, body)
        pos = out.bytes_read = end
    return out


def _take(out, opcode, body):
    from mcap.data_stream import ReadDataStream
    from mcap.opcode import Opcode
    from mcap.records import (Attachment, Channel, Chunk, Header, Message, Metadata,
                              Schema)
    stream = ReadDataStream(io.BytesIO(body))
    if opcode == Opcode.HEADER:
        out.profile = Header.read(stream).profile
    elif opcode == Opcode.SCHEMA:
        _keep(out, Schema.read(stream))
    elif opcode == Opcode.CHANNEL:
        _keep(out, Channel.read(stream))
    elif opcode == Opcode.MESSAGE:
        out.messages.append(Message.read(stream, len(body)))
    elif opcode == Opcode.CHUNK:
        _take_chunk(out, Chunk.read(stream))
    elif opcode == Opcode.METADATA:
        record = Metadata.read(stream)
        if record.name != metadata.MCAP_RECORD:  # regenerated below
            out.metadata.append(record)
    elif opcode == Opcode.ATTACHMENT:
        out.attachments.append(Attachment.read(stream))


def _take_chunk(out, chunk):
    from mcap.records import Message
    from mcap.stream_reader import breakup_chunk
    try:
        records = breakup_chunk(chunk, validate_crc=True)
    except Exception:  # noqa: BLE001 - bad CRC or undecompressible: drop the chunk
        out.chunks_corrupt += 1
        return
    out.chunks_kept += 1
    out.compression = out.compression or chunk.compression
    for record in records:
        if isinstance(record, Message):
            out.messages.append(record)
        else:
            _keep(out, record)


def _keep(out, record):
    from mcap.records import Schema
    table = out.schemas if isinstance(record, Schema) else out.channels
    table.setdefault(record.id, record)


def recover(path, force=False) -> dict:
    """Recover the bag at ``path`` in place; returns a report dict.

    Args:
        path: the bag folder (or its ``.mcap`` file).
        force: rewrite the MCAP file even when it was finalised.

    Returns:
        ``{'status': 'intact' | 'metadata_rebuilt' | 'recovered', 'messages', 'topics',
        'chunks_kept', 'chunks_corrupt', 'bytes_dropped', 'orphan_messages'}``.
    """
    folder, mcap_path = layout.resolve(path)
    data = mcap_path.read_bytes()
    found = salvage(data)
    report = {'path': str(folder), 'file': mcap_path.name, 'messages': 0,
              'chunks_kept': found.chunks_kept, 'chunks_corrupt': found.chunks_corrupt,
              'bytes_dropped': len(data) - found.bytes_read, 'orphan_messages': 0}
    known = {m.channel_id for m in found.messages} & set(found.channels)
    kept = [m for m in found.messages if m.channel_id in known]
    report['orphan_messages'] = len(found.messages) - len(kept)
    if found.finalised and not force:
        status = 'intact' if _metadata_ok(folder) else 'metadata_rebuilt'
    else:
        _rewrite(mcap_path, found, kept)
        status = 'recovered'
    document = _document(folder, mcap_path.name, found, kept)
    if status != 'intact':
        metadata.write(folder, document)
    report['status'] = status
    report['messages'] = len(kept)
    report['topics'] = {t['topic_metadata']['name']: t['message_count']
                        for t in document[metadata.TOP_KEY]['topics_with_message_count']}
    return report


def _metadata_ok(folder) -> bool:
    try:
        metadata.read(folder)
        return True
    except BagError:
        return False


def _rewrite(mcap_path, found, messages):
    """Write ``found`` as a finalised MCAP file, replacing ``mcap_path`` atomically."""
    from mcap.writer import CompressionType, Writer
    from hlwnet_ros.bags.writer import _library
    compression = {'zstd': CompressionType.ZSTD, 'lz4': CompressionType.LZ4}.get(
        found.compression, CompressionType.ZSTD)
    tmp = mcap_path.with_name(mcap_path.name + '.recovering')
    with open(tmp, 'wb') as fh:
        writer = Writer(fh, compression=compression)
        writer.start(profile=found.profile, library=_library())
        schema_ids = {0: 0}
        for sid, schema in sorted(found.schemas.items()):
            schema_ids[sid] = writer.register_schema(schema.name, schema.encoding, schema.data)
        channel_ids = {}
        for cid, ch in sorted(found.channels.items()):
            channel_ids[cid] = writer.register_channel(
                ch.topic, ch.message_encoding, schema_ids.get(ch.schema_id, 0), ch.metadata)
        for msg in messages:
            writer.add_message(channel_ids[msg.channel_id], msg.log_time, msg.data,
                               msg.publish_time, msg.sequence)
        for att in found.attachments:
            writer.add_attachment(att.create_time, att.log_time, att.name, att.media_type,
                                  att.data)
        for record in found.metadata:
            writer.add_metadata(record.name, record.metadata)
        document = _document(mcap_path.parent, mcap_path.name, found, messages)
        writer.add_metadata(metadata.MCAP_RECORD,
                            {'serialized_metadata': metadata.dump(document)})
        writer.finish()
    tmp.replace(mcap_path)


def _document(folder, file_name, found, messages):
    """The metadata document of the salvaged channels and messages."""
    counts = {ch.topic: 0 for ch in found.channels.values()}
    for msg in messages:
        counts[found.channels[msg.channel_id].topic] += 1
    topics = []
    for _, ch in sorted(found.channels.items()):
        schema = found.schemas.get(ch.schema_id)
        topics.append({'name': ch.topic, 'type': schema.name if schema else '',
                       'offered_qos_profiles': metadata.parse_profiles(
                           ch.metadata.get('offered_qos_profiles', '')),
                       'type_description_hash': ch.metadata.get('topic_type_hash', '')})
    times = [m.log_time for m in messages]
    try:
        custom = metadata.read(folder).get('custom_data') or {}
    except BagError:
        custom = {}
    return metadata.build(file_name=file_name, topics=topics, counts=counts,
                          start_ns=min(times, default=0), end_ns=max(times, default=0),
                          custom_data=custom)
