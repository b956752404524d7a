"""Publishers and subscriptions on Cyclone DDS, wire-compatible with ROS 2.

A ROS topic ``/x`` is the DDS topic ``rt/x`` with the ROS type name, plain CDR and the
``typehash=RIHS01_...;`` USER_DATA that rmw puts on every endpoint. Bytes are produced and
consumed by the middleware's own codecs; cyclonedds-python only moves them
(``ddspy_write`` / ``ddspy_take``), so its per-field Python serializer is never on the path.

A subscription survives bad input: undecodable bytes, and messages its ``validate`` hook
rejects, are dropped with a (rate-limited) warning; an exception in the callback is logged
with its traceback and the loop goes on (:class:`..callback_guards.SubscriptionGuard`,
shared with the rclpy backend). Publishers number ``seq`` with :class:`..seq.SeqCounter`.
"""

from cyclonedds._clayer import ddspy_take, ddspy_write
from cyclonedds.core import InstanceState, ReadCondition, SampleState, ViewState
from cyclonedds.pub import DataWriter
from cyclonedds.qos import Policy, Qos
from cyclonedds.sub import DataReader
from cyclonedds.util import duration

from hlwnet_ros.middleware.callback_guards import SubscriptionGuard
from hlwnet_ros.middleware.cdr import CdrError
from hlwnet_ros.middleware.exceptions import MiddlewareError
from hlwnet_ros.middleware.names import dds_topic
from hlwnet_ros.middleware.seq import SeqCounter

ANY_STATE = SampleState.Any | ViewState.Any | InstanceState.Any
TAKE_BATCH = 256
"""Samples taken per reader per wake-up (the condition stays set if more remain)."""
MAX_BLOCKING_S = 10
"""How long a reliable write may block on a full keep-all history before it fails."""
_PAD = (b'', b'\x00\x00\x00', b'\x00\x00', b'\x00')


def dds_qos(qos, user_data='', writer=False):
    """The cyclonedds ``Qos`` mirroring rmw_cyclonedds' mapping of a ROS QoS profile."""
    policies = [
        Policy.Reliability.Reliable(max_blocking_time=duration(seconds=MAX_BLOCKING_S))
        if qos.reliable else Policy.Reliability.BestEffort,
        Policy.History.KeepAll if qos.keep_all else Policy.History.KeepLast(qos.depth),
        Policy.Durability.TransientLocal if qos.transient_local else Policy.Durability.Volatile,
        Policy.DataRepresentation(use_cdrv0_representation=True),
    ]
    if writer:
        policies.append(Policy.WriterDataLifecycle(autodispose=False))
    if user_data:
        policies.append(Policy.Userdata(user_data.encode()))
    return Qos(*policies)


def write_bytes(writer_ref, data, what):
    """Write one serialized sample (padded to 4 bytes as Cyclone expects)."""
    ret = ddspy_write(writer_ref, data + _PAD[len(data) % 4])
    if ret < 0:
        raise MiddlewareError(f'writing on {what} failed (DDS return code {ret}); a reliable '
                              f'reader may have stopped reading for {MAX_BLOCKING_S} s')


def gid_of(entity) -> bytes:
    """The 16-byte DDS GUID of an entity (what ``ros_discovery_info`` lists)."""
    return entity.guid.bytes


class Publisher:
    """Publishes messages of one type on one topic.

    If the type has a ``uint64 seq`` field, :meth:`publish` fills it with this publisher's
    sequence number (1, 2, ...), so receivers and bags can count gaps.
    """

    def __init__(self, ctx, msg_type, fq_topic, qos):
        self.msg_type = msg_type
        self.topic_name = fq_topic
        self.qos = qos
        typename = msg_type.__msgtype__
        topic = ctx.topic(dds_topic(fq_topic), typename)
        user_data = f'typehash={ctx.registry.type_hash(typename)};'
        self._writer = DataWriter(ctx.participant, topic, qos=dds_qos(qos, user_data, True))
        self._ref = self._writer._ref
        self.gid = gid_of(self._writer)
        self._numbering = SeqCounter(msg_type)
        self._info = ctx.participant_info

    @property
    def seq(self) -> int:
        """Sequence number of the last published message."""
        return self._numbering.seq

    def publish(self, msg) -> None:
        """Serialize and send ``msg`` (an instance of this publisher's type)."""
        if type(msg) is not self.msg_type:
            raise TypeError(f'{self.topic_name} carries {self.msg_type.__msgtype__}, '
                            f'not {type(msg).__name__}')
        self._numbering.stamp(msg)
        self._announce()
        write_bytes(self._ref, msg.serialize(), self.topic_name)

    def publish_raw(self, data: bytes) -> None:
        """Send already serialized CDR ``data`` (header included), e.g. from a bag."""
        self._announce()
        write_bytes(self._ref, bytes(data), self.topic_name)

    def _announce(self) -> None:
        """``ros_discovery_info`` lists this writer before its first sample goes out.

        Readers accept a sample only from a writer its node announced (see
        :class:`~hlwnet_ros.middleware.graph_info.NodeWriters`); a publisher created and
        used in one callback would otherwise send before the loop's next flush.
        """
        if self._info._dirty:
            self._info.flush()

    def get_subscription_count(self) -> int:
        """Number of matched readers."""
        return self._writer.get_publication_matched_status().current_count


class Subscription:
    """Delivers the messages of one topic to ``callback(msg)`` from the spin loop.

    Args:
        ctx: the process :class:`~.context.Context`.
        logger: where drops and callback errors are reported.
        msg_type: message class.
        fq_topic: fully qualified ROS topic name.
        callback: ``callback(msg)``; with ``raw=True`` it gets the CDR bytes instead.
        qos: :class:`~hlwnet_ros.middleware.qos.QoS`.
        validate: optional ``validate(msg)`` returning ``None``/``True`` to accept, or
            ``False``/a reason string to drop the message.
        raw: deliver serialized bytes (a recorder writes them to a bag unchanged).
    """

    def __init__(self, ctx, logger, msg_type, fq_topic, callback, qos, validate=None,
                 raw=False):
        self.msg_type = msg_type
        self.topic_name = fq_topic
        self.qos = qos
        self.callback = callback
        self.raw = raw
        self.received = 0
        """Samples taken from DDS."""
        self.sample_writer = None
        """GUID (16 bytes) of the writer of the sample being delivered (``None``: unknown)."""
        self._writer_guids = {}
        self.guard = SubscriptionGuard(callback, logger, fq_topic, validate)
        """Validation and exception guard (its ``dropped`` / ``errors`` count)."""
        self._logger = logger
        typename = msg_type.__msgtype__
        topic = ctx.topic(dds_topic(fq_topic), typename)
        user_data = f'typehash={ctx.registry.type_hash(typename)};'
        self._reader = DataReader(ctx.participant, topic, qos=dds_qos(qos, user_data))
        self._ref = self._reader._ref
        self.gid = gid_of(self._reader)
        self._condition = ReadCondition(self._reader, ANY_STATE)
        self._ctx = ctx
        self._key = ctx.add_handler(self._condition, self._on_data)
        self.waking = True
        """Whether arriving samples wake the spin loop (see :meth:`set_waking`)."""

    def set_waking(self, waking: bool) -> None:
        """Stop (or resume) waking the spin loop for this topic's samples.

        While not waking, samples wait in the DDS reader (nothing is lost: its history
        QoS applies) until :meth:`deliver_pending` or until waking resumes, when the loop
        delivers them at once. A node that needs a topic only now and then saves a
        wake-up of its process per sample (each costs tens of microseconds of CPU).
        """
        waking = bool(waking)
        if waking == self.waking:
            return
        self.waking = waking
        if waking:
            self._ctx.waitset.attach(self._condition, self._key)
        else:
            self._ctx.waitset.detach(self._key)

    def deliver_pending(self) -> int:
        """Deliver every sample waiting in the reader now; returns how many were taken."""
        before = self.received
        self._on_data()
        return self.received - before

    def _on_data(self):
        samples = ddspy_take(self._ref, ANY_STATE, TAKE_BATCH)
        if isinstance(samples, int):
            self._logger.error(f'taking samples on {self.topic_name} failed (code {samples})')
            return
        guids = self._writer_guids
        for data, info in samples:
            if info.valid_data:
                self.received += 1
                handle = info.publication_handle
                guid = guids.get(handle)
                if guid is None:
                    guid = self._writer_guid(handle)
                    if guid is not None:
                        guids[handle] = guid
                self.sample_writer = guid
                self.dispatch(data)

    def _writer_guid(self, handle):
        """The GUID of the matched writer behind publication ``handle`` (``None``: unknown)."""
        try:
            data = self._reader.get_matched_publication_data(handle)
        except Exception:  # noqa: BLE001 - a writer gone before its sample was taken
            data = None
        return None if data is None else data.key.bytes

    @property
    def dropped(self) -> int:
        """Samples not delivered: undecodable or rejected by ``validate``."""
        return self.guard.dropped

    @property
    def errors(self) -> int:
        """Callbacks that raised."""
        return self.guard.errors

    def dispatch(self, data) -> None:
        """Decode, validate and deliver one serialized sample."""
        if self.raw:
            self.guard(data)
            return
        try:
            msg = self.msg_type.deserialize(data)
        except CdrError as exc:
            self.guard.drop(str(exc))
            return
        self.guard(msg)

    def get_publisher_count(self) -> int:
        """Number of matched writers."""
        return self._reader.get_subscription_matched_status().current_count

    def destroy(self) -> None:
        """Stop delivering and delete the DDS reader."""
        self._ctx.remove_handler(self._key)
        self._reader._delete(self._ref)
