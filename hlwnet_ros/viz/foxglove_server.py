"""The graph's topics served live over Foxglove's WebSocket protocol (foxglove-sdk).

:class:`FoxgloveForwarder` starts a ``foxglove.start_server`` (loopback unless told
otherwise) and, for each forwarded topic, a channel with the type's ``ros2msg`` schema (the
complete definition, as bags carry it) and ``cdr`` encoding, fed with the very CDR bytes
DDS delivered (raw subscriptions: nothing is decoded or re-encoded). The Foxglove app or
Lichtblick connects with "Open connection -> Foxglove WebSocket" at ``ws://HOST:PORT``; no
ROS install needed. ``foxglove`` is imported only when a server is asked for.
"""

from hlwnet_ros.errors import ConfigError

LIVE_TOPICS = ('/hlwnet/markers', '/hlwnet/ue_poses', '/hlwnet/throughput', '/hlwnet/metrics',
               '/hlwnet/handover_events', '/hlwnet/satisfaction')
"""What ``hlwnet run --foxglove`` forwards."""
DEFAULT_HOST = '127.0.0.1'
DEFAULT_PORT = 8765


def parse_address(text: str, flag: str = '--foxglove') -> tuple:
    """``'[HOST:]PORT'`` -> ``(host, port)`` (host defaults to loopback).

    Raises:
        ConfigError: the port is not an integer in 0..65535 (0: any free port) or the host
            is empty.
    """
    host, sep, port = str(text).rpartition(':')
    if not sep:
        host = DEFAULT_HOST
    try:
        number = int(port)
    except ValueError:
        number = -1
    if not 0 <= number <= 65535:
        raise ConfigError(f'{flag} {text!r}: expected [HOST:]PORT with PORT in 0..65535')
    if sep and not host:
        raise ConfigError(f'{flag} {text!r}: empty HOST before ":"')
    return host, number


def ros2msg_schema(typename: str):
    """``foxglove.Schema`` of ``typename``: the ``ros2msg`` text a bag stores for it."""
    import foxglove
    from hlwnet_ros.bags import schemas
    from hlwnet_ros.middleware.msg_types import registry
    text = schemas.msgdef(registry(), typename)
    return foxglove.Schema(name=typename, encoding=schemas.ENCODING, data=text.encode())


class FoxgloveServer:
    """A Foxglove WebSocket server with one ``ros2msg``/``cdr`` channel per topic.

    Args:
        topic_types: ``{topic: pkg/msg/Name}`` to serve.
        host: interface to bind (``127.0.0.1`` unless the user names another).
        port: TCP port (0: any free one; :attr:`port` says which).
        name: server name shown in the app.
    """

    def __init__(self, topic_types: dict, host: str = DEFAULT_HOST, port: int = DEFAULT_PORT,
                 name: str = 'hlwnet'):
        try:
            import foxglove
        except ImportError:
            raise ConfigError('the Foxglove live view needs foxglove-sdk '
                              '(pip install -r requirements.txt)') from None
        try:
            self.server = foxglove.start_server(name=name, host=host, port=port)
        except Exception as exc:  # noqa: BLE001 - the SDK raises its own error types
            raise ConfigError(f'cannot serve Foxglove on {host}:{port}: {exc}') from None
        self.host = host
        self.channels = {topic: foxglove.Channel(topic, schema=ros2msg_schema(typename),
                                                 message_encoding='cdr')
                         for topic, typename in topic_types.items()}

    @property
    def port(self) -> int:
        """The port the server listens on."""
        return self.server.port

    def log(self, topic: str, data, log_time_ns: int = None) -> None:
        """Send one CDR message (encapsulation header included) on ``topic``'s channel."""
        self.channels[topic].log(bytes(data), log_time=log_time_ns)

    def close(self) -> None:
        """Stop the server."""
        for channel in self.channels.values():
            channel.close()
        self.server.stop()


def forward_topics(node, server: FoxgloveServer, topic_types: dict) -> None:
    """Feed ``server`` with ``topic_types`` of the graph ``node`` is in (raw subscriptions).

    Call it once the run has started: room_sim counts the readers of its throughput before
    step 0, and this one must not stand in for the recorder's.
    """
    import time

    from hlwnet_ros.nodes import topics as t
    for topic, typename in topic_types.items():
        def forward(data, topic=topic):
            server.log(topic, data, time.time_ns())
        node.create_subscription(typename, topic, forward, t.QOS.get(topic, t.RECORDER_QOS),
                                 raw=True)
