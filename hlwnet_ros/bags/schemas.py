"""``ros2msg`` schema text and type hashes of the types a bag carries.

rosbag2 stores with each MCAP schema the *complete* message definition: the type's own
``.msg`` text first, then every type it uses (recursively), each after a line of 80 ``=``
and a line ``MSG: pkg/msg/Name`` (rosbag2 docs/message_definition_encoding.md). Project
types (``hlwnet_msgs``) keep the text of their files in ``msg_schemas/``, comments
included; standard Jazzy types get the text rosbags generates from its typestore. Service
halves (``pkg/srv/Name_Request`` / ``_Response``) are the two parts of the ``.srv`` file.

Service traffic is recorded as Jazzy's service introspection writes it: topics
``<service>/_service_event`` of type ``pkg/srv/Name_Event``. rosbag2 stores the raw
``.srv`` text as the schema of those channels, which no ``ros2msg`` decoder can use
(ros2/rosbag2 issue 2365); here the schema is the ``_Event`` message itself::

    service_msgs/ServiceEventInfo info
    pkg/Name_Request[<=1] request
    pkg/Name_Response[<=1] response
    ================================================================================
    MSG: service_msgs/msg/ServiceEventInfo
    ...
    ================================================================================
    MSG: pkg/Name_Request
    ...

The halves' sections are named ``pkg/Name_Request`` (no ``srv/``), the way the fields
refer to them, so parsers that file every definition under ``pkg/msg/`` (rosbags) or match
by ``pkg/Name`` (mcap_ros2, Foxglove) resolve them alike.

Bags of earlier versions recorded the halves as plain topics ``<service>/request`` and
``/response`` under the names ``pkg/msg/Name_Request`` / ``_Response``; :func:`real_type`
maps such an alias back to the service half, so they still read.

Type hashes come from our registry (RIHS01, as rosidl computes them), never from rosbags
(which hashes ``char`` fields wrongly); an alias is hashed under its own name, as rosbags
checks it.
"""

from hlwnet_ros.errors import BagError

SEPARATOR = '=' * 80
"""The line between two definitions of a ``ros2msg`` schema."""

ENCODING = 'ros2msg'
"""MCAP schema encoding of every schema we write."""


HALVES = ('_Request', '_Response')


def service_half_alias(srv_type, half) -> str:
    """Bag type of one half of a service: ``pkg/srv/Name`` -> ``pkg/msg/Name_Request``."""
    pkg, _, name = srv_type.split('/')
    return f'{pkg}/msg/{name}{half}'


def real_type(registry, typename) -> str:
    """The registry's name of a bag type (``pkg/msg/Name_Request`` -> ``pkg/srv/...``)."""
    pkg, kind, name = typename.split('/')
    if kind == 'msg' and typename not in registry.typestore.fielddefs:
        for half in HALVES:
            base = name[:-len(half)]
            if name.endswith(half) and f'{pkg}/srv/{base}' in registry.services:
                return f'{pkg}/srv/{name}'
    return typename


def _project_text(registry, typename):
    """``.msg`` text of a project type (or a half of a ``.srv``), or ``None``."""
    from hlwnet_ros.middleware.msg_types import PACKAGE, split_srv
    pkg, kind, name = typename.split('/')
    if pkg != PACKAGE:
        return None
    if kind == 'msg':
        path = registry.folder / 'msg' / f'{name}.msg'
        return path.read_text() if path.is_file() else None
    base, _, half = name.rpartition('_')
    path = registry.folder / 'srv' / f'{base}.srv'
    if kind != 'srv' or half not in ('Request', 'Response') or not path.is_file():
        return None
    request, response = split_srv(path.read_text())
    return request if half == 'Request' else response


def _event_text(registry, typename):
    """``.msg`` text of a service's ``pkg/srv/Name_Event``, or ``None``."""
    pkg, kind, name = typename.split('/')
    if kind != 'srv' or not name.endswith('_Event') or \
            f'{pkg}/srv/{name[:-len("_Event")]}' not in registry.services:
        return None
    base = name[:-len('_Event')]
    return (f'service_msgs/ServiceEventInfo info\n'
            f'{pkg}/{base}_Request[<=1] request\n'
            f'{pkg}/{base}_Response[<=1] response\n')


def section_name(typename) -> str:
    """The ``MSG:`` name of a nested definition (service halves as ``pkg/Name``)."""
    pkg, kind, name = typename.split('/')
    return f'{pkg}/{name}' if kind == 'srv' else typename


def own_text(registry, typename) -> str:
    """The definition of ``typename`` alone (no dependencies)."""
    typename = real_type(registry, typename)
    text = _project_text(registry, typename) or _event_text(registry, typename)
    if text is None:
        try:
            full, _ = registry.typestore.generate_msgdef(typename, ros_version=2)
        except Exception as exc:  # noqa: BLE001 - rosbags raises several kinds
            raise BagError(f'no message definition for {typename!r}: {exc}') from None
        text = full.split(SEPARATOR)[0]
    return text.rstrip('\n') + '\n'


def dependencies(registry, typename):
    """Nested message types of ``typename``, depth first, each once, itself excluded."""
    seen, order = {typename}, []

    def visit(name):
        for _, ftype in registry.fields(name):
            if ftype.kind == 'msg' and ftype.name not in seen:
                seen.add(ftype.name)
                order.append(ftype.name)
                visit(ftype.name)
    visit(real_type(registry, typename))
    return order


def msgdef(registry, typename) -> str:
    """The complete ``ros2msg`` definition of ``typename`` as rosbag2 writes it."""
    parts = [own_text(registry, typename)]
    for dep in dependencies(registry, typename):
        parts.append(f'{SEPARATOR}\nMSG: {section_name(dep)}\n{own_text(registry, dep)}')
    return ''.join(parts)


def type_hash(registry, typename) -> str:
    """RIHS01 hash of ``typename`` (our registry's, correct for ``char`` fields too)."""
    real = real_type(registry, typename)
    if real == typename:
        return registry.type_hash(typename)
    from hlwnet_ros.middleware.type_hash import rihs01
    return rihs01(typename, lambda name: registry.fields(real if name == typename else name))
