"""``hlwnet_echo``: a node that sends every ``hlwnet_msgs/Ping`` it hears straight back.

The far end of ``hlwnet doctor`` (which starts it as a second process) and of the
middleware's cross-process tests. Parameters: ``ping_topic``, ``pong_topic``,
``max_echoes`` (exit after that many; 0 = never) and ``lifetime_s`` (exit after that long),
so a forgotten echo process always ends.

Run: ``python -m hlwnet_ros.middleware.echo_node --ros-args -p lifetime_s:=30``.
"""

import sys
import time

from hlwnet_ros.middleware import RELIABLE_KEEP_ALL, Node, get_message_type, run_node
from hlwnet_ros.middleware.clock import wall_msg
from hlwnet_ros.middleware.names import resolve
from hlwnet_ros.middleware.param_checks import in_range, positive


def _topic(value):
    resolve(value)  # raises ConfigError for a malformed name
    return None


_non_negative = in_range(0, 2 ** 62, text='must be >= 0')
_positive = positive


class EchoNode(Node):
    """Echo ``Ping`` messages from ``ping_topic`` to ``pong_topic``."""

    def __init__(self, argv=None):
        super().__init__('hlwnet_echo', argv=argv)
        ping_topic = self.declare_parameter('ping_topic', '/hlwnet_doctor/ping',
                                            'topic to listen on', _topic).value
        pong_topic = self.declare_parameter('pong_topic', '/hlwnet_doctor/pong',
                                            'topic to answer on', _topic).value
        self.max_echoes = self.declare_parameter('max_echoes', 0, 'exit after this many '
                                                 'echoes (0 = never)', _non_negative).value
        lifetime = self.declare_parameter('lifetime_s', 60.0, 'exit after this many seconds',
                                          _positive).value
        self.ping_type = get_message_type('hlwnet_msgs/msg/Ping')
        self.echoes = 0
        self.pub = self.create_publisher(self.ping_type, pong_topic, RELIABLE_KEEP_ALL)
        self.create_subscription(self.ping_type, ping_topic, self.on_ping, RELIABLE_KEEP_ALL)
        self.create_timer(lifetime, self.on_lifetime_over)
        self.get_logger().info(f'echoing {ping_topic} -> {pong_topic}')

    def on_ping(self, ping):
        """Send ``ping`` back, stamped with the echo time."""
        echo = self.ping_type(sent=ping.sent, echoed=wall_msg(self), echo_of=ping.seq,
                              origin=self.get_name(), payload=ping.payload)
        self.pub.publish(echo)
        self.echoes += 1
        if self.max_echoes and self.echoes >= self.max_echoes:
            time.sleep(0.2)  # let the reliable writer deliver the last echo
            raise SystemExit(0)

    def on_lifetime_over(self):
        """Stop: the lifetime elapsed."""
        raise SystemExit(0)


def main(argv=None) -> int:
    """Entry point; returns the exit code (2 for a bad parameter)."""
    return run_node(lambda: EchoNode(sys.argv[1:] if argv is None else argv),
                    name='hlwnet_echo')


if __name__ == '__main__':
    sys.exit(main())
