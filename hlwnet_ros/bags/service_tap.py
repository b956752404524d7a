"""Listen to a service's requests and replies without taking part in it (for the recorder).

A ROS 2 service ``/s`` is two DDS topics, ``rq/sRequest`` and ``rr/sReply``; a reader on
each sees every call and every answer. :class:`ServiceTap` creates those two readers on
the node's participant and hands each sample to a callback as plain CDR of the request or
response type (rmw_cyclonedds' 16-byte request header removed, see
:func:`~hlwnet_ros.bags.writer.strip_request_header`), ready for
:meth:`~hlwnet_ros.bags.writer.BagRecorder.write` on the topics that
:meth:`~hlwnet_ros.bags.writer.BagRecorder.add_service` declared::

    req, rep = recorder.add_service('/ap_3/admit_handover', 'hlwnet_msgs/srv/AdmitHandover')
    tap = ServiceTap(node, 'hlwnet_msgs/srv/AdmitHandover', '/ap_3/admit_handover',
                     lambda data: recorder.write(req, data),
                     lambda data: recorder.write(rep, data))

The readers carry no ``clientid``/``serviceid`` USER_DATA, so they never make a client think
a server is there, nor hold a server's replies back. Cyclone DDS backend only (rclpy offers
no reader on service topics; ROS 2 records services through service introspection).
"""

from hlwnet_ros.bags.writer import strip_request_header
from hlwnet_ros.errors import HlwnetError


class ServiceTap:
    """Raw readers on the request and reply topics of one service.

    Args:
        node: a Cyclone DDS backend node (its participant and spin loop are used).
        srv_type: ``pkg/srv/Name`` or a service type object.
        service_name: the service (resolved against the node).
        on_request: ``on_request(cdr_bytes)`` for every request.
        on_response: ``on_response(cdr_bytes)`` for every reply.

    Raises:
        HlwnetError: the node is not on the Cyclone DDS backend.
    """

    def __init__(self, node, srv_type, service_name, on_request, on_response):
        ctx = getattr(node, 'context', None)
        if ctx is None or not hasattr(ctx, 'add_handler'):
            raise HlwnetError('recording service traffic needs the Cyclone DDS backend '
                              '(HLWNET_MIDDLEWARE=cyclonedds)')
        from cyclonedds.core import ReadCondition
        from cyclonedds.sub import DataReader
        from hlwnet_ros.middleware.cyclone_backend.entities import ANY_STATE, dds_qos
        from hlwnet_ros.middleware.names import dds_service_topics
        from hlwnet_ros.middleware.qos import SERVICES
        srv = ctx.registry.service_type(srv_type) if isinstance(srv_type, str) else srv_type
        self.service_name = node.resolve_service_name(service_name)
        self.received = [0, 0]
        """Requests and replies seen."""
        self._ctx = ctx
        self._readers, self._keys = [], []
        user_data = f'typehash={srv.type_hash};'
        legs = zip(dds_service_topics(self.service_name),
                   (srv.Request.__msgtype__, srv.Response.__msgtype__),
                   (on_request, on_response))
        for index, (dds_name, typename, callback) in enumerate(legs):
            topic = ctx.topic(dds_name, typename, request_header=True)
            reader = DataReader(ctx.participant, topic, qos=dds_qos(SERVICES, user_data))
            condition = ReadCondition(reader, ANY_STATE)
            self._readers.append((reader, condition))  # keep them alive
            handler = self._handler(reader, index, callback)
            self._keys.append(ctx.add_handler(condition, handler))

    def _handler(self, reader, index, callback):
        from cyclonedds._clayer import ddspy_take
        from hlwnet_ros.middleware.cyclone_backend.entities import ANY_STATE, TAKE_BATCH

        def take():
            samples = ddspy_take(reader._ref, ANY_STATE, TAKE_BATCH)
            if isinstance(samples, int):
                return
            for data, info in samples:
                if info.valid_data and len(data) >= 20:
                    self.received[index] += 1
                    callback(strip_request_header(data))
        return take

    def destroy(self) -> None:
        """Stop listening and delete the readers."""
        for key in self._keys:
            self._ctx.remove_handler(key)
        for reader, _ in self._readers:
            reader._delete(reader._ref)
        self._keys, self._readers = [], []
