"""The node API under rclpy's names and meaning, on every backend available here.

On rclpy ``Node`` is a real ``rclpy.node.Node``; on Cyclone DDS the same calls (rclpy's
``declare_parameter(name, value, descriptor)``, ``describe_parameter``, ``get_clock()``
whose ``now()`` is a ``Time``, ``get_logger()`` with ``throttle_duration_sec``,
``create_timer(..., autostart=)``, the name getters) behave the same; the project's own
form ``declare_parameter(name, default, description, validator)`` builds the same
descriptor on both.
"""

import pytest

from hlwnet_ros.errors import ConfigError
from hlwnet_ros.middleware import clock, qos
from hlwnet_ros.middleware.param_checks import in_range, one_of, positive


def test_node_is_rclpys_own_on_the_rclpy_backend(mw):
    """isinstance, rclpy's logger/clock/graph API; the extras still there."""
    node = mw.Node('ap_2', argv=['--ros-args', '-r', '__ns:=/cell'])
    assert (node.get_name(), node.get_namespace(), node.get_fully_qualified_name()) == \
        ('ap_2', '/cell', '/cell/ap_2')
    if mw.NAME == 'rclpy':
        import rclpy.clock
        import rclpy.node
        assert isinstance(node, rclpy.node.Node)
        assert isinstance(node.get_clock(), rclpy.clock.ROSClock)
        assert node.count_subscribers('/rosout') >= 0
    now = node.get_clock().now()
    assert isinstance(now.nanoseconds, int) and abs(now.nanoseconds - clock.now_ns(node)) < 5e9
    assert type(now.to_msg()).__name__ == 'Time'
    assert clock.uses_sim_time(node) is False
    stamp = clock.wall_msg(node)
    assert stamp.sec > 1_600_000_000
    node.get_logger().warn('twice in a row, printed once', throttle_duration_sec=5.0)
    node.get_logger().warn('twice in a row, printed once', throttle_duration_sec=5.0)
    assert node.wait_for_graph(nodes=['/cell/ap_2'], timeout_sec=10.0) == []


def test_the_projects_declare_form_builds_rclpys_descriptor(mw):
    """``declare_parameter(name, default, description, validator)``: typed, ranged, read-only."""
    node = mw.Node('ue_agent', argv=['--ros-args', '-p', 'n_ues:=7', '-p', 'speed:=2',
                                     '-p', 'mode:=realtime'])
    n_ues = node.declare_parameter('n_ues', 10, 'number of UEs', in_range(1, 500))
    assert n_ues.value == 7
    speed = node.declare_parameter('speed', 1.0, 'mean speed, m/s', in_range(0.0, 5.0, True))
    assert speed.value == 2.0 and isinstance(speed.value, float)  # int accepted for float
    node.declare_parameter('mode', 'lockstep', 'pacing', one_of(('lockstep', 'realtime')))
    node.declare_parameter('rtf', 1.0, description='real-time factor', validator=positive)
    d = node.describe_parameter('n_ues')
    assert (d.type, d.description, d.read_only, d.dynamic_typing) == \
        (2, 'number of UEs', True, False)
    assert [(r.from_value, r.to_value, r.step) for r in d.integer_range] == [(1, 500, 1)]
    d = node.describe_parameter('speed')
    assert d.type == 3 and d.additional_constraints == 'must be in (0, 5]'
    assert [(r.from_value, r.to_value) for r in d.floating_point_range] == [(0.0, 5.0)]
    assert node.describe_parameter('mode').additional_constraints == \
        'must be one of lockstep, realtime'
    d = node.describe_parameter('rtf')
    assert d.additional_constraints == 'must be > 0' and not d.floating_point_range
    assert node.get_parameter('use_sim_time').value is False


@pytest.mark.parametrize('args, declare, message', [
    (['-p', 'k:=0'], ('k', 3, 'k', in_range(1, 9)), r"'k' of node /n = 0 .*must be in \[1, 9\]"),
    (['-p', 'k:=x'], ('k', 3, 'k'), "'k' of node /n must be an integer; got 'x'"),
    (['-p', 'k:=2.5'], ('k', 3), 'must be an integer'),
    (['-p', 'f:=nan'], ('f', 1.0, 'f', positive), 'must be > 0'),
])
def test_a_bad_override_is_a_config_error_on_both(mw, args, declare, message):
    """The validator runs on the effective value; wrong types name what was expected."""
    node = mw.Node('n', argv=['--ros-args'] + args)
    with pytest.raises(ConfigError, match=message):
        node.declare_parameter(*declare)


def test_rclpys_declare_form_with_a_descriptor(mw):
    """``declare_parameter(name, value, descriptor, ignore_override)`` as rclpy means it."""
    node = mw.Node('n', argv=['--ros-args', '-p', 'gain:=0.5', '-p', 'other:=3'])
    descriptor = mw.ParameterDescriptor(description='loop gain', read_only=False)
    descriptor.floating_point_range = [mw.FloatingPointRange(from_value=0.0, to_value=1.0,
                                                             step=0.0)]
    assert node.declare_parameter('gain', 0.1, descriptor).value == 0.5
    assert node.declare_parameter('other', 1, ignore_override=True).value == 1
    d = node.describe_parameter('gain')
    assert d.description == 'loop gain' and not d.read_only and d.type == 3
    with pytest.raises(ConfigError):
        node.declare_parameter('gain', 0.1)  # declared twice
    node2 = mw.Node('m', argv=['--ros-args', '-p', 'gain:=1.5'])
    with pytest.raises(ConfigError, match='gain'):
        node2.declare_parameter('gain', 0.1, descriptor)  # outside the descriptor's range


def test_timers_autostart_and_survive_a_raising_callback(mw):
    """As rclpy's ``create_timer(period, cb, autostart=)``; an exception is logged, not fatal."""
    node = mw.Node('t', argv=[])
    ticks, held = [], []

    def boom():
        ticks.append(1)
        raise RuntimeError('timer trouble')
    node.create_timer(0.02, boom)
    later = node.create_timer(0.02, lambda: held.append(1), autostart=False)
    assert node.wait_for(lambda: len(ticks) >= 3, 5.0)
    assert held == []
    later.reset()
    assert node.wait_for(lambda: len(held) >= 1, 5.0)
    later.cancel()
    later.destroy()
    if mw.NAME == 'rclpy':  # Timer.destroy() takes it off the node, as destroy_timer does
        assert later not in list(node.timers)


def test_seq_numbering_and_subscription_guards(mw):
    """Publishers number ``seq``; a validator drops, a raising callback is survived."""
    ping = mw.get_message_type('hlwnet_msgs/msg/Ping')
    node = mw.Node('g', argv=[])
    got, raised = [], []

    def cb(msg):
        if msg.seq == 2:
            raised.append(msg.seq)
            raise ValueError('bad message')
        got.append(msg.seq)
    node.create_subscription(ping, '/guards', cb, qos.RELIABLE_KEEP_ALL,
                             validate=lambda m: None if m.seq != 3 else 'seq 3 refused')
    pub = node.create_publisher('hlwnet_msgs/msg/Ping', '/guards', qos.RELIABLE_KEEP_ALL)
    assert node.wait_for(lambda: pub.get_subscription_count() >= 1, 10.0)
    for _ in range(5):
        pub.publish(ping(origin='g'))
    assert pub.seq == 5
    assert node.wait_for(lambda: len(got) == 3, 10.0)
    assert got == [1, 4, 5] and raised == [2]
