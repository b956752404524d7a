"""ROS 2 service introspection (Jazzy): every call as four events on ``<service>/_service_event``.

With introspection on, a client publishes ``REQUEST_SENT`` and ``RESPONSE_RECEIVED`` and a
server ``REQUEST_RECEIVED`` and ``RESPONSE_SENT``, each a ``pkg/srv/Name_Event``: a
``service_msgs/ServiceEventInfo`` (event type, stamp from the clock it was configured
with, the client's GID, the request's sequence number) and, in the ``CONTENTS`` state, the
request or the response (a sequence of at most one). This is what ``ros2 service echo``
shows and ``ros2 bag record --all-services`` records; the graph's recorder records it too.

:func:`configure` is the one call node code makes, on either backend::

    srv = node.create_service(AdmitHandover, '/ap_3/admit_handover', on_admit)
    configure(node, srv)                      # CONTENTS, EVENT_QOS, the node's clock

On rclpy it is rclpy's own ``configure_introspection`` (given rclpy's clock, QoS profile
and state); on the Cyclone backend the service and client implement the same method
(:mod:`.cyclone_backend.introspection`).
"""

import enum

EVENT_SUFFIX = '/_service_event'
"""rcl's ``RCL_SERVICE_INTROSPECTION_TOPIC_POSTFIX``."""

REQUEST_SENT, REQUEST_RECEIVED, RESPONSE_SENT, RESPONSE_RECEIVED = range(4)
"""``service_msgs/msg/ServiceEventInfo`` event types."""

REQUEST_EVENTS = (REQUEST_SENT, REQUEST_RECEIVED)
"""Events that carry the request (the others carry the response)."""


class ServiceIntrospectionState(enum.IntEnum):
    """rclpy's ``rclpy.service_introspection.ServiceIntrospectionState`` values."""

    OFF = 0
    METADATA = 1
    CONTENTS = 2


def event_topic(service_name: str) -> str:
    """The introspection topic of a (fully qualified) service name."""
    return service_name.rstrip('/') + EVENT_SUFFIX


def event_qos():
    """The event publishers' QoS: reliable keep-all, like the graph's service topics.

    rcl's default is reliable keep-last(10); keep-all so that a burst of calls to one AP is
    never overwritten before the recorder (a keep-all reader) has it.
    """
    from hlwnet_ros.middleware.qos import SERVICES
    return SERVICES


def configure(node, entity, state=ServiceIntrospectionState.CONTENTS) -> None:
    """Turn introspection of ``entity`` (a service or client of ``node``) to ``state``.

    Args:
        node: the middleware node that created ``entity``.
        entity: what ``create_service`` or ``create_client`` returned.
        state: a :class:`ServiceIntrospectionState` (default ``CONTENTS``).
    """
    state = ServiceIntrospectionState(int(state))
    import sys
    rclpy_backend = sys.modules.get('hlwnet_ros.middleware.rclpy_backend')
    if rclpy_backend is None or not isinstance(node, rclpy_backend.RclpyNode):
        # the Cyclone backend: rclpy's method, our types
        entity.configure_introspection(node.get_clock(), event_qos(), state)
        return
    from rclpy.service_introspection import ServiceIntrospectionState as RosState
    entity.configure_introspection(node.get_clock(), rclpy_backend.to_profile(event_qos()),
                                   RosState(int(state)))
