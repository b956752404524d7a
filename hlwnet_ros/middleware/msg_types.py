"""Message and service types of the graph, built at run time from the ``.msg``/``.srv`` files.

``msg_schemas/`` (the ROS 2 interface package ``hlwnet_msgs``) is the single source of truth:
the same files give rosidl its C/C++/Python types in a colcon build, and here, without ROS,
they are parsed with rosbags into a typestore (which also knows the standard Jazzy types:
``builtin_interfaces``, ``rosgraph_msgs``, ``std_msgs``, ``rmw_dds_common``, ...). From the
typestore come the Python message classes (:mod:`.msg_classes`), their CDR codecs
(:mod:`.cdr`), the RIHS01 type hashes, the DDS type names and the ``ros2msg`` definitions
that bags carry.

A ``.srv`` file gives ``Name_Request``, ``Name_Response`` and ``Name_Event`` (as rosidl
generates them) plus the composite ``pkg/srv/Name`` whose RIHS01 hash is the service's.
"""

import functools
from pathlib import Path

from hlwnet_ros.errors import HlwnetError
from hlwnet_ros.middleware.cdr import CodecBuilder, FieldType
from hlwnet_ros.middleware.msg_classes import make_message_class
from hlwnet_ros.middleware.type_hash import rihs01

PACKAGE = 'hlwnet_msgs'
"""Name of the interface package in ``msg_schemas/``."""

EMPTY_MEMBER = 'structure_needs_at_least_one_member'
"""The ``uint8`` member rosidl gives an empty message (IDL structs cannot be empty)."""

SERVICE_EVENT_INFO = 'service_msgs/msg/ServiceEventInfo'


def schema_dir() -> Path:
    """Folder holding ``msg/*.msg`` and ``srv/*.srv`` of ``hlwnet_msgs``.

    Uses :func:`hlwnet_ros.resources.msg_schema_dir` (source tree, ``pip install .``,
    install prefixes) and falls back to ``msg_schemas/`` beside the package folder.
    """
    from hlwnet_ros import resources
    try:
        return resources.msg_schema_dir()
    except HlwnetError:
        fallback = resources.PACKAGE_DIR.parent / 'msg_schemas'
        if any(fallback.glob('msg/*.msg')):
            return fallback
        raise


def split_srv(text: str):
    """``(request text, response text)`` of a ``.srv`` file (separated by a ``---`` line)."""
    lines = text.splitlines()
    cut = [i for i, line in enumerate(lines) if line.strip() == '---']
    if len(cut) != 1:
        raise HlwnetError(f'a .srv file needs exactly one "---" line, found {len(cut)}')
    return '\n'.join(lines[:cut[0]]) + '\n', '\n'.join(lines[cut[0] + 1:]) + '\n'


def normalize(name: str, kind: str = 'msg') -> str:
    """``pkg/Name`` -> ``pkg/msg/Name`` (or ``pkg/srv/Name`` for ``kind='srv'``)."""
    parts = name.strip('/').split('/')
    if len(parts) == 2:
        return f'{parts[0]}/{kind}/{parts[1]}'
    if len(parts) == 3:
        return '/'.join(parts)
    raise HlwnetError(f'bad interface name {name!r}; expected pkg/{kind}/Name or pkg/Name')


def dds_type_name(typename: str) -> str:
    """ROS 2 DDS type name: ``pkg/msg/Name`` -> ``pkg::msg::dds_::Name_``."""
    pkg, kind, name = normalize(typename).split('/')
    return f'{pkg}::{kind}::dds_::{name}_'


class ServiceType:
    """A service type: ``Request``, ``Response`` and ``Event`` classes, like an rclpy srv class."""

    def __init__(self, name, request, response, event_name, type_hash, event=None):
        self.__srvtype__ = name
        self.Request = request
        self.Response = response
        self.Event = event
        """The service introspection message ``pkg/srv/Name_Event``."""
        self.event_typename = event_name
        self.type_hash = type_hash

    def __repr__(self):
        return f'ServiceType({self.__srvtype__!r})'


class TypeRegistry:
    """All interface types of one process: parsed schemas, classes, codecs and hashes.

    Args:
        folder: the interface package folder (default :func:`schema_dir`).
    """

    def __init__(self, folder=None):
        from rosbags.typesys import Stores, get_typestore
        self.folder = Path(folder) if folder is not None else schema_dir()
        self.typestore = get_typestore(Stores.ROS2_JAZZY)
        self.messages = []
        """Project message names (``hlwnet_msgs/msg/...``), sorted."""
        self.services = []
        """Project service names (``hlwnet_msgs/srv/...``), sorted."""
        self._classes = {}
        self._service_types = {}
        self._hashes = {}
        self._codecs = CodecBuilder(self.fields, self._class)
        self._load()

    def _load(self):
        from rosbags.typesys import get_types_from_msg
        typs = {}
        for path in sorted(self.folder.glob('msg/*.msg')):
            name = f'{PACKAGE}/msg/{path.stem}'
            typs.update(_fill_empty(get_types_from_msg(path.read_text(), name)))
            self.messages.append(name)
        for path in sorted(self.folder.glob('srv/*.srv')):
            typs.update(self._service_typedefs(path.stem, path.read_text(), get_types_from_msg))
            self.services.append(f'{PACKAGE}/srv/{path.stem}')
        if not typs:
            raise HlwnetError(f'no .msg or .srv files in {self.folder}')
        self.typestore.register(typs)

    @staticmethod
    def _service_typedefs(stem, text, parse):
        from rosbags.interfaces import Nodetype
        base = f'{PACKAGE}/srv/{stem}'
        typs = {}
        for suffix, part in zip(('_Request', '_Response'), split_srv(text)):
            (parsed,) = parse(part, base + suffix).values()
            typs[base + suffix] = _fill_empty({'': _srv_local(parsed)})['']
        request, response = base + '_Request', base + '_Response'
        typs[base + '_Event'] = ([], [
            ('info', (Nodetype.NAME, SERVICE_EVENT_INFO)),
            ('request', (Nodetype.SEQUENCE, ((Nodetype.NAME, request), 1))),
            ('response', (Nodetype.SEQUENCE, ((Nodetype.NAME, response), 1)))])
        # rosidl hashes a service as a struct of its three messages.
        typs[base] = ([], [('request_message', (Nodetype.NAME, request)),
                           ('response_message', (Nodetype.NAME, response)),
                           ('event_message', (Nodetype.NAME, base + '_Event'))])
        return typs

    def fields(self, typename):
        """``((field name, FieldType), ...)`` of a message type, in wire order."""
        typename = normalize(typename)
        try:
            _, fields = self.typestore.fielddefs[typename]
        except KeyError:
            raise HlwnetError(f'unknown message type {typename!r}') from None
        return tuple((name, _field_type(desc)) for name, desc in fields)

    def constants(self, typename):
        """``[(name, value), ...]`` constants of a message type."""
        consts, _ = self.typestore.fielddefs[normalize(typename)]
        return [(name, value) for name, _, value in consts]

    def message_class(self, typename):
        """The generated class of ``typename`` (``pkg/msg/Name`` or ``pkg/Name``)."""
        typename = normalize(typename)
        cls = self._class(typename)
        if '_ser' not in cls.__dict__:
            self._attach_codecs(typename)
        return cls

    def _class(self, typename):
        cls = self._classes.get(typename)
        if cls is None:
            cls = make_message_class(typename, self.fields(typename), self.constants(typename),
                                     self._class)
            self._classes[typename] = cls
        return cls

    def _attach_codecs(self, typename):
        """Give ``typename`` and every type nested in it their CDR functions."""
        cls = self._class(typename)
        if '_ser' in cls.__dict__:
            return
        ser, des = self._codecs.functions(typename)
        cls._ser, cls._des = staticmethod(ser), staticmethod(des)
        for _, ftype in cls._field_types:
            if ftype.kind == 'msg':
                self._attach_codecs(ftype.name)

    def service_type(self, name):
        """The :class:`ServiceType` of ``name`` (``pkg/srv/Name`` or ``pkg/Name``)."""
        name = normalize(name, 'srv')
        srv = self._service_types.get(name)
        if srv is None:
            if name not in self.typestore.fielddefs:
                raise HlwnetError(f'unknown service type {name!r}')
            srv = ServiceType(name, self.message_class(name + '_Request'),
                              self.message_class(name + '_Response'), name + '_Event',
                              self.type_hash(name), self.message_class(name + '_Event'))
            self._service_types[name] = srv
        return srv

    def type_hash(self, typename):
        """RIHS01 hash of a message or service type, as rosidl computes it."""
        typename = normalize(typename)
        cached = self._hashes.get(typename)
        if cached is None:
            cached = self._hashes[typename] = rihs01(typename, self.fields)
        return cached


def _fill_empty(typs):
    """Give an empty struct rosidl's placeholder member (CDR and hash need one)."""
    from rosbags.interfaces import Nodetype
    out = {}
    for name, (consts, fields) in typs.items():
        out[name] = (consts, list(fields) or [(EMPTY_MEMBER, (Nodetype.BASE, ('uint8', 0)))])
    return out


def _srv_local(parsed):
    """Point same-package references inside a .srv at ``pkg/msg/`` (rosbags says srv/msg)."""
    consts, fields = parsed
    return consts, [(name, _retarget(desc)) for name, desc in fields]


def _retarget(desc):
    from rosbags.interfaces import Nodetype
    node, rest = desc
    if node == Nodetype.NAME:
        return node, rest.replace(f'{PACKAGE}/srv/msg/', f'{PACKAGE}/msg/')
    if node in (Nodetype.ARRAY, Nodetype.SEQUENCE):
        return node, (_retarget(rest[0]), rest[1])
    return desc


def _field_type(desc):
    from rosbags.interfaces import Nodetype
    node, rest = desc
    if node == Nodetype.BASE:
        prim, bound = rest
        if prim == 'wstring':
            raise HlwnetError('wstring fields are not supported by the Cyclone DDS backend')
        if prim == 'string':
            return FieldType('string', 'string', string_bound=bound or 0)
        return FieldType('prim', prim)
    if node == Nodetype.NAME:
        return FieldType('msg', rest)
    inner = _field_type(rest[0])
    array = 'fixed' if node == Nodetype.ARRAY else 'seq'
    return FieldType(inner.kind, inner.name, inner.string_bound, array, rest[1] or 0)


@functools.lru_cache(maxsize=None)
def registry() -> TypeRegistry:
    """The process-wide :class:`TypeRegistry` (built on first use)."""
    return TypeRegistry()


def get_message_type(name):
    """Message class for ``pkg/msg/Name`` (project and standard Jazzy types)."""
    return registry().message_class(name)


def get_service_type(name):
    """:class:`ServiceType` for ``pkg/srv/Name``."""
    return registry().service_type(name)
