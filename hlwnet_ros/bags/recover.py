"""``hlwnet bag recover``: salvage what is intact of a killed recorder's or a corrupt bag.

A recorder killed by SIGKILL leaves an MCAP file without summary section, indexes or
footer, possibly cut in the middle of a record, and a ``metadata.yaml`` with stale counts;
a bag damaged on disk has chunks whose CRC fails (:mod:`.integrity`). Recovery reads the
records in file order (the ``mcap`` library's record classes and chunk decoder), keeps
every schema, channel, metadata record and message of every *complete* chunk whose CRC
holds (and the summary section's schemas and channels where its CRC holds), stops at the
first truncated record, and writes a new file with the ``mcap`` writer: fresh chunks,
message indexes, statistics, summary and every CRC. Then it regenerates ``metadata.yaml``
(and the ``rosbag2`` metadata record) from what was kept; a garbage ``metadata.yaml``
gives up only its ``custom_data``, which the MCAP file's own copy replaces. The salvaged
bag goes into a new folder beside the original (``<bag>_recovered``) unless ``in_place``;
nothing outside the bag folder is read, whatever ``metadata.yaml`` lists. No ``mcap`` CLI
is needed (``mcap recover`` does the same for the file alone).
"""

import io
import shutil
import struct
from dataclasses import dataclass, field

from hlwnet_ros.bags import layout, metadata
from hlwnet_ros.errors import BagError, ConfigError
from hlwnet_ros.output_folder import claim_run_folder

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
    records_corrupt: int = 0
    """Records outside the chunks that did not parse (altered bytes)."""
    stored_metadata: dict = field(default_factory=dict)
    """The ``rosbag2`` record's document (its ``custom_data`` outlives a garbage yaml)."""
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
        if opcode == Opcode.DATA_END:
            # the summary section repeats what the chunks hold; its copy is taken only
            # where its CRC holds (an altered schema there must not replace the real one)
            out.bytes_read = len(data)
            out.finalised = _take_summary(out, data)
            break
        try:
            _take(out, opcode, body)
        except Exception:  # noqa: BLE001 - an altered record that does not parse
            out.records_corrupt += 1
        pos = out.bytes_read = end
    return out


def _take_summary(out, data) -> bool:
    """Schemas and channels of an intact summary section; whether the file was finalised."""
    from mcap.opcode import Opcode
    from hlwnet_ros.bags import integrity
    check = integrity.check_bytes(data)
    if any(d.part == 'file' or d.part == 'footer' for d in check.damage):
        return False
    if check.summary_crc != 'ok':
        return True
    start = integrity._FOOTER.unpack_from(data, len(data) - len(MAGIC)
                                          - integrity._FOOTER.size)[2]
    pos = start
    while pos + _RECORD_HEAD.size <= len(data) - len(MAGIC):
        opcode, length = _RECORD_HEAD.unpack_from(data, pos)
        if opcode == Opcode.FOOTER:
            break
        if opcode in (Opcode.SCHEMA, Opcode.CHANNEL):
            _take(out, opcode, data[pos + _RECORD_HEAD.size:pos + _RECORD_HEAD.size + length])
        pos += _RECORD_HEAD.size + length
    return True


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
        else:
            out.stored_metadata = _stored_document(record)
    elif opcode == Opcode.ATTACHMENT:
        out.attachments.append(Attachment.read(stream))


def _stored_document(record) -> dict:
    import yaml
    try:
        doc = metadata.load_yaml(record.metadata.get('serialized_metadata', ''))[
            metadata.TOP_KEY]
    except (yaml.YAMLError, TypeError, KeyError):
        return {}
    return doc if isinstance(doc, dict) else {}


def _take_chunk(out, chunk):
    from mcap.records import Message, Metadata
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
        elif isinstance(record, Metadata) and record.name == metadata.MCAP_RECORD:
            out.stored_metadata = _stored_document(record)
        elif isinstance(record, Metadata):
            out.metadata.append(record)
        else:
            _keep(out, record)


def _keep(out, record):
    from mcap.records import Channel, Schema
    if isinstance(record, (Schema, Channel)):
        table = out.schemas if isinstance(record, Schema) else out.channels
        table.setdefault(record.id, record)


def recover(path, out=None, in_place=False, overwrite=False, force=False) -> dict:
    """Salvage the bag at ``path`` into a new bag beside it (or in place); returns a report.

    Only the bag folder's own files are read: a ``metadata.yaml`` naming a file elsewhere
    is ignored and rebuilt. The original is left untouched unless ``in_place``.

    Args:
        path: the bag folder (or its ``.mcap`` file).
        out: the folder of the salvaged bag (default ``<bag>_recovered`` beside it); a
            new or empty folder, or a previous salvage with ``overwrite``.
        in_place: rewrite the original bag instead.
        overwrite: replace a previous bag in ``out``.
        force: rewrite the MCAP file even when it was intact.

    Returns:
        ``{'status': 'intact' | 'metadata_rebuilt' | 'recovered', 'path', 'output',
        'messages', 'topics', 'chunks_kept', 'chunks_corrupt', 'records_corrupt',
        'damage', 'bytes_dropped', 'orphan_messages'}``.

    Raises:
        BagError: no bag at ``path``, or not an MCAP file.
        ConfigError: ``out`` is not a new or empty folder (or ``in_place`` with ``out``).
    """
    from hlwnet_ros.bags import integrity
    if in_place and out is not None:
        raise ConfigError('bag recover: --in-place and --out exclude each other')
    folder, mcap_path = layout.resolve(path, trust_metadata=False)
    data = mcap_path.read_bytes()
    found = salvage(data)
    damage = integrity.check_bytes(data, every_chunk=True).damage if found.finalised else []
    report = {'path': str(folder), 'file': mcap_path.name, 'messages': 0,
              'chunks_kept': found.chunks_kept, 'chunks_corrupt': found.chunks_corrupt,
              'records_corrupt': found.records_corrupt, 'damage': [str(d) for d in damage],
              'bytes_dropped': len(data) - found.bytes_read, 'orphan_messages': 0,
              'output': None}
    known = {m.channel_id for m in found.messages} & set(found.channels)
    kept = [m for m in found.messages if m.channel_id in known]
    report['orphan_messages'] = len(found.messages) - len(kept)
    report['messages'] = len(kept)
    intact = found.finalised and not damage and not found.records_corrupt
    if intact and not force and _metadata_ok(folder, mcap_path):
        report['status'] = 'intact'
        report['topics'] = _document(folder, mcap_path.name, found, kept)[
            metadata.TOP_KEY]['topics_with_message_count']
        report['topics'] = {t['topic_metadata']['name']: t['message_count']
                            for t in report['topics']}
        return report
    if in_place:
        target_folder, target = folder, mcap_path
    else:
        target_folder = claim_run_folder(out or folder.with_name(folder.name + '_recovered'),
                                         flag='--out', overwrite=overwrite)
        target = target_folder / layout.mcap_name(target_folder)
        _copy_run_files(folder, target_folder)
    if intact and not force:
        if target != mcap_path:
            shutil.copyfile(mcap_path, target)
        status = 'metadata_rebuilt'
    else:
        _rewrite(target, found, kept, folder)
        status = 'recovered'
    document = _document(folder, target.name, found, kept)
    metadata.write(target_folder, document)
    report['status'] = status
    report['output'] = str(target_folder)
    report['topics'] = {t['topic_metadata']['name']: t['message_count']
                        for t in document[metadata.TOP_KEY]['topics_with_message_count']}
    return report


def _copy_run_files(folder, target_folder):
    """The run's files beside the bag (summary.json, params.yaml, ...), not the bag's own."""
    for entry in sorted(folder.iterdir()):
        if entry.is_file() and not entry.is_symlink() and \
                entry.name != metadata.METADATA_FILE and '.mcap' not in entry.name:
            shutil.copyfile(entry, target_folder / entry.name)


def _metadata_ok(folder, mcap_path) -> bool:
    """``metadata.yaml`` is readable and lists exactly this file."""
    try:
        info = metadata.read(folder)
    except BagError:
        return False
    return info.get('relative_file_paths') == [mcap_path.name]


def _rewrite(mcap_path, found, messages, source_folder):
    """Write ``found`` as a finalised MCAP file, replacing ``mcap_path`` atomically."""
    from hlwnet_ros.bags.writer import _library, mcap_writer
    compression = found.compression if found.compression in ('zstd', 'lz4') else 'zstd'
    tmp = mcap_path.with_name(mcap_path.name + '.recovering')
    with open(tmp, 'wb') as fh:
        writer = mcap_writer(fh, compression)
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
        document = _document(source_folder, mcap_path.name, found, messages)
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
        custom = metadata.read(folder).get('custom_data')
    except BagError:
        custom = None
    if not isinstance(custom, dict):  # garbage metadata.yaml: the MCAP's own copy
        custom = found.stored_metadata.get('custom_data')
    custom = {str(k): str(v) for k, v in custom.items()} if isinstance(custom, dict) else {}
    return metadata.build(file_name=file_name, topics=topics, counts=counts,
                          start_ns=min(times, default=0), end_ns=max(times, default=0),
                          custom_data=custom)
