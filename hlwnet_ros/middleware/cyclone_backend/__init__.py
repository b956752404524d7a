"""The Cyclone DDS backend: ROS 2 wire-compatible nodes without a ROS installation."""

from hlwnet_ros.middleware.cyclone_backend.node import Node
from hlwnet_ros.middleware.cyclone_backend.runtime import (get_context, init, ok, shutdown,
                                                           spin, spin_once,
                                                           spin_until_future_complete)
from hlwnet_ros.middleware.msg_types import get_message_type, get_service_type
from hlwnet_ros.middleware.param_checks import (FloatingPointRange, IntegerRange,
                                                ParameterDescriptor)

NAME = 'cyclonedds'

__all__ = ['NAME', 'FloatingPointRange', 'IntegerRange', 'Node', 'ParameterDescriptor',
           'get_context', 'get_message_type', 'get_service_type', 'init', 'ok', 'shutdown',
           'spin', 'spin_once', 'spin_until_future_complete']
