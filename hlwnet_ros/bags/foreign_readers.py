"""Reading the bags with rosbags and mcap_ros2 despite their limits on service events.

A bag holds the service traffic as Jazzy's introspection events (``pkg/srv/Name_Event``
on ``<service>/_service_event``, with rosidl's names and RIHS01 hashes). Two readers we pin
cannot take those channels as they are:

* **rosbags 0.11.9** ``AnyReader`` refuses the whole bag: it files every parsed definition
  under ``pkg/msg/`` (``pkg/srv/Name_Event`` becomes ``pkg/srv/msg/Name_Event``, so the
  type it then looks up is missing) and its RIHS01 of ``service_msgs/msg/ServiceEventInfo``
  is not rosidl's (it hashes ``char[16] client_gid`` as FIELD_TYPE_CHAR; rosidl, whose
  hash the bag must carry, as UINT8). Keeping a plain-topic copy of the calls beside the
  events would not help: the refusal is for the bag, not the channel. rosbags' lower-level
  ``rosbag2.Reader`` (no hash check) with the bag's own schemas registered under ``msg``
  names reads everything: :func:`rosbags_messages`.
* **mcap_ros2 0.6.0** rejects the type name: its vendored rosidl_adapter accepts the
  suffixes ``_Request``/``_Response``/``_Goal``/``_Result``/``_Feedback`` but not
  ``_Event`` (added to rosidl with Iron). :func:`mcap_ros2_decoder_factory` hands it the
  schema under the name without the underscore; parsing and decoding are mcap_ros2's own.

Foxglove and Lichtblick decode the schema as it is (their parser does not check names).
"""

from hlwnet_ros.bags.loss import is_event_type


def rosbags_name(msgtype: str) -> str:
    """The name under which rosbags can register ``msgtype`` (``srv/..._Event`` -> ``msg``)."""
    if is_event_type(msgtype):
        pkg, _, name = msgtype.split('/')
        return f'{pkg}/msg/{name}'
    return msgtype


def rosbags_messages(path):
    """``(topic, log time ns, message)`` of every message, decoded by rosbags.

    Uses ``rosbags.rosbag2.Reader`` and a Jazzy typestore extended with the bag's own
    ``ros2msg`` schemas (see the module docstring for why not ``AnyReader``).
    """
    from pathlib import Path

    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore, get_types_from_msg
    store = get_typestore(Stores.ROS2_JAZZY)
    with Reader(Path(path)) as reader:
        names = {}
        for conn in reader.connections:
            name = names[conn.id] = rosbags_name(conn.msgtype)
            store.register(get_types_from_msg(conn.msgdef.data, name))
        for conn, log_ns, raw in reader.messages():
            yield conn.topic, log_ns, store.deserialize_cdr(raw, names[conn.id])


def mcap_ros2_decoder_factory():
    """An mcap_ros2 ``DecoderFactory`` that also decodes ``pkg/srv/Name_Event`` channels."""
    from mcap.records import Schema
    from mcap_ros2.decoder import DecoderFactory

    class EventDecoderFactory(DecoderFactory):
        def decoder_for(self, message_encoding, schema):
            if schema is not None and is_event_type(schema.name):
                schema = Schema(id=schema.id, name=schema.name[:-len('_Event')] + 'Event',
                                encoding=schema.encoding, data=schema.data)
            return super().decoder_for(message_encoding, schema)
    return EventDecoderFactory()
