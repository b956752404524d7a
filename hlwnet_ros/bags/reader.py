"""Read a finalised bag: its topics, types, counts, and its messages raw or decoded.

Messages are decoded with the project's own CDR codecs (the registry's classes, numpy
arrays for primitive arrays), which is many times faster than a generic decoder; a type
the registry does not know falls back to the ``mcap_ros2`` decoder built from the bag's
own schema.
"""

from dataclasses import dataclass

from hlwnet_ros.bags import integrity, layout, metadata, schemas
from hlwnet_ros.errors import BagError, CorruptBagError


def corrupt_error(mcap_path, folder, damage) -> CorruptBagError:
    """The error of a bag whose CRCs do not hold, naming each damaged part."""
    parts = '; '.join(str(d) for d in damage[:5])
    more = f' (+{len(damage) - 5} more)' if len(damage) > 5 else ''
    return CorruptBagError(f'{mcap_path} is corrupt: {parts}{more}; `hlwnet bag recover '
                           f'{folder}` salvages the intact chunks into a new bag beside it')


def _ends_with_magic(fh) -> bool:
    """Whether the file ends with MCAP's closing magic (written last by a finished writer)."""
    from hlwnet_ros.bags.recover import MAGIC
    fh.seek(0, 2)
    if fh.tell() < 2 * len(MAGIC):
        return False
    fh.seek(-len(MAGIC), 2)
    found = fh.read(len(MAGIC)) == MAGIC
    fh.seek(0)
    return found


@dataclass(frozen=True)
class TopicInfo:
    """One recorded topic."""

    name: str
    type: str
    """Message type as recorded (``pkg/msg/Name``)."""
    count: int
    """Messages on the topic."""
    qos_profiles: tuple
    """rosbag2 offered-QoS profiles (dicts)."""
    type_hash: str


class BagReader:
    """An open bag (folder or ``.mcap`` file); use as a context manager.

    The file's CRCs are checked on open (:mod:`.integrity`).

    Raises:
        CorruptBagError: a CRC does not match (the damaged chunk is named).
        BagError: no bag there, or the MCAP file has no summary (not finalised: run
            ``hlwnet bag recover``).
    """

    def __init__(self, path, registry=None):
        from mcap.exceptions import McapError
        from mcap.reader import make_reader
        self.folder, self.mcap_path = layout.resolve(path)
        if registry is None:
            from hlwnet_ros.middleware.msg_types import registry as default_registry
            registry = default_registry()
        self.registry = registry
        self._file = open(self.mcap_path, 'rb')
        if not _ends_with_magic(self._file):
            self._file.close()
            raise BagError(f'{self.mcap_path} was not finalised (the recorder was killed?); '
                           f'run `hlwnet bag recover {self.folder}`')
        self.integrity = integrity.find_damage(self.mcap_path)
        """The :class:`~.integrity.Check` of the file, made on open."""
        if self.integrity.damage:
            self._file.close()
            raise corrupt_error(self.mcap_path, self.folder, self.integrity.damage)
        try:
            self._reader = make_reader(self._file)
            self.header = self._reader.get_header()
            self.summary = self._reader.get_summary()
        except (McapError, ValueError, EOFError, OSError) as exc:
            self._file.close()
            raise BagError(f'{self.mcap_path} is not a readable MCAP file ({exc}); try '
                           f'`hlwnet bag recover {self.folder}`') from None
        if self.summary is None or self.summary.statistics is None:
            self._file.close()
            raise BagError(f'{self.mcap_path} was not finalised (the recorder was killed?); '
                           f'run `hlwnet bag recover {self.folder}`')
        self._decoders = {}
        self._topics = None

    def close(self) -> None:
        """Close the file."""
        self._file.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    # --- description ------------------------------------------------------------------
    @property
    def message_count(self) -> int:
        """Messages in the bag."""
        return self.summary.statistics.message_count

    @property
    def start_ns(self) -> int:
        """First log time, ns."""
        return self.summary.statistics.message_start_time

    @property
    def end_ns(self) -> int:
        """Last log time, ns."""
        return self.summary.statistics.message_end_time

    def topics(self):
        """``[TopicInfo]`` sorted by topic name."""
        if self._topics is None:
            self._topics = self._read_topics()
        return list(self._topics)

    def _read_topics(self):
        stats = self.summary.statistics.channel_message_counts
        out = []
        for cid, ch in self.summary.channels.items():
            schema = self.summary.schemas.get(ch.schema_id)
            out.append(TopicInfo(
                name=ch.topic, type=schema.name if schema else '', count=stats.get(cid, 0),
                qos_profiles=tuple(metadata.parse_profiles(
                    ch.metadata.get('offered_qos_profiles', ''))),
                type_hash=ch.metadata.get('topic_type_hash', '')))
        return sorted(out, key=lambda t: t.name)

    def topic_types(self) -> dict:
        """``{topic: type}``."""
        return {t.name: t.type for t in self.topics()}

    def stored_metadata(self):
        """The ``rosbag2`` metadata record's document (None when absent)."""
        import yaml
        for record in self._reader.iter_metadata():
            if record.name == metadata.MCAP_RECORD:
                text = record.metadata.get('serialized_metadata', '')
                try:
                    return yaml.safe_load(text)
                except yaml.YAMLError:
                    return None
        return None

    # --- messages -----------------------------------------------------------------------
    def raw_messages(self, topics=None, order='log_time'):
        """``(topic, type, log time ns, bytes)`` of every message (of ``topics``).

        Args:
            topics: topic names to keep (default all).
            order: ``'log_time'`` (stable: ties keep file order) or ``'file'``.
        """
        wanted = None if topics is None else set(topics)
        types = self.topic_types()
        it = self._reader.iter_messages(topics=None if wanted is None else list(wanted),
                                        log_time_order=False)
        rows = ((ch.topic, types.get(ch.topic, ''), msg.log_time, msg.data)
                for _, ch, msg in self._checked(it))
        if order == 'file':
            yield from rows
            return
        if order != 'log_time':
            raise ValueError(f"order must be 'log_time' or 'file', got {order!r}")
        yield from sorted(rows, key=lambda row: row[2])

    def _checked(self, it):
        """``it``, with a failure of the file under it (changed since the open) a BagError."""
        try:
            yield from it
        except Exception as exc:  # noqa: BLE001 - only the mcap reader runs in here
            raise CorruptBagError(f'{self.mcap_path} could not be read ({type(exc).__name__}: '
                                  f'{exc}); check it with `hlwnet bag info --verify '
                                  f'{self.folder}`') from None

    def decode(self, typename, data):
        """Decode ``data`` of bag type ``typename`` (registry class or mcap_ros2 object)."""
        decoder = self._decoders.get(typename)
        if decoder is None:
            decoder = self._decoders[typename] = self._make_decoder(typename)
        return decoder(data)

    def _make_decoder(self, typename):
        real = schemas.real_type(self.registry, typename)
        if real in self.registry.typestore.fielddefs:
            return self.registry.message_class(real).deserialize
        from mcap_ros2.decoder import DecoderFactory
        schema = next((s for s in self.summary.schemas.values() if s.name == typename), None)
        decoder = DecoderFactory().decoder_for('cdr', schema)
        if decoder is None:
            raise BagError(f'cannot decode type {typename!r}: no ros2msg schema in the bag')
        return decoder

    def messages(self, topics=None, order='log_time'):
        """``(topic, log time ns, message)`` decoded (see :meth:`raw_messages`)."""
        for topic, typename, log_ns, data in self.raw_messages(topics, order):
            yield topic, log_ns, self.decode(typename, data)
