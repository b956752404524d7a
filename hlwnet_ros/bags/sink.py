"""``BagSink``: the recorder node's sink interface over a :class:`~.writer.BagRecorder`.

The metrics recorder hands every received message to its sinks as
``sink.write(topic, msg, receive_ns)`` and calls ``sink.close()`` before it writes
``summary.json``. A sink declares each topic on first sight (type from the message, QoS
from ``qos_of``), takes raw CDR as it is and serializes decoded messages (our classes, or
rclpy's through ``rclpy.serialization``). The log time is the message's sim-time stamp, not
``receive_ns`` (log time = sim time). After :meth:`BagSink.close`, :attr:`BagSink.report`
holds ``messages``, ``messages_by_topic``, ``lost_messages`` and ``lost_messages_by_topic``
for the summary::

    sink = BagSink(BagRecorder('bags/run1'), qos_of=topics.QOS.get)
    recorder.add_sink(sink)
    ...
    summary.update(sink.report)
"""

from hlwnet_ros.errors import BagError


class BagSink:
    """Adapter from ``write(topic, msg, receive_ns)`` / ``close()`` to a BagRecorder.

    Args:
        recorder: the open :class:`~hlwnet_ros.bags.writer.BagRecorder`.
        qos_of: ``qos_of(topic)`` -> the publishers' QoS (or None for reliable
            keep-last(10)); a dict's ``.get`` works.
        types: ``{topic: type name}`` for topics that arrive as raw bytes.
    """

    def __init__(self, recorder, qos_of=None, types=None):
        self.recorder = recorder
        self.qos_of = qos_of or (lambda topic: None)
        self.types = dict(types or {})
        self.report = None
        """The recorder's :meth:`~.writer.BagRecorder.report` after :meth:`close`."""
        self.late = 0
        """Messages that arrived after :meth:`close` (not recorded)."""

    def write(self, topic, msg, receive_ns=None) -> None:
        """Record ``msg`` (raw CDR bytes or a decoded message) on ``topic``.

        After :meth:`close` this only counts :attr:`late` (the node's own callbacks go on).
        """
        if self.recorder.closed:
            self.late += 1
            return
        if isinstance(msg, (bytes, bytearray, memoryview)):
            data, typename = msg, self.types.get(topic) or self.recorder.typename_of(topic)
            if typename is None:
                raise BagError(f'raw bytes on undeclared topic {topic}: pass types= or '
                               'declare it with BagRecorder.add_topic')
        else:
            data, typename = _serialize(msg)
        if self.recorder.typename_of(topic) is None:
            self.recorder.add_topic(topic, typename, self.qos_of(topic))
        self.recorder.write(topic, data)

    def close(self) -> None:
        """Finalise the bag; keeps the counts and losses in :attr:`report`."""
        if self.recorder.closed:
            return
        self.recorder.flush()
        self.report = self.recorder.report()
        self.recorder.close()


def _serialize(msg):
    """``(CDR bytes, type name)`` of a decoded message of either backend."""
    from hlwnet_ros.middleware.validation import message_type_name
    typename = message_type_name(msg)
    if hasattr(msg, 'serialize') and getattr(type(msg), '__msgtype__', ''):
        return msg.serialize(), typename
    from rclpy.serialization import serialize_message  # only with the rclpy backend
    return serialize_message(msg), typename
