"""ROS 2 names: validation, resolution against a node, and the DDS names they map to.

Topic ``/ue_7/channel_state`` is the DDS topic ``rt/ue_7/channel_state``; service
``/ap_3/admit_handover`` is the request topic ``rq/ap_3/admit_handoverRequest`` and the reply
topic ``rr/ap_3/admit_handoverReply`` (rmw_cyclonedds and rmw_fastrtps, Jazzy).
"""

import re

from hlwnet_ros.errors import ConfigError

_TOKEN = re.compile(r'[A-Za-z_][A-Za-z0-9_]*')
_NODE_NAME = re.compile(r'[A-Za-z_][A-Za-z0-9_]*')

TOPIC_PREFIX = 'rt'
REQUEST_PREFIX = 'rq'
REPLY_PREFIX = 'rr'


def check_node_name(name: str) -> str:
    """Return ``name`` if it is a valid ROS 2 node name, else raise ConfigError."""
    if not isinstance(name, str) or not _NODE_NAME.fullmatch(name):
        raise ConfigError(f'invalid node name {name!r}: letters, digits and _, not starting '
                          'with a digit')
    return name


def check_namespace(namespace: str) -> str:
    """Normalise and validate a namespace: ``''`` or ``'ns'`` -> ``'/'`` or ``'/ns'``."""
    ns = '/' + (namespace or '').strip('/')
    if ns != '/':
        for token in ns[1:].split('/'):
            if not _TOKEN.fullmatch(token):
                raise ConfigError(f'invalid namespace {namespace!r}: token {token!r}')
    return ns


def fully_qualified_node_name(namespace: str, name: str) -> str:
    """``'/'``, ``'ap_3'`` -> ``'/ap_3'``; ``'/aps'``, ``'ap_3'`` -> ``'/aps/ap_3'``."""
    return f'{namespace.rstrip("/")}/{name}'


def resolve(name: str, namespace: str = '/', node_name: str = '', remaps=()) -> str:
    """Fully qualified topic/service name of ``name`` as seen by a node.

    Relative names are resolved against ``namespace``; ``~`` is the node's own name;
    ``remaps`` (``(node_or_None, from, to)``) apply to the name as written or resolved.

    Raises:
        ConfigError: the name is not a valid ROS 2 topic or service name.
    """
    resolved = _expand(name, namespace, node_name)
    for node, source, target in remaps:
        if node not in (None, node_name):
            continue
        if source in (name, resolved) or _expand(source, namespace, node_name) == resolved:
            return _expand(target, namespace, node_name)
    return resolved


def _expand(name, namespace, node_name):
    if not isinstance(name, str) or not name or name.endswith('/') and name != '/':
        raise ConfigError(f'invalid topic or service name {name!r}')
    if name.startswith('~'):
        name = fully_qualified_node_name(namespace, node_name) + name[1:]
    elif not name.startswith('/'):
        name = namespace.rstrip('/') + '/' + name
    for token in name[1:].split('/'):
        if not _TOKEN.fullmatch(token):
            raise ConfigError(f'invalid topic or service name {name!r}: token {token!r}')
    return name


def dds_topic(fq_name: str) -> str:
    """DDS topic of a ROS topic: ``/clock`` -> ``rt/clock``."""
    return TOPIC_PREFIX + fq_name


def dds_service_topics(fq_name: str):
    """``(request topic, reply topic)`` of a ROS service."""
    return REQUEST_PREFIX + fq_name + 'Request', REPLY_PREFIX + fq_name + 'Reply'


def ros_name_of(dds_name: str):
    """``('topic'|'service_request'|'service_reply', ROS name)`` or ``None``."""
    if dds_name.startswith(TOPIC_PREFIX + '/'):
        return 'topic', dds_name[len(TOPIC_PREFIX):]
    if dds_name.startswith(REQUEST_PREFIX + '/') and dds_name.endswith('Request'):
        return 'service_request', dds_name[len(REQUEST_PREFIX):-len('Request')]
    if dds_name.startswith(REPLY_PREFIX + '/') and dds_name.endswith('Reply'):
        return 'service_reply', dds_name[len(REPLY_PREFIX):-len('Reply')]
    return None


UNKNOWN_NODE = '_NODE_NAME_UNKNOWN_'
"""The node name discovery gives an endpoint no node owns (a bare DDS reader)."""


def endpoint_node_name(info) -> str:
    """The node name of one ``get_*_info_by_topic`` entry (an rclpy object or a dict)."""
    return info['node_name'] if isinstance(info, dict) else info.node_name
