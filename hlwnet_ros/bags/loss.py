"""Lost-message accounting from per-publisher sequence numbers.

Every project message carries ``uint64 seq``, numbered 1, 2, 3, ... by its publisher. A
gap in one publisher's numbers is a lost message; ``summary.json`` reports the total as
``lost_messages`` and the non-zero counts per topic as ``lost_messages_by_topic``. Standard
types without ``seq`` (``/clock``) are exempt.

Several publishers share some topics (every UE writes ``/hlwnet/step_done``), and a
recorder that takes raw bytes does not know the sender, so the sender is read from the
message: :data:`PUBLISHER_FIELDS` per type, ``ue_id`` for the service halves of older bags
(one client per UE and service). A publisher whose numbers restart at 1 (a restarted
node) starts a new stream; a number that arrives after a later one fills its gap again.

Service introspection events (``<service>/_service_event``) are numbered by the request's
sequence number, per client: every request gives a ``REQUEST_SENT`` (from the client) and
a ``REQUEST_RECEIVED`` (from the server), each a stream per event type and client GID.
The response events are exempt: a call may rightly get no reply (a refused callback, a
client that gave up), so their gaps are not losses.
"""

import struct

from hlwnet_ros.bags.cdr_peek import Peeker
from hlwnet_ros.middleware.cdr import HEADER_SIZE
from hlwnet_ros.middleware.service_introspection import REQUEST_EVENTS

PUBLISHER_FIELDS = {
    'hlwnet_msgs/msg/StepDone': ('role', 'entity_id'),
    'hlwnet_msgs/msg/UeFeedback': ('ue_id',),
    'hlwnet_msgs/msg/HandoverEvent': ('ue_id',),
}
"""Fields that identify the publisher on topics many nodes write."""

MAX_TRACKED_GAP = 100_000
"""Largest gap whose numbers are remembered for late arrivals (bounded memory)."""


def publisher_fields(registry, typename) -> tuple:
    """The sender fields of ``typename`` (``()``: one publisher per topic)."""
    if typename in PUBLISHER_FIELDS:
        return PUBLISHER_FIELDS[typename]
    if typename.endswith('_Request') and any(n == 'ue_id' for n, _ in registry.fields(typename)):
        return ('ue_id',)
    return ()


class _Stream:
    """The numbers seen from one publisher."""

    __slots__ = ('expected', 'missing', 'lost', 'duplicates', 'restarts')

    def __init__(self, count_leading):
        self.expected = 1 if count_leading else None
        self.missing = set()
        self.lost = 0
        self.duplicates = 0
        self.restarts = 0

    def see(self, seq):
        if self.expected is None or seq == self.expected:
            self.expected = seq + 1
        elif seq > self.expected:
            gap = seq - self.expected
            self.lost += gap
            if gap <= MAX_TRACKED_GAP:
                self.missing.update(range(self.expected, seq))
            self.expected = seq + 1
        elif seq in self.missing:
            self.missing.discard(seq)
            self.lost -= 1
        elif seq == 1:
            self.restarts += 1
            self.expected, self.missing = 2, set()
        else:
            self.duplicates += 1


class EventPeeker:
    """Stream and number of a service introspection event (fixed offsets of its info)."""

    has_seq = True
    _KEY = struct.Struct('<B3x8x16s4xq')  # event_type, stamp, client_gid, sequence_number

    def request_event(self, data):
        """``((event type, client GID), sequence number)``, or None for a response event."""
        try:
            event_type, gid, seq = self._KEY.unpack_from(data, HEADER_SIZE)
        except struct.error:
            return (), None
        if event_type not in REQUEST_EVENTS:
            return None
        return (event_type, gid), seq


def is_event_type(typename) -> bool:
    """Whether ``typename`` is a service introspection event (``pkg/srv/Name_Event``)."""
    return '/srv/' in typename and typename.endswith('_Event')


class SeqTracker:
    """Counts sequence gaps per topic and publisher.

    Args:
        registry: the type registry (default: the process-wide one).
        count_leading: numbers missing before a publisher's first recorded message count as
            lost (a recorder that starts first must see ``seq == 1``).
    """

    def __init__(self, registry=None, count_leading=True):
        if registry is None:
            from hlwnet_ros.middleware.msg_types import registry as default_registry
            registry = default_registry()
        self.registry = registry
        self.count_leading = count_leading
        self._peekers = {}
        self._streams = {}
        self.unreadable = 0
        """Messages whose ``seq`` could not be read (too short)."""

    def add_topic(self, topic, typename) -> bool:
        """Track ``topic``; returns False for exempt types (no ``seq``)."""
        if is_event_type(typename):
            self._peekers[topic] = EventPeeker()
            return True
        peeker = Peeker(self.registry, typename, publisher_fields(self.registry, typename))
        self._peekers[topic] = peeker if peeker.has_seq else None
        return peeker.has_seq

    def observe(self, topic, data) -> None:
        """Account for one serialized message on ``topic`` (exempt or unknown topics: no-op)."""
        peeker = self._peekers.get(topic)
        if peeker is None:
            return
        if isinstance(peeker, EventPeeker):
            found = peeker.request_event(data)
            if found is None:
                return  # a response event: exempt
            key, seq = found
        else:
            seq, key = peeker.seq(data), peeker.key(data)
        if seq is None or key is None:
            self.unreadable += 1
            return
        self.observe_seq(topic, key, seq)

    def observe_seq(self, topic, key, seq) -> None:
        """Account for number ``seq`` from publisher ``key`` on ``topic``."""
        stream = self._streams.get((topic, key))
        if stream is None:
            stream = self._streams[(topic, key)] = _Stream(self.count_leading)
        stream.see(seq)

    def lost_by_topic(self) -> dict:
        """``{topic: lost messages}`` for the topics that lost any, sorted by topic."""
        out = {}
        for (topic, _), stream in self._streams.items():
            if stream.lost:
                out[topic] = out.get(topic, 0) + stream.lost
        return dict(sorted(out.items()))

    @property
    def lost_messages(self) -> int:
        """Total lost messages."""
        return sum(s.lost for s in self._streams.values())

    @property
    def duplicates(self) -> int:
        """Messages whose number had been seen already."""
        return sum(s.duplicates for s in self._streams.values())

    @property
    def restarts(self) -> int:
        """Publishers whose numbering restarted at 1."""
        return sum(s.restarts for s in self._streams.values())

    def publishers(self, topic) -> int:
        """Number of distinct publishers seen on ``topic``."""
        return sum(1 for (t, _) in self._streams if t == topic)

    def report(self) -> dict:
        """``{'lost_messages': int, 'lost_messages_by_topic': {...}}`` for summary.json."""
        return {'lost_messages': self.lost_messages,
                'lost_messages_by_topic': self.lost_by_topic()}
