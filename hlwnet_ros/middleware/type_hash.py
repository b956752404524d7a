"""RIHS01 type hashes, computed the way rosidl computes them (REP 2011).

The hash is the SHA-256 of the JSON type description: the type's fields (name, type id,
capacity, string capacity, nested type name) plus every type it references, sorted by
name. rosbags 0.11.9 hashes ``char`` fields with FIELD_TYPE_CHAR, but rosidl turns ``.msg``
``char`` into IDL ``uint8`` first, so ROS reports FIELD_TYPE_UINT8 (e.g.
``service_msgs/msg/ServiceEventInfo`` and ``rmw_dds_common/msg/Gid``); this module follows
rosidl.
"""

import hashlib
import json

#: type_description_interfaces/msg/FieldType ids of the base types.
FIELD_TYPE_IDS = {
    'nested': 1, 'int8': 2, 'uint8': 3, 'int16': 4, 'uint16': 5, 'int32': 6, 'uint32': 7,
    'int64': 8, 'uint64': 9, 'float32': 10, 'float64': 11, 'float128': 12, 'char': 3,
    'bool': 15, 'byte': 16, 'string': 17, 'bounded_string': 21,
}
ARRAY_OFFSET = 48
BOUNDED_SEQUENCE_OFFSET = 96
UNBOUNDED_SEQUENCE_OFFSET = 144


def _field(name, ftype):
    if ftype.kind == 'msg':
        base = FIELD_TYPE_IDS['nested']
    elif ftype.kind == 'string':
        base = FIELD_TYPE_IDS['bounded_string' if ftype.string_bound else 'string']
    else:
        base = FIELD_TYPE_IDS[ftype.name]
    offset, capacity = 0, 0
    if ftype.array == 'fixed':
        offset, capacity = ARRAY_OFFSET, ftype.length
    elif ftype.array == 'seq':
        offset = BOUNDED_SEQUENCE_OFFSET if ftype.length else UNBOUNDED_SEQUENCE_OFFSET
        capacity = ftype.length
    return {'name': name, 'type': {
        'type_id': base + offset, 'capacity': capacity,
        'string_capacity': ftype.string_bound if ftype.kind == 'string' else 0,
        'nested_type_name': ftype.name if ftype.kind == 'msg' else ''}}


def rihs01(typename, fields_of) -> str:
    """``RIHS01_<sha256>`` of ``typename``; ``fields_of(name)`` gives its FieldTypes."""
    structs = {}

    def describe(name):
        if name not in structs:
            fields = fields_of(name)
            structs[name] = {'type_name': name,
                             'fields': [_field(n, ft) for n, ft in fields]}
            for _, ft in fields:
                if ft.kind == 'msg':
                    describe(ft.name)
        return structs[name]

    description = {
        'type_description': describe(typename),
        'referenced_type_descriptions': [s for n, s in sorted(structs.items()) if n != typename],
    }
    return 'RIHS01_' + hashlib.sha256(json.dumps(description).encode()).hexdigest()
