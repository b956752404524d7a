"""cyclonedds ``IdlStruct`` classes for ROS 2 types, generated from the typestore.

The middleware serializes with its own codecs (:mod:`hlwnet_ros.middleware.cdr`); these
classes give Cyclone the DDS type name (``pkg::msg::dds_::Name_``) and the XTypes type
information of the topic, so other Cyclone tools can decode what we publish. They are
``@final`` (plain CDR, XCDR1), as ROS 2 requires. Service request/reply types start with
rmw_cyclonedds' request header (``uint64 guid, int64 seq``), which precedes the body on the
wire.
"""

from cyclonedds.idl import make_idl_struct
from cyclonedds.idl import types as T

from hlwnet_ros.middleware.msg_types import dds_type_name

_PRIMITIVES = {'bool': bool, 'byte': T.byte, 'char': T.uint8, 'int8': T.int8,
               'uint8': T.uint8, 'int16': T.int16, 'uint16': T.uint16, 'int32': T.int32,
               'uint32': T.uint32, 'int64': T.int64, 'uint64': T.uint64,
               'float32': T.float32, 'float64': T.float64}

HEADER_FIELDS = {'cdds_request_header_guid': T.uint64, 'cdds_request_header_seq': T.int64}
"""rmw_cyclonedds' ``cdds_request_header_t`` in front of every request and reply."""


class IdlTypes:
    """Cache of generated IdlStruct classes for one :class:`~..msg_types.TypeRegistry`."""

    def __init__(self, registry):
        self._registry = registry
        self._cache = {}

    def get(self, typename: str, request_header: bool = False):
        """The IdlStruct class of ``typename`` (with the service header when asked)."""
        key = (typename, request_header)
        cls = self._cache.get(key)
        if cls is None:
            fields = dict(HEADER_FIELDS) if request_header else {}
            for name, ftype in self._registry.fields(typename):
                fields[name] = self._field(ftype)
            short = typename.replace('/', '_') + ('_wire' if request_header else '')
            cls = make_idl_struct(short, dds_type_name(typename), fields)
            self._cache[key] = cls
        return cls

    def _field(self, ftype):
        if ftype.kind == 'msg':
            base = self.get(ftype.name)
        elif ftype.kind == 'string':
            base = T.bounded_str[ftype.string_bound] if ftype.string_bound else str
        else:
            base = _PRIMITIVES[ftype.name]
        if ftype.array == 'fixed':
            return T.array[base, ftype.length]
        if ftype.array == 'seq':
            return T.sequence[base, ftype.length] if ftype.length else T.sequence[base]
        return base
