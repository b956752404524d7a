"""Middleware for the node graph: the one import point of ``Node`` on either backend.

::

    from hlwnet_ros.middleware import Node, RELIABLE, get_message_type, spin

    Ping = get_message_type('hlwnet_msgs/msg/Ping')

    class Talker(Node):
        def __init__(self, argv=None):
            super().__init__('talker', argv=argv)
            self.pub = self.create_publisher(Ping, '/chatter', RELIABLE(10))
            self.create_timer(0.1, lambda: self.pub.publish(Ping(origin=self.get_name())))

On rclpy (the default) ``Node`` is a plain ``rclpy.node.Node`` subclass; on Cyclone DDS it
implements the subset of rclpy's API the nodes use, under rclpy's names and meaning
(``ParameterDescriptor``, ``IntegerRange`` and ``FloatingPointRange`` are
rcl_interfaces' classes on rclpy, same-field stand-ins on Cyclone DDS). The project's extras are
small helpers both backends share: :mod:`.seq` (``seq`` numbering), :mod:`.callback_guards`
(``validate`` hooks, exception-safe callbacks), :mod:`.param_checks` (validators whose
bounds become descriptor ranges) and :mod:`.clock` (``now_ns``, ``wall_msg``,
``uses_sim_time``).

The backend (:mod:`.backend`: ``HLWNET_MIDDLEWARE=rclpy`` or ``cyclonedds``; ``auto``
takes rclpy where it is importable) is looked up when ``Node``, ``spin`` & co. are, so
importing the QoS profiles or the ``--ros-args`` parser alone loads no DDS library; each
lookup follows ``HLWNET_MIDDLEWARE`` as it is then (a process that changes it gets the
other backend's names, never a mix).
"""

from hlwnet_ros.middleware.futures import Future
from hlwnet_ros.middleware.qos import (BEST_EFFORT, BEST_EFFORT_CLOCK, RELIABLE,
                                       RELIABLE_KEEP_ALL, SERVICES, TRANSIENT_LOCAL_TOPOLOGY,
                                       QoS)

_BACKEND_NAMES = ('Node', 'spin', 'spin_once', 'spin_until_future_complete', 'shutdown',
                  'init', 'ok', 'get_message_type', 'get_service_type', 'ParameterDescriptor',
                  'IntegerRange', 'FloatingPointRange')

__all__ = ['BEST_EFFORT', 'BEST_EFFORT_CLOCK', 'Future', 'QoS', 'RELIABLE',
           'RELIABLE_KEEP_ALL', 'SERVICES', 'TRANSIENT_LOCAL_TOPOLOGY', 'backend_name',
           'run_node', *_BACKEND_NAMES]


def backend_name() -> str:
    """``'rclpy'`` or ``'cyclonedds'`` (see :func:`.backend.select`)."""
    from hlwnet_ros.middleware.backend import load
    return load().NAME


_resolved = {}
"""``(HLWNET_MIDDLEWARE value, name) -> object``: what each lookup found."""


def __getattr__(name):
    if name in _BACKEND_NAMES:
        import os
        from hlwnet_ros.middleware.backend import ENV, load
        key = (os.environ.get(ENV), name)
        if key not in _resolved:
            _resolved[key] = getattr(load(), name)
        return _resolved[key]
    if name == 'run_node':
        from hlwnet_ros.middleware.entry import run_node
        return run_node
    raise AttributeError(f'module {__name__!r} has no attribute {name!r}')
