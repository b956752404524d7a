"""Make the graph's ``metrics_recorder`` write the whole run into a bag.

:func:`record_graph` is the one call the recorder node (or whoever builds it) needs: it
opens a :class:`~.writer.BagRecorder` in the run's output folder, adds a
:class:`~.sink.BagSink` to the recorder (the topics it follows already: topology,
throughput, snapshot, feedback, assignments, handover events, step reports, AP states),
subscribes raw (keep-all) to the rest of the graph's topics (``/clock``, every
``/ue_<k>/channel_state``, ``/hlwnet/ues_done``; the node writes its own
``/hlwnet/metrics``) and to the service introspection topic
``<service>/_service_event`` of every AP service, where the APs and the UE agents publish
their calls when a bag is recorded (:mod:`hlwnet_ros.middleware.service_introspection`),
as ``ros2 bag record --all-services`` records them. The node's ``close`` of its sinks then
finalises the bag; put ``sink.report`` (counts and lost messages) into ``summary.json``.
:func:`services_unmatched` says which services' event publishers (the AP's) the recorder
has not discovered yet (it holds the run's start until it has, so the bag has the first
calls too).
"""

from hlwnet_ros.bags.sink import BagSink
from hlwnet_ros.bags.writer import BagRecorder
from hlwnet_ros.middleware.names import endpoint_node_name


def record_graph(node, path, n_ues, n_aps, services=True, visualizer=False,
                 **recorder_options) -> BagSink:
    """Record the run the recorder ``node`` follows into the bag folder ``path``.

    Args:
        node: the ``MetricsRecorder`` node (has ``add_sink``).
        path: bag folder (the run's output folder is fine).
        n_ues: UEs of the run.
        n_aps: APs of the run.
        services: also record every AP service's introspection events.
        visualizer: also record the visualizer's topics (markers, poses, satisfaction);
            ``sink.last_frame_ns`` is then the sim stamp of the last ``/hlwnet/ue_poses``.
        **recorder_options: passed to :class:`~.writer.BagRecorder`.

    Returns:
        The sink (``sink.report`` after the node closed it).
    """
    from hlwnet_ros.nodes import topics as t
    qos = dict(t.QOS)
    qos.update({t.channel_state(k): t.CHANNEL_STATE_QOS for k in range(n_ues)})
    qos.update({t.ap_state(a): t.AP_STATE_QOS for a in range(n_aps)})
    rec = BagRecorder(path, **recorder_options)
    sink = BagSink(rec, qos_of=qos.get)
    node.add_sink(sink)
    # /hlwnet/metrics is the recorder's own: it writes each one as it publishes it
    raw = {t.CLOCK: t.CLOCK_TYPE, t.UES_DONE: t.TYPES[t.UES_DONE]}
    raw.update({t.channel_state(k): t.CHANNEL_STATE_TYPE for k in range(n_ues)})
    if visualizer:
        raw.update({topic: t.TYPES[topic] for topic in t.VISUALIZER_TOPICS})
    sink.last_frame_ns = None
    for topic, typename in raw.items():
        rec.add_topic(topic, typename, qos.get(topic))
        write = _frame_writer(rec, topic, sink) if topic == t.UE_POSES else _writer(rec, topic)
        node.create_subscription(typename, topic, write, t.RECORDER_QOS, raw=True)
    if services:
        _service_events(node, rec, n_aps, t)
    return sink


def _writer(rec, topic):
    def write(data):
        if not rec.closed:
            rec.write(topic, data)
    return write


def _frame_writer(rec, topic, sink):
    """A writer that also keeps the header stamp of the last frame (``sink.last_frame_ns``)."""
    import struct
    stamp = struct.Struct('<iI')  # std_msgs/Header first: stamp.sec, stamp.nanosec

    def write(data):
        if not rec.closed:
            rec.write(topic, data)
            sec, nanosec = stamp.unpack_from(data, 4)
            sink.last_frame_ns = max(sink.last_frame_ns or 0, sec * 1_000_000_000 + nanosec)
    return write


def _service_events(node, rec, n_aps, t):
    import hlwnet_ros.middleware as mw
    watched = []
    for a in range(n_aps):
        for name, srv in ((t.admit_service(a), t.ADMIT_TYPE),
                          (t.release_service(a), t.RELEASE_TYPE),
                          (t.interval_service(a), t.INTERVAL_TYPE)):
            topic = rec.add_service(name, srv)
            event_type = mw.get_service_type(srv).Event  # the backend's class (rosidl's)
            node.create_subscription(event_type, topic, _writer(rec, topic), t.RECORDER_QOS,
                                     raw=True)
            watched.append((name, topic, t.ap_node(a)))
    node._hlwnet_service_events = watched


def services_unmatched(node) -> list:
    """The recorded services whose server's event publisher the recorder has not seen yet."""
    out = []
    for name, topic, server in getattr(node, '_hlwnet_service_events', []):
        infos = node.get_publishers_info_by_topic(topic)
        if not any(endpoint_node_name(info) == server for info in infos):
            out.append(name)
    return out
