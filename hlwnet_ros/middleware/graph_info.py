"""The ROS 2 graph on Cyclone DDS: ``ros_discovery_info`` and a discovery cache.

ROS tools learn topics, types and endpoints from DDS builtin discovery, but node names
only from the ``ros_discovery_info`` topic (type ``rmw_dds_common/msg/
ParticipantEntitiesInfo``, reliable, transient-local, keep-last 1, no ``rt/`` prefix): each
participant publishes its full node list with the 16-byte GUIDs of every node's readers
and writers, again after every change. :class:`ParticipantInfo` does that for this process
(so ``ros2 node list`` names our nodes); :class:`GraphCache` reads the same information
from everyone (for ``count_publishers``, node lists and the orchestrator's "all matched"
check). The cache is created only when a node asks, so plain agents pay nothing for it.
"""

from cyclonedds._clayer import ddspy_take
from cyclonedds.builtin import (BuiltinDataReader, BuiltinTopicDcpsParticipant,
                                BuiltinTopicDcpsPublication, BuiltinTopicDcpsSubscription)
from cyclonedds.core import InstanceState
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader

from hlwnet_ros.middleware.cdr import CdrError
from hlwnet_ros.middleware.cyclone_backend.entities import ANY_STATE, dds_qos, write_bytes
from hlwnet_ros.middleware.names import ros_name_of
from hlwnet_ros.middleware.qos import QoS

TOPIC = 'ros_discovery_info'
TYPE = 'rmw_dds_common/msg/ParticipantEntitiesInfo'
WRITER_QOS = QoS('reliable', 'transient_local', 'keep_last', 1)
READER_QOS = QoS('reliable', 'transient_local', 'keep_all', 1)
"""Keep-all: the topic is keyless, so keep-last(1) would hold one sample for all peers."""
_BATCH = 1024


class ParticipantInfo:
    """Publishes this participant's ``ros_discovery_info`` when its nodes change."""

    def __init__(self, ctx):
        reg = ctx.registry
        self._ctx = ctx
        self._info = reg.message_class(TYPE)
        self._node_info = reg.message_class('rmw_dds_common/msg/NodeEntitiesInfo')
        self._gid = reg.message_class('rmw_dds_common/msg/Gid')
        topic = ctx.topic(TOPIC, TYPE)
        user_data = f'typehash={reg.type_hash(TYPE)};'
        self._writer = DataWriter(ctx.participant, topic,
                                  qos=dds_qos(WRITER_QOS, user_data, writer=True))
        self.participant_gid = ctx.participant.guid.bytes
        self._dirty = True

    def mark_dirty(self) -> None:
        """Republish at the next :meth:`flush` (the loop flushes before every wait)."""
        self._dirty = True

    def flush(self) -> None:
        """Publish the current node list if it changed."""
        if not self._dirty or not self._ctx.ok:
            return
        self._dirty = False
        entries = []
        for node in self._ctx.nodes:
            readers, writers = node.endpoint_gids()
            entries.append(self._node_info(
                node_namespace=node.get_namespace(), node_name=node.get_name(),
                reader_gid_seq=[self._gid(data=g) for g in readers],
                writer_gid_seq=[self._gid(data=g) for g in writers]))
        msg = self._info(gid=self._gid(data=self.participant_gid),
                         node_entities_info_seq=entries)
        write_bytes(self._writer._ref, msg.serialize(), TOPIC)


class GraphCache:
    """What discovery knows about the domain: endpoints, participants, node names."""

    def __init__(self, ctx):
        reg = ctx.registry
        self._info_type = reg.message_class(TYPE)
        part = ctx.participant
        self._pub_reader = BuiltinDataReader(part, BuiltinTopicDcpsPublication)
        self._sub_reader = BuiltinDataReader(part, BuiltinTopicDcpsSubscription)
        self._part_reader = BuiltinDataReader(part, BuiltinTopicDcpsParticipant)
        user_data = f'typehash={reg.type_hash(TYPE)};'
        self._info_reader = DataReader(part, ctx.topic(TOPIC, TYPE),
                                       qos=dds_qos(READER_QOS, user_data))
        self.writers = {}
        """Endpoint GUID bytes -> (DDS topic, DDS type, participant GUID bytes, DDS QoS)."""
        self.readers = {}
        self.participants = set()
        self._nodes = {}
        self._owner = {}

    def refresh(self) -> None:
        """Take everything discovery reported since the last call."""
        self._take_endpoints(self._pub_reader, self.writers)
        self._take_endpoints(self._sub_reader, self.readers)
        for sample in _take_all(self._part_reader):
            key = sample.key.bytes
            if sample.sample_info.instance_state == InstanceState.Alive:
                self.participants.add(key)
            else:
                self.participants.discard(key)
                self._nodes.pop(key, None)
        for msg in _take_discovery_info(self._info_reader, self._info_type):
            self._nodes[bytes(msg.gid.data)] = [
                (n.node_name, n.node_namespace) for n in msg.node_entities_info_seq]
            for n in msg.node_entities_info_seq:
                for g in list(n.reader_gid_seq) + list(n.writer_gid_seq):
                    owners = self._owner.setdefault(bytes(g.data), [])
                    if (n.node_name, n.node_namespace) not in owners:
                        owners.append((n.node_name, n.node_namespace))

    @staticmethod
    def _take_endpoints(reader, table):
        for sample in _take_all(reader):
            key = sample.key.bytes
            if sample.sample_info.instance_state == InstanceState.Alive and sample.topic_name:
                table[key] = (sample.topic_name, sample.type_name, sample.participant_key.bytes,
                              sample.qos)
            else:
                table.pop(key, None)

    def count(self, dds_topic: str, writers: bool) -> int:
        """Endpoints on ``dds_topic`` (writers or readers)."""
        self.refresh()
        table = self.writers if writers else self.readers
        return sum(1 for topic, *_ in table.values() if topic == dds_topic)

    def node_names_and_namespaces(self):
        """``[(name, namespace)]`` of the nodes of every live participant."""
        self.refresh()
        out = []
        for gid, nodes in self._nodes.items():
            if gid in self.participants:
                out.extend(nodes)
        return sorted(out, key=lambda item: (item[1], item[0]))

    def topic_names_and_types(self):
        """``[(ROS topic, [ROS types])]`` over every writer and reader."""
        self.refresh()
        found = {}
        for topic, dds_type, *_ in list(self.writers.values()) + list(self.readers.values()):
            ros = ros_name_of(topic)
            if ros and ros[0] == 'topic':
                found.setdefault(ros[1], set()).add(_ros_type(dds_type))
        return sorted((name, sorted(types)) for name, types in found.items())

    def endpoints_info(self, dds_topic: str, writers: bool) -> list:
        """Endpoints on ``dds_topic``: dicts of node name/namespace, ROS type and QoS.

        Like rclpy's ``get_publishers_info_by_topic``; the node is ``_NODE_NAME_UNKNOWN_``
        for endpoints no ``ros_discovery_info`` lists (bare DDS applications).
        """
        self.refresh()
        table = self.writers if writers else self.readers
        out = []
        unknown = [('_NODE_NAME_UNKNOWN_', '_NODE_NAMESPACE_UNKNOWN_')]
        for gid, (topic, dds_type, _, endpoint_qos) in table.items():
            if topic != dds_topic:
                continue
            # one shared endpoint (a process's /clock reader) may serve several nodes
            for name, namespace in self._owner.get(gid) or unknown:
                out.append(TopicEndpointInfo(node_name=name, node_namespace=namespace,
                                             topic_type=_ros_type(dds_type),
                                             qos=ros_qos(endpoint_qos), endpoint_gid=gid))
        return out


class TopicEndpointInfo(dict):
    """One endpoint, read as rclpy's ``TopicEndpointInfo`` or as a dict.

    Attributes under rclpy's names: ``node_name``, ``node_namespace``, ``topic_type``,
    ``qos_profile`` (here a :class:`~hlwnet_ros.middleware.qos.QoS`, or ``None``) and
    ``endpoint_gid`` (the DDS GUID); the same values under the keys ``node_name``,
    ``node_namespace``, ``topic_type``, ``qos`` and ``endpoint_gid``.
    """

    __slots__ = ()

    @property
    def node_name(self) -> str:
        """The owning node's name."""
        return self['node_name']

    @property
    def node_namespace(self) -> str:
        """The owning node's namespace."""
        return self['node_namespace']

    @property
    def topic_type(self) -> str:
        """The ROS type name."""
        return self['topic_type']

    @property
    def qos_profile(self):
        """The endpoint's QoS."""
        return self['qos']

    @property
    def endpoint_gid(self):
        """The endpoint's DDS GUID (rclpy gives a list of bytes; here the GUID itself)."""
        return self['endpoint_gid']


def ros_qos(dds_qos) -> QoS:
    """The :class:`QoS` profile of a discovered endpoint's DDS QoS."""
    from cyclonedds.qos import Policy
    try:
        reliable = isinstance(dds_qos[Policy.Reliability], Policy.Reliability.Reliable)
        transient = dds_qos[Policy.Durability] == Policy.Durability.TransientLocal
        history = dds_qos[Policy.History]
    except (KeyError, TypeError):
        return None
    keep_all = history == Policy.History.KeepAll
    return QoS('reliable' if reliable else 'best_effort',
               'transient_local' if transient else 'volatile',
               'keep_all' if keep_all else 'keep_last',
               1 if keep_all else int(history.depth))


def _take_all(reader):
    out = []
    while True:
        batch = reader.take(_BATCH)
        out.extend(batch)
        if len(batch) < _BATCH:
            return out


def _take_discovery_info(reader, info_type):
    """The ``ros_discovery_info`` samples ``reader`` holds, decoded (undecodable ones skipped)."""
    samples = ddspy_take(reader._ref, ANY_STATE, _BATCH)
    for data, info in ([] if isinstance(samples, int) else samples):
        if not info.valid_data:
            continue
        try:
            msg = info_type.deserialize(data)
        except CdrError:
            continue
        yield msg


def _ros_type(dds_type: str) -> str:
    """``pkg::msg::dds_::Name_`` -> ``pkg/msg/Name``."""
    parts = dds_type.split('::')
    if len(parts) == 4 and parts[2] == 'dds_' and parts[3].endswith('_'):
        return f'{parts[0]}/{parts[1]}/{parts[3][:-1]}'
    return dds_type


class NodeWriters:
    """Which node announced which writer: ``ros_discovery_info`` alone, first claim kept.

    A graph node asks :meth:`node_of` for the writer of each sample it takes (the Cyclone
    backend knows it: the sample's publication handle is the remote writer's GUID). The
    answer is the node that announced that writer GUID in its participant's
    ``ros_discovery_info``, believed only when

    * the writer's GUID prefix is the announcing participant's (a participant can list
      only its own writers), and
    * that participant was the first to announce the node's name (the graph's nodes are
      discovered before its first step, and ``hlwnet run`` refuses a domain where a graph
      already lives, so a participant claiming ``ue_0`` later is an impostor: its writers
      map to no node).

    Why discovery data and not "the first writer seen for a sender": that would let a
    forger who sends first own the sender; here a forger must come before the whole graph,
    which the domain guard refuses. Only the one reader of ``ros_discovery_info`` per
    process is created (not the builtin-topic readers of :class:`GraphCache`).
    """

    def __init__(self, ctx):
        reg = ctx.registry
        self._info_type = reg.message_class(TYPE)
        user_data = f'typehash={reg.type_hash(TYPE)};'
        self._reader = DataReader(ctx.participant, ctx.topic(TOPIC, TYPE),
                                  qos=dds_qos(READER_QOS, user_data))
        self._claims = {}
        """``(name, namespace)`` -> GUID prefix (12 bytes) of the first participant naming it."""
        self._writers = {}
        """GUID prefix -> ``{writer GUID: (name, namespace)}`` of that participant's last list."""

    def refresh(self) -> bool:
        """Take what ``ros_discovery_info`` brought; whether anything came."""
        came = False
        for msg in _take_discovery_info(self._reader, self._info_type):
            came = True
            prefix = bytes(msg.gid.data)[:12]
            writers = {}
            for n in msg.node_entities_info_seq:
                node = (n.node_name, n.node_namespace)
                self._claims.setdefault(node, prefix)
                for g in n.writer_gid_seq:
                    gid = bytes(g.data)[:16]
                    if gid[:12] == prefix:  # a participant vouches for its own writers only
                        writers.setdefault(gid, node)
            self._writers[prefix] = writers
        return came

    def node_of(self, guid):
        """``(name, namespace)`` that announced writer ``guid`` (bytes), or ``None``.

        ``None`` also for a writer of a participant that announced a name another
        participant had announced first.
        """
        if guid is None:
            return None
        guid = bytes(guid)[:16]
        node = self._writers.get(guid[:12], {}).get(guid)
        if node is None and self.refresh():
            node = self._writers.get(guid[:12], {}).get(guid)
        if node is None or self._claims.get(node) != guid[:12]:
            return None
        return node
