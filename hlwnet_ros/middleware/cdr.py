"""Plain CDR (XCDR1, little endian) codecs generated per message type.

The bytes are those ROS 2 puts on the wire (rmw_cyclonedds and rmw_fastrtps both use XCDR1
for ``@final`` structs) and those rosbags' ``serialize_cdr`` writes into bags: primitives
aligned to their size (8 for 64-bit values) relative to the end of the 4-byte encapsulation
header, ``uint32`` lengths before strings (with their NUL) and sequences, no padding before
the elements of an empty sequence.

For each type one Python function is generated that serializes it and one that
deserializes it. Runs of fixed-size fields (nested fixed-size messages such as
``builtin_interfaces/Time`` included) become one ``struct.Struct`` call, and primitive arrays
are copied as whole numpy buffers, so a 100-UE network snapshot (two float64 arrays of 1,700
values) costs a few microseconds instead of one Python call per element.
"""

import struct
from dataclasses import dataclass

import numpy as np

ENCAPSULATION_LE = b'\x00\x01\x00\x00'
"""CDR_LE encapsulation header: plain CDR (XCDR1), little endian, no options."""

HEADER_SIZE = 4
"""Bytes of the encapsulation header; alignment counts from its end."""

#: primitive name -> (struct code, size in bytes, numpy dtype). ROS 2 ``char`` is uint8.
PRIMITIVES = {
    'bool': ('?', 1, np.dtype(np.bool_)),
    'byte': ('B', 1, np.dtype(np.uint8)),
    'char': ('B', 1, np.dtype(np.uint8)),
    'int8': ('b', 1, np.dtype(np.int8)),
    'uint8': ('B', 1, np.dtype(np.uint8)),
    'int16': ('h', 2, np.dtype('<i2')),
    'uint16': ('H', 2, np.dtype('<u2')),
    'int32': ('i', 4, np.dtype('<i4')),
    'uint32': ('I', 4, np.dtype('<u4')),
    'int64': ('q', 8, np.dtype('<i8')),
    'uint64': ('Q', 8, np.dtype('<u8')),
    'float32': ('f', 4, np.dtype('<f4')),
    'float64': ('d', 8, np.dtype('<f8')),
}


class CdrError(ValueError):
    """Bytes that are not a valid CDR encoding of the expected type."""


@dataclass(frozen=True)
class FieldType:
    """The type of one message field, independent of any parser's representation."""

    kind: str
    """``'prim'``, ``'string'`` or ``'msg'``."""
    name: str
    """Primitive name, ``'string'``, or the nested message's ``pkg/msg/Name``."""
    string_bound: int = 0
    """Maximum length of a bounded string (0 = unbounded)."""
    array: str = ''
    """``''`` (scalar), ``'fixed'`` (``T[N]``) or ``'seq'`` (``T[]`` / ``T[<=N]``)."""
    length: int = 0
    """Length of a fixed array, or the bound of a sequence (0 = unbounded)."""


_ZERO = tuple(b'\x00' * n for n in range(8))
_U32 = struct.Struct('<I')


def _aligned_array(value, dtype, field, length=None):
    """``value`` as a 1-D contiguous array of ``dtype`` (numpy input is not copied)."""
    if isinstance(value, (bytes, bytearray, memoryview)) and dtype.itemsize == 1:
        value = np.frombuffer(value, dtype=np.uint8)
    arr = np.ascontiguousarray(value, dtype=dtype).reshape(-1)
    if length is not None and arr.shape[0] != length:
        raise ValueError(f'field {field!r} must hold exactly {length} values, got {arr.shape[0]}')
    return arr


def _array_from(data, dtype, count, pos):
    """A writable copy of ``count`` values of ``dtype`` at byte ``pos`` of ``data``."""
    if count == 0:
        return np.empty(0, dtype=dtype)
    end = pos + count * dtype.itemsize
    if end > len(data):
        raise CdrError(f'array of {count} values runs past the end of the data')
    return np.frombuffer(data, dtype=dtype, count=count, offset=pos).copy()


def _check_count(count, bound, itemsize, data, pos, field):
    if bound and count > bound:
        raise CdrError(f'field {field!r}: {count} elements exceed the bound {bound}')
    if count * itemsize > len(data) - pos:
        raise CdrError(f'field {field!r}: {count} elements run past the end of the data')


def _decode(data, pos, field):
    (size,) = _U32.unpack_from(data, pos)
    pos += 4
    if pos + size > len(data):
        raise CdrError(f'field {field!r}: string runs past the end of the data')
    return str(data[pos:pos + max(size - 1, 0)], 'utf-8'), pos + size


class _Emitter:
    """Source lines of one function plus the statically known alignment state.

    ``mod``/``res`` say that the CDR offset is ``res`` modulo ``mod`` at the current point;
    fixed-size fields are gathered into one pending ``struct`` format while alignment is
    known, and flushed as one pack/unpack call.
    """

    def __init__(self, namespace, reading, known=(8, 0)):
        self.ns = namespace
        self.reading = reading
        self.lines = []
        self.mod, self.res = known
        self.fmt = ''
        self.items = []
        self.tmp = 0

    def const(self, value, prefix='_k'):
        name = f'{prefix}{len(self.ns)}'
        self.ns[name] = value
        return name

    def var(self):
        self.tmp += 1
        return f'_v{self.tmp}'

    def emit(self, line):
        self.lines.append(line)

    def advance(self, nbytes):
        self.res = (self.res + nbytes) % self.mod

    def unknown(self, mod=1):
        self.mod, self.res = mod, 0

    def align(self, size, dynamic_ok=True):
        """Align to ``size``; static padding joins the pending format."""
        if size <= 1:
            return
        if size <= self.mod:
            pad = (-self.res) % size
            self.fmt += 'x' * pad
            self.advance(pad)
            return
        self.flush()
        if self.reading:
            self.emit(f'pos += ({HEADER_SIZE} - pos) % {size}')
        else:
            self.emit(f'buf += _ZERO[({HEADER_SIZE} - len(buf)) % {size}]')
        self.mod, self.res = size, 0

    def scalar(self, code, size, target):
        self.align(size)
        self.fmt += code
        self.items.append(target)
        self.advance(size)

    def flush(self):
        if not self.fmt:
            return
        packer = struct.Struct('<' + self.fmt)
        if self.reading:
            name = self.const(packer.unpack_from, '_u')
            if self.items:
                targets = ', '.join(self.items)
                self.emit(f'({targets},) = {name}(data, pos)')
            self.emit(f'pos += {packer.size}')
        else:
            name = self.const(packer.pack, '_p')
            self.emit(f'buf += {name}({", ".join(self.items)})')
        self.fmt, self.items = '', []


class CodecBuilder:
    """Generates and caches the serializer/deserializer pair of every message type.

    Args:
        fields_of: ``typename -> [(field name, FieldType), ...]``.
        class_of: ``typename -> message class`` (instances are built with ``__new__`` and
            their slots filled directly).
    """

    def __init__(self, fields_of, class_of):
        self.fields_of = fields_of
        self.class_of = class_of
        self.ns = {'_ZERO': _ZERO, '_U32': _U32.pack, '_U32u': _U32.unpack_from,
                   '_arr': _aligned_array, '_from': _array_from, '_count': _check_count,
                   '_decode': _decode, 'CdrError': CdrError, '_new': object.__new__}
        self._done = set()

    def functions(self, typename):
        """``(serialize_into(msg, buf), deserialize_from(data, pos) -> (msg, pos))``."""
        self._build(typename)
        key = _key(typename)
        return self.ns[f'_ser_{key}'], self.ns[f'_des_{key}']

    def _build(self, typename):
        if typename in self._done:
            return
        self._done.add(typename)
        key = _key(typename)
        for reading in (False, True):
            em = _Emitter(self.ns, reading, known=(1, 0))
            if reading:
                em.emit(f'm = _new({self._cls(em, typename)})')
            self._fields(em, typename, 'm')
            em.flush()
            head = (f'def _des_{key}(data, pos):' if reading else f'def _ser_{key}(m, buf):')
            tail = '    return m, pos' if reading else '    return None'
            src = '\n'.join([head] + ['    ' + line for line in em.lines] + [tail])
            exec(compile(src, f'<cdr {typename}>', 'exec'), self.ns)  # noqa: S102

    def _cls(self, em, typename):
        return em.const(self.class_of(typename), '_c')

    def _fields(self, em, typename, obj):
        for fname, ftype in self.fields_of(typename):
            expr = f'{obj}.{fname}'
            if ftype.array:
                self._array(em, fname, ftype, expr)
            elif ftype.kind == 'prim':
                code, size, _ = PRIMITIVES[ftype.name]
                em.scalar(code, size, expr)
            elif ftype.kind == 'string':
                self._string(em, fname, ftype, expr)
            else:
                if em.reading:
                    sub = em.var()
                    em.emit(f'{sub} = _new({self._cls(em, ftype.name)}); {expr} = {sub}')
                    self._fields(em, ftype.name, sub)
                else:
                    self._fields(em, ftype.name, expr)

    def _string(self, em, fname, ftype, target):
        em.align(4)
        em.flush()
        if em.reading:
            em.emit(f'{target}, pos = _decode(data, pos, {fname!r})')
        else:
            b = em.var()
            em.emit(f'{b} = {target}.encode()')
            if ftype.string_bound:
                em.emit(f'if len({b}) > {ftype.string_bound}: '
                        f'raise ValueError("field {fname!r} is longer than {ftype.string_bound}")')
            em.emit(f'buf += _U32(len({b}) + 1); buf += {b}; buf += b"\\x00"')
        em.unknown()

    def _array(self, em, fname, ftype, target):
        fixed = ftype.array == 'fixed'
        if not fixed:
            em.align(4)
            em.flush()
        if ftype.kind == 'prim':
            self._prim_array(em, fname, ftype, target, fixed)
        else:
            self._loop_array(em, fname, ftype, target, fixed)

    def _prim_array(self, em, fname, ftype, target, fixed):
        _, size, dtype = PRIMITIVES[ftype.name]
        dt = em.const(dtype, '_dt')
        if fixed:
            em.align(size)
            em.flush()
            if em.reading:
                em.emit(f'{target} = _from(data, {dt}, {ftype.length}, pos); '
                        f'pos += {ftype.length * size}')
            else:
                em.emit(f'buf += _arr({target}, {dt}, {fname!r}, {ftype.length}).tobytes()')
            em.advance(ftype.length * size)
            return
        n = em.var()
        if em.reading:
            em.emit(f'({n},) = _U32u(data, pos); pos += 4')
            em.emit(f'_count({n}, {ftype.length}, {size}, data, pos, {fname!r})')
        else:
            a = em.var()
            em.emit(f'{a} = _arr({target}, {dt}, {fname!r}); {n} = {a}.shape[0]')
            if ftype.length:
                em.emit(f'if {n} > {ftype.length}: '
                        f'raise ValueError("field {fname!r} exceeds its bound {ftype.length}")')
            em.emit(f'buf += _U32({n})')
        em.advance(4)
        if size > 1:
            self._pad_if_nonempty(em, n, size)
        if em.reading:
            em.emit(f'{target} = _from(data, {dt}, {n}, pos); pos += {n} * {size}')
        else:
            em.emit(f'buf += {a}.tobytes()')
        em.unknown(min(size, 4))

    def _pad_if_nonempty(self, em, n, size):
        # No padding before the elements of an empty sequence (rosbags, Cyclone, Fast CDR).
        if size <= em.mod:
            pad = (-em.res) % size
            if pad:
                em.emit(f'if {n}: pos += {pad}' if em.reading else
                        f'if {n}: buf += _ZERO[{pad}]')
        elif em.reading:
            em.emit(f'if {n}: pos += ({HEADER_SIZE} - pos) % {size}')
        else:
            em.emit(f'if {n}: buf += _ZERO[({HEADER_SIZE} - len(buf)) % {size}]')

    def _loop_array(self, em, fname, ftype, target, fixed):
        if ftype.kind == 'msg':
            self._build(ftype.name)
            key = _key(ftype.name)
            write_one, read_one = f'_ser_{key}(_e, buf)', f'_des_{key}(data, pos)'
        else:
            write_one = ('_b = _e.encode(); buf += _ZERO[(4 - len(buf)) % 4]; '
                         'buf += _U32(len(_b) + 1); buf += _b; buf += b"\\x00"')
            read_one = None
        em.flush()
        n = em.var()
        if em.reading:
            if fixed:
                em.emit(f'{n} = {ftype.length}')
            else:
                em.emit(f'({n},) = _U32u(data, pos); pos += 4')
                em.emit(f'_count({n}, {ftype.length}, 1, data, pos, {fname!r})')
            lst = em.var()
            em.emit(f'{lst} = []')
            em.emit(f'for _ in range({n}):')
            if read_one is None:
                em.emit('    pos += (4 - pos) % 4')
                em.emit(f'    _e, pos = _decode(data, pos, {fname!r})')
            else:
                em.emit(f'    _e, pos = {read_one}')
            em.emit(f'    {lst}.append(_e)')
            em.emit(f'{target} = {lst}')
        else:
            seq = em.var()
            em.emit(f'{seq} = {target}')
            if fixed:
                em.emit(f'if len({seq}) != {ftype.length}: raise ValueError('
                        f'"field {fname!r} must hold exactly {ftype.length} elements")')
            else:
                if ftype.length:
                    em.emit(f'if len({seq}) > {ftype.length}: '
                            f'raise ValueError("field {fname!r} exceeds its bound")')
                em.emit(f'buf += _U32(len({seq}))')
            em.emit(f'for _e in {seq}:')
            em.emit(f'    {write_one}')
        em.unknown()


def _key(typename):
    return typename.replace('/', '__')
