"""Service introspection on the Cyclone DDS backend, as rcl does it (Jazzy).

One :class:`EventWriter` per service and per client. Off until
``configure_introspection(clock, qos, state)``, which creates the DDS writer of
``<service>/_service_event`` (type ``pkg/srv/Name_Event``); then the service and client
(:mod:`.services`) call :meth:`EventWriter.publish` at the points rcl does: the client
after sending a request (``REQUEST_SENT``) and on taking a reply of its own
(``RESPONSE_RECEIVED``), the server on taking a request (``REQUEST_RECEIVED``) and on
sending the reply (``RESPONSE_SENT``). The client GID is what rmw_cyclonedds reports on
both sides: the client's request-writer id from the request header, zero-padded to 16
bytes; the sequence number is the request's. ``METADATA`` sends the info alone.
"""

import struct

from cyclonedds.pub import DataWriter

from hlwnet_ros.middleware.cdr import ENCAPSULATION_LE
from hlwnet_ros.middleware.cyclone_backend.entities import dds_qos, gid_of, write_bytes
from hlwnet_ros.middleware.names import dds_topic
from hlwnet_ros.middleware.qos import as_qos
from hlwnet_ros.middleware.service_introspection import (REQUEST_EVENTS,
                                                         ServiceIntrospectionState,
                                                         event_topic)

GID_SIZE = 16
"""``RMW_GID_STORAGE_SIZE`` of Jazzy."""

_GUID = struct.Struct('<Qq')
_INFO = struct.Struct('<B3xiI16s4xq')
"""``ServiceEventInfo`` in CDR: event_type, stamp (sec, nanosec), client_gid, sequence_number."""
_COUNT = struct.Struct('<I')
_NONE = _COUNT.pack(0)
_ONE = _COUNT.pack(1)
_PAD = (b'', b'\x00\x00\x00', b'\x00\x00', b'\x00')


def header_gid_and_seq(data):
    """``(client GID, sequence number)`` of a request or reply in rmw_cyclonedds' format."""
    guid, seq = _GUID.unpack_from(data, 4)
    return struct.pack('<Q', guid) + bytes(GID_SIZE - 8), seq


class EventWriter:
    """The ``_service_event`` publisher of one service or client (off until configured).

    Args:
        ctx: the process :class:`~.context.Context`.
        srv_type: the :class:`~hlwnet_ros.middleware.msg_types.ServiceType`.
        fq_name: the fully qualified service name.
    """

    def __init__(self, ctx, srv_type, fq_name):
        self._ctx = ctx
        self._srv_type = srv_type
        self.topic_name = event_topic(fq_name)
        self.state = ServiceIntrospectionState.OFF
        self.on = False
        """Whether events are published (state not OFF)."""
        self.gid = None
        """The DDS writer's GID while on (for ``ros_discovery_info``)."""
        self.on_writer = None
        """``on_writer(gid)`` when the writer is created (the node lists it in discovery)."""
        self._writer = None
        self._clock = None

    def configure(self, clock, qos, state) -> None:
        """Turn events on or off: rclpy's ``configure_introspection(clock, qos, state)``."""
        state = ServiceIntrospectionState(int(state))
        if state != ServiceIntrospectionState.OFF and self._writer is None:
            typename = self._srv_type.event_typename
            topic = self._ctx.topic(dds_topic(self.topic_name), typename)
            user_data = f'typehash={self._ctx.registry.type_hash(typename)};'
            self._writer = DataWriter(self._ctx.participant, topic,
                                      qos=dds_qos(as_qos(qos), user_data, True))
            self.gid = gid_of(self._writer)
            if self.on_writer is not None:
                self.on_writer(self.gid)
        elif state == ServiceIntrospectionState.OFF and self._writer is not None:
            self._writer._delete(self._writer._ref)
            self._writer = self.gid = None
        self.state, self._clock = state, clock
        self.on = state != ServiceIntrospectionState.OFF

    def matched(self) -> int:
        """Readers matched by the event writer (0 while off)."""
        if self._writer is None:
            return 0
        return self._writer.get_publication_matched_status().current_count

    def publish(self, event_type, gid, seq, message) -> None:
        """Publish one event; ``message`` is the request or the response it concerns."""
        write_bytes(self._writer._ref, self.serialize(event_type, gid, seq, message),
                    self.topic_name)

    def serialize(self, event_type, gid, seq, message) -> bytes:
        """The event's CDR (packed directly: the message classes cost 3x as much)."""
        sec, nanosec = divmod(self._clock.now().nanoseconds, 1_000_000_000)
        buf = bytearray(ENCAPSULATION_LE)
        buf += _INFO.pack(event_type, sec, nanosec, gid, seq)
        if self.state != ServiceIntrospectionState.CONTENTS:
            buf += _NONE + _NONE
        elif event_type in REQUEST_EVENTS:
            buf += _ONE
            message.serialize_into(buf)  # aligned from the encapsulation header, as CDR is
            buf += _PAD[len(buf) % 4] + _NONE
        else:
            buf += _NONE + _ONE
            message.serialize_into(buf)
        return bytes(buf)
