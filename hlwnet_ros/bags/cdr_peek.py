"""Read a few leading fields of a CDR message without decoding all of it.

The recorder needs three things from every message at a few microseconds each: the
sequence number (``uint64 seq``, first in every project type), the simulation ``stamp``
(the bag's log time) and, on topics with many publishers, who sent it (``ue_id``, or
``role`` + ``entity_id``). All of them sit before the first string or array, so their byte
offsets are fixed per type; :class:`Peeker` computes them once from the field list and then
reads them with one ``struct.unpack_from`` each.
"""

import struct

from hlwnet_ros.middleware.cdr import HEADER_SIZE, PRIMITIVES

STAMP_FIELDS = ('stamp', 'clock', 'info.stamp')
"""Fields holding simulation time (``rosgraph_msgs/Clock`` names it ``clock``, a service
event ``info.stamp``)."""


def static_offsets(registry, typename) -> dict:
    """``{'field' or 'field.sub': (byte offset in the data, struct code)}``.

    Covers the scalar fields (nested messages flattened) before the first string or array;
    offsets count from the start of the data, encapsulation header included.
    """
    out = {}
    pos = 0

    def walk(name, prefix):
        nonlocal pos
        for field, ftype in registry.fields(name):
            if ftype.array or ftype.kind == 'string':
                return False
            if ftype.kind == 'msg':
                if not walk(ftype.name, f'{prefix}{field}.'):
                    return False
                continue
            code, size, _ = PRIMITIVES[ftype.name]
            pos += (-pos) % size  # CDR aligns each primitive to its own size
            out[prefix + field] = (HEADER_SIZE + pos, code)
            pos += size
        return True

    walk(typename, '')
    return out


def _reader(offsets, names):
    """``data -> tuple`` of the fields ``names`` (all must be static), or ``None``."""
    if not names or any(n not in offsets for n in names):
        return None
    spots = sorted((offsets[n][0], offsets[n][1], n) for n in names)
    start = spots[0][0]
    fmt, pos = '<', start
    for offset, code, _ in spots:
        fmt += 'x' * (offset - pos) + code
        pos = offset + struct.calcsize('<' + code)
    unpack = struct.Struct(fmt).unpack_from
    order = [names.index(n) for _, _, n in spots]

    def read(data):
        values = unpack(data, start)
        out = [None] * len(names)
        for slot, value in zip(order, values):
            out[slot] = value
        return tuple(out)
    return read


class Peeker:
    """Fast readers of ``seq``, the sim-time stamp and sender fields of one type.

    Args:
        registry: the :class:`~hlwnet_ros.middleware.msg_types.TypeRegistry`.
        typename: ``pkg/msg/Name`` (or a service half).
        key_fields: fields telling the publishers of a shared topic apart.
    """

    def __init__(self, registry, typename, key_fields=()):
        offsets = static_offsets(registry, typename)
        self.typename = typename
        self.has_seq = offsets.get('seq', (None, None))[1] == 'Q'
        self._seq = _reader(offsets, ['seq']) if self.has_seq else None
        self._stamp = None
        for field in STAMP_FIELDS:
            self._stamp = _reader(offsets, [f'{field}.sec', f'{field}.nanosec'])
            if self._stamp:
                break
        self._key = _reader(offsets, list(key_fields))

    @property
    def has_stamp(self) -> bool:
        """Whether the type has a static ``stamp`` (or ``clock``) field."""
        return self._stamp is not None

    def seq(self, data):
        """The message's ``seq`` (``None`` for types without one or short data)."""
        if self._seq is None or len(data) < 12:
            return None
        return self._seq(data)[0]

    def stamp_ns(self, data):
        """The simulation stamp in nanoseconds, or ``None``."""
        if self._stamp is None:
            return None
        try:
            sec, nanosec = self._stamp(data)
        except struct.error:
            return None
        return sec * 1_000_000_000 + nanosec

    def key(self, data):
        """The sender fields as a tuple (``()`` when the type has none)."""
        if self._key is None:
            return ()
        try:
            return self._key(data)
        except struct.error:
            return None
