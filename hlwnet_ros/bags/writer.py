"""``BagRecorder``: write CDR messages into a rosbag2-format MCAP bag, safely and cheaply.

What the recorder node calls::

    rec = BagRecorder('bags/run1')                       # registry(): hlwnet_msgs + Jazzy
    rec.add_topic('/hlwnet/throughput', 'hlwnet_msgs/msg/StepThroughput', RELIABLE(10))
    events = rec.add_service('/ap_3/admit_handover', 'hlwnet_msgs/srv/AdmitHandover')
    ...
    rec.write('/hlwnet/throughput', cdr_bytes)           # raw subscription callback
    rec.write(events, event_cdr_bytes)                   # /ap_3/admit_handover/_service_event
    ...
    rec.close(summary)                                   # summary.json gets the counts

The file follows rosbag2's MCAP plugin: profile ``ros2``, one ``ros2msg`` schema per type
with its complete definition, channels with ``cdr`` encoding and the ``offered_qos_profiles``
and ``topic_type_hash`` metadata, a ``rosbag2`` metadata record, chunked (zstd by default),
with message indexes and a summary section. Log time is simulation time: the message's own
``stamp`` (``clock`` for ``/clock``), else the latest stamp seen.

Safety: :meth:`BagRecorder.write` only appends to a list, so a ``KeyboardInterrupt`` (SIGINT,
or SIGTERM turned into one) cannot leave half a record behind; the batches are moved into
MCAP chunks with SIGINT/SIGTERM held back, and a chunk is written to the file at least every
``flush_interval_s``. So SIGINT followed by :meth:`~BagRecorder.close` (or interpreter exit)
gives a finalised bag, and SIGKILL loses at most the last interval: ``hlwnet bag recover``
rebuilds the rest (:mod:`.recover`).
"""

import atexit
import json
import signal
import threading
import time
import weakref
from pathlib import Path

from hlwnet_ros.bags import layout, metadata, schemas
from hlwnet_ros.bags.cdr_peek import Peeker
from hlwnet_ros.bags.loss import SeqTracker
from hlwnet_ros.errors import BagError, ConfigError

PROFILE = 'ros2'
"""MCAP header profile of rosbag2 bags."""

CHUNK_SIZE = 1024 * 1024
"""Uncompressed bytes per MCAP chunk (rosbag2's MCAP default is 768 KiB; mcap's 1 MiB)."""

BATCH = 64
"""Messages buffered before they are moved into the MCAP chunk. Moving costs ~45 us a
message (the mcap writer), so small batches: a composed realtime graph shares its one loop
with the recorder, and moving 2,048 at once held that loop for ~100 ms."""

FLUSH_INTERVAL_S = 1.0
"""Longest wall time between two chunks written to disk (bounds what SIGKILL loses)."""

COMPRESSIONS = ('zstd', 'lz4', 'none')

_HELD_SIGNALS = {signal.SIGINT, signal.SIGTERM}


def _library():
    import hlwnet_ros
    from mcap.writer import LIBRARY_IDENTIFIER
    return f'hlwnet_ros-{hlwnet_ros.__version__}; {LIBRARY_IDENTIFIER}'


class _Topic:
    __slots__ = ('channel_id', 'typename', 'peeker', 'entry')

    def __init__(self, channel_id, typename, peeker, entry):
        self.channel_id, self.typename, self.peeker, self.entry = (channel_id, typename,
                                                                   peeker, entry)


class BagRecorder:
    """A rosbag2 bag being written (see the module docstring).

    Args:
        path: the bag folder to create (``bags/NAME``); must not hold a bag already.
        registry: the type registry (default: the process-wide one).
        compression: chunk compression, ``zstd`` (default), ``lz4`` or ``none``.
        chunk_size: uncompressed bytes per chunk.
        flush_interval_s: longest wall time between chunks written to disk.
        overwrite: replace an existing bag at ``path``.
        custom_data: ``{str: str}`` for rosbag2's ``custom_data`` (e.g. the run config).

    Raises:
        ConfigError: a bad path or option.
    """

    def __init__(self, path, registry=None, *, compression='zstd', chunk_size=CHUNK_SIZE,
                 flush_interval_s=FLUSH_INTERVAL_S, overwrite=False, custom_data=None):
        if compression not in COMPRESSIONS:
            raise ConfigError(f'bag compression must be one of {", ".join(COMPRESSIONS)}; '
                              f'got {compression!r}')
        if not flush_interval_s > 0:
            raise ConfigError(f'flush_interval_s must be > 0; got {flush_interval_s!r}')
        if registry is None:
            from hlwnet_ros.middleware.msg_types import registry as default_registry
            registry = default_registry()
        self.registry = registry
        self.folder = layout.prepare_folder(path, overwrite)
        self.mcap_path = self.folder / layout.mcap_name(self.folder)
        self.custom_data = {str(k): str(v) for k, v in (custom_data or {}).items()}
        self.compression = compression
        self.flush_interval_s = float(flush_interval_s)
        self.loss = SeqTracker(registry)
        """Sequence-gap accounting of everything written (:class:`~.loss.SeqTracker`)."""
        self._file = open(self.mcap_path, 'wb')
        self._writer = mcap_writer(self._file, compression, chunk_size=int(chunk_size))
        self._writer.start(profile=PROFILE, library=_library())
        self._topics, self._schemas, self._counts = {}, {}, {}
        self._pending = []
        self._start_ns = self._end_ns = None
        self._now_ns = 0
        self._last_sync = time.monotonic()
        self.closed = False
        self._write_metadata()
        self._file.flush()
        _open_recorders.add(self)

    # --- topics -------------------------------------------------------------------------
    def add_topic(self, topic, type_name, qos=None, *, offered_qos_profiles=None) -> int:
        """Declare ``topic`` of ``type_name`` (``pkg/msg/Name``) before writing to it.

        Args:
            topic: fully qualified topic name.
            type_name: message type; its schema comes from the registry.
            qos: the publishers' QoS (:class:`~hlwnet_ros.middleware.qos.QoS`), recorded as
                rosbag2's ``offered_qos_profiles``; default reliable keep-last(10).
            offered_qos_profiles: rosbag2 profile dicts instead of ``qos`` (replayed bags).

        Returns:
            The MCAP channel id.

        Raises:
            ConfigError: the topic was declared with another type.
            BagError: the type is unknown.
        """
        from hlwnet_ros.middleware.msg_types import normalize
        from hlwnet_ros.middleware.qos import QoS
        typename = normalize(type_name)
        if typename.endswith(schemas.HALVES) and '/srv/' in typename:
            pkg, _, name = typename.split('/')
            typename = f'{pkg}/msg/{name}'  # old-style service halves: under msg/ names
        known = self._topics.get(topic)
        if known is not None:
            if known.typename != typename:
                raise ConfigError(f'topic {topic} is recorded as {known.typename}, not '
                                  f'{typename}')
            return known.channel_id
        if offered_qos_profiles is None:
            offered_qos_profiles = [metadata.qos_profile(qos if qos is not None else QoS())]
        type_hash = self._type_hash(typename)
        channel_id = self._writer.register_channel(
            topic=topic, message_encoding='cdr', schema_id=self._schema_id(typename),
            metadata={'offered_qos_profiles': metadata.profiles_yaml(offered_qos_profiles),
                      'topic_type_hash': type_hash})
        entry = {'name': topic, 'type': typename,
                 'offered_qos_profiles': list(offered_qos_profiles),
                 'type_description_hash': type_hash}
        peeker = Peeker(self.registry, schemas.real_type(self.registry, typename))
        self._topics[topic] = _Topic(channel_id, typename, peeker, entry)
        self._counts[topic] = 0
        self.loss.add_topic(topic, schemas.real_type(self.registry, typename))
        return channel_id

    def add_service(self, service_name, srv_type) -> str:
        """Declare the introspection topic of a service; returns its name.

        The topic is ``<service>/_service_event`` of type ``pkg/srv/Name_Event``, as
        ``ros2 bag record --all-services`` records it; its schema is the ``_Event``
        message's own definition (:func:`~.schemas.msgdef`).
        """
        from hlwnet_ros.middleware.msg_types import normalize
        from hlwnet_ros.middleware.service_introspection import event_qos, event_topic
        topic = event_topic(service_name)
        self.add_topic(topic, normalize(srv_type, 'srv') + '_Event', event_qos())
        return topic

    def _schema_id(self, typename):
        sid = self._schemas.get(typename)
        if sid is None:
            text = schemas.msgdef(self.registry, typename)
            sid = self._writer.register_schema(name=typename, encoding=schemas.ENCODING,
                                               data=text.encode())
            self._schemas[typename] = sid
        return sid

    def _type_hash(self, typename):
        try:
            return schemas.type_hash(self.registry, typename)
        except Exception as exc:  # noqa: BLE001 - unknown type
            raise BagError(f'cannot record type {typename!r}: {exc}') from None

    @property
    def topics(self):
        """``{topic: type name}`` of the declared topics."""
        return {name: t.typename for name, t in self._topics.items()}

    def typename_of(self, topic):
        """The type name of a declared ``topic``, or None (cheap: no dict is built)."""
        declared = self._topics.get(topic)
        return None if declared is None else declared.typename

    # --- messages -----------------------------------------------------------------------
    def write(self, topic, data, log_time_ns=None) -> None:
        """Record one serialized message (CDR, encapsulation header included).

        Args:
            topic: a declared topic.
            data: the message bytes, exactly as received.
            log_time_ns: log time; default the message's sim-time stamp, else the latest
                stamp seen.

        Raises:
            BagError: an undeclared topic or a closed bag.
        """
        if self.closed:
            raise BagError(f'bag {self.folder} is closed')
        try:
            entry = self._topics[topic]
        except KeyError:
            raise BagError(f'topic {topic} was not declared with add_topic') from None
        if log_time_ns is None:
            log_time_ns = entry.peeker.stamp_ns(data)
            if log_time_ns is None:
                log_time_ns = self._now_ns
        if log_time_ns > self._now_ns:
            self._now_ns = log_time_ns
        # One append: an interrupt lands either before or after it, never inside a record.
        self._pending.append((topic, log_time_ns, data))
        if len(self._pending) >= BATCH or \
                time.monotonic() - self._last_sync >= self.flush_interval_s:
            self.flush(sync=time.monotonic() - self._last_sync >= self.flush_interval_s)

    def flush(self, sync=True) -> None:
        """Move buffered messages into the MCAP chunk; ``sync`` also writes the chunk out."""
        if self.closed:
            return
        with _signals_held():
            batch, self._pending = self._pending, []
            self._drain(batch)
            if sync:
                self._writer.flush()
                self._last_sync = time.monotonic()
            else:
                self._file.flush()

    def _drain(self, batch):
        add = self._writer.add_message
        counts, observe = self._counts, self.loss.observe
        for topic, log_ns, data in batch:
            add(self._topics[topic].channel_id, log_ns, data, log_ns)
            counts[topic] += 1
            observe(topic, data)
        if batch:
            times = [t for _, t, _ in batch]
            lo, hi = min(times), max(times)
            self._start_ns = lo if self._start_ns is None else min(self._start_ns, lo)
            self._end_ns = hi if self._end_ns is None else max(self._end_ns, hi)

    # --- results ------------------------------------------------------------------------
    def message_counts(self) -> dict:
        """``{topic: messages written}`` (buffered messages included)."""
        counts = dict(self._counts)
        for topic, _, _ in self._pending:
            counts[topic] += 1
        return counts

    def report(self) -> dict:
        """Counts and losses for ``summary.json`` (call after :meth:`flush` for exact loss)."""
        counts = self.message_counts()
        out = {'messages': sum(counts.values()), 'messages_by_topic': dict(sorted(
            counts.items()))}
        out.update(self.loss.report())
        return out

    def metadata_document(self) -> dict:
        """The current ``metadata.yaml`` document."""
        return metadata.build(file_name=self.mcap_path.name,
                              topics=[t.entry for t in self._topics.values()],
                              counts=self._counts, start_ns=self._start_ns or 0,
                              end_ns=self._end_ns or 0, custom_data=self.custom_data)

    def _write_metadata(self):
        metadata.write(self.folder, self.metadata_document())

    def close(self, summary=None) -> dict:
        """Finalise the bag (summary section, indexes, ``metadata.yaml``); idempotent.

        Args:
            summary: a dict to write as ``summary.json`` beside the bag; the keys of
                :meth:`report` are added where it lacks them.

        Returns:
            The final metadata document.
        """
        if self.closed:
            return self.metadata_document()
        with _signals_held():
            self._drain(self._pending)
            self._pending = []
            document = self.metadata_document()
            self._writer.add_metadata(metadata.MCAP_RECORD,
                                      {'serialized_metadata': metadata.dump(document)})
            self._writer.finish()
            self._file.close()
            self.closed = True
            _open_recorders.discard(self)
            metadata.write(self.folder, document)
        if summary is not None:
            self.write_summary(summary)
        return document

    def write_summary(self, summary) -> Path:
        """Write ``summary.json`` (with the :meth:`report` keys it lacks) into the bag."""
        doc = dict(summary)
        for key, value in self.report().items():
            doc.setdefault(key, value)
        path = self.folder / layout.SUMMARY_FILE
        path.write_text(json.dumps(doc, indent=2, sort_keys=False) + '\n')
        return path

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False


def mcap_writer(stream, compression='zstd', **options):
    """An ``mcap`` writer with every CRC on: per chunk, the data section and the summary.

    ``mcap`` leaves the data-section CRC at 0 unless asked; :mod:`.integrity` checks all
    three on every read.
    """
    from mcap.writer import Writer
    return Writer(stream, compression=_compression_type(compression), enable_crcs=True,
                  enable_data_crcs=True, **options)


def _compression_type(name):
    from mcap.writer import CompressionType
    return {'zstd': CompressionType.ZSTD, 'lz4': CompressionType.LZ4,
            'none': CompressionType.NONE}[name]


class _signals_held:  # noqa: N801 - used like a function
    """Hold SIGINT/SIGTERM back while a chunk is built (main thread only)."""

    def __enter__(self):
        self.active = threading.current_thread() is threading.main_thread()
        if self.active:
            self.old = signal.pthread_sigmask(signal.SIG_BLOCK, _HELD_SIGNALS)

    def __exit__(self, *exc):
        if self.active:
            signal.pthread_sigmask(signal.SIG_SETMASK, self.old)
        return False


_open_recorders = weakref.WeakSet()


@atexit.register
def _close_open_recorders():
    """Finalise bags still open at interpreter exit (after an unhandled Ctrl-C, say)."""
    for rec in list(_open_recorders):
        try:
            rec.close()
        except Exception:  # noqa: BLE001 - best effort at exit; recover can still fix it
            pass
