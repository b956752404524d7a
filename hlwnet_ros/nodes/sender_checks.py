"""Checked senders: a sample reaches a node only if it is of this run, new, and current.

Every hlwnet_msgs message carries ``run_id`` (random per ``hlwnet run``) and ``seq`` (per
publisher: 1, 2, 3, ...). :class:`SenderChecks` is what a graph node runs on each sample
before its callback (the subscription's ``validate`` hook, or a wrapper of a raw one):

1. ``run_id`` must be this run's (another graph on the domain, a replay of an old bag or
   a forger that never read ``/hlwnet/topology`` is dropped here);
2. the message must be well formed (:func:`~hlwnet_ros.middleware.validation.check_message`);
3. ``seq`` must be above the last one accepted from the same sender (a replayed or
   duplicated sample is dropped), ``step`` within the run, not below that sender's last
   one, and within the node's step window (lockstep: the step it works on, or the next);
4. on the Cyclone backend (which tells a node the writer of each sample), the writer must
   be one the sample's sender announced (:func:`expected_writer`: a sample about UE k
   from node ``ue_k``, about AP j from ``ap_j``, the simulator's topics from
   ``room_sim``, ...) or one of a declared writer (``hlwnet run --allow-writer``, e.g. a
   replay). Checked before the order, so a forger cannot set a sender's ``seq`` base.

A sender is the topic plus the fields that tell its writers apart (``ue_id`` on feedback
and handover events, ``role`` and ``entity_id`` on step reports); the other topics have one
writer each. Drops are counted per reason (:attr:`SenderChecks.dropped`: ``run_id``,
``malformed``, ``writer``, ``seq``, ``step``) and never reach the node, so they never reach
the metrics, the loss counts or the bag. Non-hlwnet types (``/clock``, the markers) are not
checked. On rclpy (7.1.5: no publisher GID in a callback) there is no writer check; the
orchestrator's writer watch (:mod:`hlwnet_ros.graph.writer_watch`) covers it.
"""

import time
from collections import Counter

LOG_EVERY_S = 1.0
"""Shortest time between two log lines about dropped samples of one node."""

#: type name -> fields naming the sender of a message of a topic many nodes write
SENDER_FIELDS = {
    'UeFeedback': ('ue_id',),
    'HandoverEvent': ('ue_id',),
    'StepDone': ('role', 'entity_id'),
}
REASONS = ('run_id', 'malformed', 'writer', 'seq', 'step')
#: StepDone role -> node name of that role's sender (entity id for UEs and APs)
_ROLE_NODES = {1: 'ue_{}', 2: 'ap_{}', 3: 'lb_controller', 4: 'metrics_recorder',
               5: 'room_sim'}
#: topics one node writes
_TOPIC_NODES = {'/hlwnet/topology': 'room_sim', '/hlwnet/network_snapshot': 'room_sim',
                '/hlwnet/throughput': 'room_sim', '/hlwnet/host_assignment': 'lb_controller',
                '/hlwnet/metrics': 'metrics_recorder'}


def expected_writer(topic: str, type_name: str, key: tuple):
    """The graph node that writes a sample of ``topic`` from sender ``key``, or ``None``.

    ``None`` for topics outside the graph (nothing to check). ``key`` is the sample's
    :data:`SENDER_FIELDS` values.
    """
    if type_name in ('UeFeedback', 'HandoverEvent'):
        return f'ue_{key[0]}'
    if type_name == 'StepDone':
        role = _ROLE_NODES.get(int(key[0]))
        return None if role is None else role.format(key[1])
    node = _TOPIC_NODES.get(topic)
    if node is not None:
        return node
    parts = topic.split('/')  # /ue_<k>/channel_state (room_sim), /ap_<j>/state (ap_<j>)
    if len(parts) == 3 and parts[1].startswith('ue_') and parts[2] == 'channel_state':
        return 'room_sim'
    if len(parts) == 3 and parts[1].startswith('ap_') and parts[2] == 'state':
        return parts[1]
    return None


def _short_type(msg_or_type) -> str:
    cls = msg_or_type if isinstance(msg_or_type, type) else type(msg_or_type)
    name = getattr(cls, '__msgtype__', None) or cls.__name__
    return name.rsplit('/', 1)[-1]


class SenderChecks:
    """The checks of one node (see the module docstring).

    Args:
        run_id: this run's id (0 for a graph started without one: then 0 is required).
        n_steps: steps of the run (a larger step is dropped).
        logger: where drops are reported (at most one line per :data:`LOG_EVERY_S`).
        step_window: ``callable(topic) -> (lo, hi)`` or ``None``: the steps this node
            accepts on ``topic`` now (``None`` = any step of the run).
        steps_in_order: a sender's steps never go down (lockstep; in realtime a UE's
            heartbeat, stamped from the clock, may be ahead of the step it reports done).
        allowed_writers: node names whose writers may send for any sender (declared
            writers: ``hlwnet run --allow-writer``).
    """

    def __init__(self, run_id: int, n_steps: int, logger=None, step_window=None,
                 steps_in_order: bool = True, allowed_writers=()):
        self.run_id = int(run_id)
        self.allowed_writers = frozenset(allowed_writers)
        self.n_steps = int(n_steps)
        self.logger = logger
        self.step_window = step_window
        self.steps_in_order = steps_in_order
        self.dropped = Counter()
        """Reason -> samples dropped."""
        self.dropped_by_topic = Counter()
        self._last = {}
        self._streams = 0
        self._logged = 0.0

    # --- decoded samples ---------------------------------------------------------------
    def validator(self, topic: str, base=None, writer=None):
        """``check(msg)`` for ``topic``: the run id, ``base`` (malformed), writer, order.

        ``check`` returns ``None`` to accept, else the drop reason (counted and logged).
        ``writer()``, where the backend can tell, is ``(name, namespace)`` of the node that
        announced the writer of the sample being checked (``None``: no node did).
        """
        fields = SENDER_FIELDS.get
        stream = self._stream(topic)

        def validate(msg):
            run_id = getattr(msg, 'run_id', None)
            if run_id is not None and run_id != self.run_id:
                return self._drop('run_id', topic, f'run id {run_id:#x}, not this run\'s '
                                  f'{self.run_id:#x}')
            if base is not None:
                reason = base(msg)
                if reason is not None and reason is not True:
                    return self._drop('malformed', topic, str(reason))
            if run_id is None:  # not an hlwnet_msgs type: nothing more to check
                return None
            name = _short_type(msg)
            key = tuple(getattr(msg, f) for f in fields(name, ()))
            if writer is not None:
                reason = self.check_writer(topic, name, key, writer())
                if reason is not None:
                    return reason
            return self.order(stream, key, int(msg.seq), getattr(msg, 'step', None))
        return validate

    # --- serialized samples --------------------------------------------------------------
    def raw_filter(self, topic: str, msg_type, writer=None):
        """``accept(data) -> bool`` for a raw subscription of ``msg_type`` on ``topic``.

        ``None`` when the type has no ``run_id`` (nothing to check). ``writer`` as for
        :meth:`validator`.
        """
        view = _RawView.of(msg_type)
        if view is None:
            return None
        stream = self._stream(topic)
        name = view.short_name

        def accept(data) -> bool:
            fields = view.read(data)
            if fields is None:
                self._drop('malformed', topic, 'too short')
                return False
            seq, run_id, step, key = fields
            if run_id != self.run_id:
                self._drop('run_id', topic, f'run id {run_id:#x}, not this run\'s '
                           f'{self.run_id:#x}')
                return False
            if writer is not None and \
                    self.check_writer(topic, name, key, writer()) is not None:
                return False
            return self.order(stream, key, seq, step) is None
        return accept

    # --- the writer of a sample (Cyclone backend) -------------------------------------------
    def check_writer(self, topic: str, type_name: str, key: tuple, node):
        """``None`` if ``node`` (``(name, namespace)`` or ``None``) may send this, else why not."""
        expected = expected_writer(topic, type_name, key)
        if expected is None:
            return None
        if node is not None and node[1] == '/' and (node[0] == expected or
                                                    node[0] in self.allowed_writers):
            return None
        who = 'a writer no node announced' if node is None else \
            f'a writer of node {node[0]!r} (namespace {node[1]!r})'
        return self._drop('writer', topic, f'a sample of {expected} from {who}')

    # --- the order of one sender's samples -------------------------------------------------
    def _stream(self, topic: str) -> tuple:
        """A subscription's own key: a node may read one topic twice (each sees every sample)."""
        self._streams += 1
        return topic, self._streams

    def order(self, stream: tuple, key: tuple, seq: int, step):
        """Accept (``None``) or drop (the reason) sample ``seq`` at ``step`` of a sender.

        ``stream`` is ``(topic, subscription number)``; ``key`` names the sender.
        """
        topic = stream[0]
        if step is not None:
            step = int(step)
            if step >= self.n_steps:
                return self._drop('step', topic, f'step {step} is past the run\'s last '
                                  f'({self.n_steps - 1})')
            window = self.step_window(topic) if self.step_window is not None else None
            if window is not None and not window[0] <= step <= window[1]:
                return self._drop('step', topic, f'step {step} is outside [{window[0]}, '
                                  f'{window[1]}]')
        last = self._last.get((stream, key))
        if last is not None:
            if seq <= last[0]:
                return self._drop('seq', topic, f'seq {seq} of {key or "its writer"} is not '
                                  f'above {last[0]} (replayed or duplicated)')
            if self.steps_in_order and step is not None and last[1] is not None and \
                    step < last[1]:
                return self._drop('step', topic, f'step {step} of {key or "its writer"} is '
                                  f'below its last ({last[1]})')
        self._last[(stream, key)] = (seq, step)
        return None

    def _drop(self, reason: str, topic: str, text: str) -> str:
        self.dropped[reason] += 1
        self.dropped_by_topic[topic] += 1
        now = time.monotonic()
        if self.logger is not None and now - self._logged >= LOG_EVERY_S:
            self._logged = now
            self.logger.warn(f'dropped a sample on {topic} ({reason}): {text}; '
                             f'{sum(self.dropped.values())} dropped so far')
        return f'{reason}: {text}'

    def report(self) -> dict:
        """``{'total', 'by_reason', 'by_topic'}`` of what was dropped (for the JSON reports)."""
        return {'total': sum(self.dropped.values()),
                'by_reason': {r: self.dropped.get(r, 0) for r in REASONS},
                'by_topic': dict(sorted(self.dropped_by_topic.items()))}


class _RawView:
    """Reads ``seq``, ``run_id``, ``step`` and the sender fields of serialized samples."""

    _cache = {}

    def __init__(self, read, short_name=''):
        self._read = read
        self.short_name = short_name

    @classmethod
    def of(cls, msg_type):
        name = msg_type if isinstance(msg_type, str) else _type_name(msg_type)
        if name not in cls._cache:
            cls._cache[name] = cls._build(name)
        return cls._cache[name]

    @classmethod
    def _build(cls, name):
        import struct

        from hlwnet_ros.bags.cdr_peek import static_offsets
        from hlwnet_ros.middleware.msg_types import registry
        try:
            offsets = static_offsets(registry(), name)
        except Exception:  # noqa: BLE001 - a type the registry does not know is not ours
            return None
        if 'run_id' not in offsets or 'seq' not in offsets:
            return None
        names = ['seq', 'run_id'] + (['step'] if 'step' in offsets else [])
        key = [f for f in SENDER_FIELDS.get(name.rsplit('/', 1)[-1], ()) if f in offsets]
        spots = [(offsets[n][0], struct.Struct('<' + offsets[n][1])) for n in names + key]
        end = max(off + s.size for off, s in spots)

        def read(data):
            if len(data) < end:
                return None
            values = [s.unpack_from(data, off)[0] for off, s in spots]
            step = values[2] if 'step' in names else None
            return values[0], values[1], step, tuple(values[len(names):])
        return cls(read, name.rsplit('/', 1)[-1])

    def read(self, data):
        """``(seq, run_id, step or None, key)`` or ``None`` for a sample too short."""
        return self._read(data)


def _type_name(msg_type) -> str:
    name = getattr(msg_type, '__msgtype__', None)
    if name:
        return name
    # rosidl classes: hlwnet_msgs.msg._step_done.StepDone, hlwnet_msgs.srv._admit_handover...
    parts = msg_type.__module__.split('.')
    return f'{parts[0]}/{parts[1] if len(parts) > 1 else "msg"}/{msg_type.__name__}'
