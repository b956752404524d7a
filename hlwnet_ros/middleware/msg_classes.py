"""Python classes for ROS 2 message types, generated from their field lists.

A generated class behaves like an rclpy message where it matters to node code: keyword
construction with the field names of the ``.msg`` file (every field optional, with the ROS
default), attribute access, the ``.msg`` constants as class attributes, ``==``, and
``get_fields_and_field_types()``. Primitive arrays are numpy arrays (any array-like is
accepted and converted once, 2-D input is flattened row-major); arrays of strings or
messages are lists. ``serialize()`` / ``deserialize()`` speak plain CDR (:mod:`.cdr`).
"""

import struct

import numpy as np

from hlwnet_ros.middleware.cdr import (ENCAPSULATION_LE, HEADER_SIZE, PRIMITIVES, CdrError,
                                       _aligned_array)

#: .msg primitive -> IDL name as rclpy's get_fields_and_field_types() spells it.
_IDL_NAMES = {'bool': 'boolean', 'byte': 'octet', 'char': 'uint8', 'float32': 'float',
              'float64': 'double'}


class MessageBase:
    """Behaviour shared by every generated message class."""

    __slots__ = ()
    __msgtype__ = ''
    """``pkg/msg/Name`` (or ``pkg/srv/Name_Request`` ...)."""
    _field_types = ()
    """``((name, FieldType), ...)`` in wire order."""

    def __eq__(self, other):
        if type(other) is not type(self):
            return NotImplemented
        for name in self.__slots__:
            a, b = getattr(self, name), getattr(other, name)
            if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
                if not np.array_equal(np.asarray(a), np.asarray(b)):
                    return False
            elif a != b:
                return False
        return True

    __hash__ = None

    def __repr__(self):
        body = ', '.join(f'{name}={getattr(self, name)!r}' for name in self.__slots__)
        return f'{type(self).__name__}({body})'

    @classmethod
    def get_fields_and_field_types(cls):
        """Field name -> IDL type string, as rclpy messages report it."""
        return {name: _idl_type(ftype) for name, ftype in cls._field_types}

    def serialize(self) -> bytes:
        """Plain CDR bytes of this message, encapsulation header included."""
        buf = bytearray(ENCAPSULATION_LE)
        self.serialize_into(buf)
        return bytes(buf)

    def serialize_into(self, buf: bytearray) -> None:
        """Append this message's CDR body to ``buf`` (which holds the header already)."""
        try:
            type(self)._ser(self, buf)
        except (struct.error, TypeError, AttributeError, OverflowError) as exc:
            raise ValueError(f'cannot serialize {self.__msgtype__}: {_diagnose(self, exc)}') \
                from exc

    @classmethod
    def deserialize(cls, data, offset=HEADER_SIZE):
        """Build a message from CDR ``data`` (header included); body starts at ``offset``.

        Raises:
            CdrError: ``data`` is not a little-endian plain CDR encoding of this type.
        """
        if bytes(data[:2]) != ENCAPSULATION_LE[:2]:
            raise CdrError(f'{cls.__msgtype__}: not little-endian plain CDR '
                           f'(header {bytes(data[:4]).hex()})')
        try:
            msg, _ = cls._des(data, offset)
        except (struct.error, IndexError, ValueError) as exc:
            # ValueError covers UnicodeDecodeError (bad UTF-8 in a string) and bad array sizes
            raise CdrError(f'{cls.__msgtype__}: truncated or malformed CDR ({exc})') from None
        return msg


def make_message_class(typename, field_types, constants, class_of):
    """Create the class of ``typename``.

    Args:
        typename: ``pkg/msg/Name``.
        field_types: ``[(field name, FieldType), ...]`` in wire order.
        constants: ``[(name, value), ...]`` from the ``.msg`` file.
        class_of: ``typename -> class`` for nested message types.
    """
    ns = {'_arr': _aligned_array, '_np': np}
    params, body = [], []
    for name, ftype in field_types:
        params.append(f'{name}=None')
        body.append(f'    self.{name} = {_init_expr(name, ftype, ns, class_of)}')
    src = '\n'.join([f'def __init__(self, *, {", ".join(params)}):'] + (body or ['    pass']))
    exec(compile(src, f'<msg {typename}>', 'exec'), ns)  # noqa: S102
    attrs = {'__slots__': tuple(name for name, _ in field_types), '__init__': ns['__init__'],
             '__msgtype__': typename, '_field_types': tuple(field_types),
             '__module__': __name__, '__doc__': f'ROS 2 message ``{typename}``.'}
    attrs.update(dict(constants))
    return type(typename.rsplit('/', 1)[-1], (MessageBase,), attrs)


def _init_expr(name, ftype, ns, class_of):
    """Source of the value a field gets from the ``__init__`` argument ``name``."""
    if ftype.kind == 'prim' and ftype.array:
        ns[f'_dt_{name}'] = PRIMITIVES[ftype.name][2]
        length = ftype.length if ftype.array == 'fixed' else None
        default = (f'_np.zeros({length}, _dt_{name})' if length is not None
                   else f'_np.empty(0, _dt_{name})')
        return f'{default} if {name} is None else _arr({name}, _dt_{name}, {name!r}, {length})'
    if ftype.array:
        if ftype.array == 'fixed':
            one = _scalar_default(name, ftype, ns, class_of)
            return f'[{one} for _ in range({ftype.length})] if {name} is None else list({name})'
        return f'[] if {name} is None else list({name})'
    return f'{_scalar_default(name, ftype, ns, class_of)} if {name} is None else {name}'


def _scalar_default(name, ftype, ns, class_of):
    if ftype.kind == 'msg':
        ns[f'_c_{name}'] = class_of(ftype.name)
        return f'_c_{name}()'
    if ftype.kind == 'string':
        return "''"
    if ftype.name == 'bool':
        return 'False'
    return '0.0' if ftype.name.startswith('float') else '0'


def _idl_type(ftype):
    if ftype.kind == 'msg':
        base = ftype.name.replace('/msg/', '/')
    elif ftype.kind == 'string':
        base = f'string<{ftype.string_bound}>' if ftype.string_bound else 'string'
    else:
        base = _IDL_NAMES.get(ftype.name, ftype.name)
    if ftype.array == 'fixed':
        return f'{base}[{ftype.length}]'
    if ftype.array == 'seq':
        return f'sequence<{base}, {ftype.length}>' if ftype.length else f'sequence<{base}>'
    return base


def _diagnose(msg, exc):
    """Name the first scalar field whose value cannot be packed (error path only)."""
    for name, ftype in msg._field_types:
        value = getattr(msg, name, None)
        if ftype.kind == 'prim' and not ftype.array:
            try:
                struct.pack('<' + PRIMITIVES[ftype.name][0], value)
            except (struct.error, TypeError, OverflowError):
                return f'field {name!r} ({ftype.name}) cannot hold {value!r}'
        elif ftype.kind == 'string' and not ftype.array and not isinstance(value, str):
            return f'field {name!r} must be a str, got {value!r}'
        elif ftype.kind == 'msg' and not ftype.array and not hasattr(value, '_ser'):
            return f'field {name!r} must be a {ftype.name} message, got {value!r}'
    return str(exc)
