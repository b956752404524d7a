"""``hlwnet replay``: republish a bag onto a live graph with its recorded timing.

Every recorded topic gets a publisher with the QoS the bag lists for it (so a transient-local
topology still reaches late joiners) and its messages are sent as the recorded CDR bytes,
at wall time ``(log time - first log time) / rate`` after the start. ``/clock`` is replayed
from the bag; a bag without it gets a ``/clock`` message at each new log time, so nodes with
``use_sim_time:=true`` follow the replay. Between messages the node spins, so subscribers in
the same process are served too. Service traffic is republished as plain topics
(``<service>/request``, ``<service>/response``) of the request/response types. With a
Foxglove server (``hlwnet replay --foxglove``) the topics it has channels for go to it too,
at the same moments, stamped with their log (sim) time. Onto a live graph, every message
that carries a ``run_id`` is sent with the graph's (read from its ``/hlwnet/topology``;
:mod:`.restamp`), else the graph would drop it as another run's.
"""

import time

from hlwnet_ros.bags import metadata, schemas
from hlwnet_ros.bags.reader import BagReader
from hlwnet_ros.errors import ConfigError

CLOCK_TOPIC = '/clock'
CLOCK_TYPE = 'rosgraph_msgs/msg/Clock'
MAX_RATE = 1000.0


def check_rate(rate) -> float:
    """``--rate`` as a float in (0, 1000] (ConfigError otherwise)."""
    try:
        value = float(rate)
    except (TypeError, ValueError):
        raise ConfigError(f'--rate must be a number in (0, {MAX_RATE:g}]; got {rate!r}') from None
    if not 0.0 < value <= MAX_RATE:
        raise ConfigError(f'--rate must be in (0, {MAX_RATE:g}]; got {rate!r}')
    return value


LIVE_FIND_WAIT_S = 10.0
"""Longest wait for a live graph's ``/hlwnet/topology`` when a DDS participant holds one of
the domain's ports (Fast DDS may take seconds to match it; a quiet domain waits ``--delay``)."""
LIVE_MATCH_WAIT_S = 15.0
"""Longest wait for a live graph's readers of the replayed topics (after ``--delay``)."""


class Replayer:
    """Republishes one bag through a middleware node.

    Args:
        path: the bag folder or ``.mcap`` file.
        node: the node to publish from (default: a new ``hlwnet_replay`` node).
        rate: playback speed factor (2 = twice as fast as recorded).
        topics: topics to replay (default all).
        delay_s: wall seconds to wait after creating the publishers, so subscribers match.
        foxglove: a :class:`~hlwnet_ros.viz.foxglove_server.FoxgloveServer` to serve too.
    """

    def __init__(self, path, node=None, rate=1.0, topics=None, delay_s=1.0, foxglove=None):
        self.rate = check_rate(rate)
        if not delay_s >= 0:
            raise ConfigError(f'--delay must be >= 0 seconds; got {delay_s!r}')
        self.delay_s = float(delay_s)
        self.path = path
        self.topics = None if topics is None else list(topics)
        self._node = node
        self.foxglove = foxglove
        self.published = {}
        """``{topic: messages sent}`` after :meth:`run`."""
        self.run_id = None
        """The live graph's run id the messages were restamped with (None: none live)."""

    def _make_node(self):
        from hlwnet_ros.middleware import Node
        return Node('hlwnet_replay', argv=[])

    def _check_topics(self, bag):
        """Refuse ``--topics`` the bag does not hold (a typo would replay nothing)."""
        if self.topics is None:
            return
        unknown = sorted(set(self.topics) - set(bag.topic_types()))
        if unknown:
            raise ConfigError(f'--topics: {", ".join(unknown)} not in {bag.folder} (it has '
                              f'{len(bag.topic_types())} topics; see `hlwnet bag info '
                              f'{bag.folder}`)')

    def _publishers(self, node, bag):
        reg = bag.registry
        on_rclpy = any(cls.__module__ == 'hlwnet_ros.middleware.rclpy_backend'
                       for cls in type(node).__mro__)  # the node's backend, not the default
        pubs = {}
        for info in bag.topics():
            if self.topics is not None and info.name not in self.topics:
                continue
            name = schemas.real_type(reg, info.type)
            # rclpy publishes with its own (rosidl) classes; the bytes sent are the bag's
            msg_type = _rosidl_class(name) if on_rclpy else reg.message_class(name)
            pubs[info.name] = node.create_publisher(
                msg_type, info.name, metadata.qos_from_profiles(info.qos_profiles))
        return pubs

    def run(self) -> dict:
        """Replay the bag once; returns ``{'messages', 'wall_s', 'sim_s', 'published'}``."""
        import hlwnet_ros.middleware as mw
        with BagReader(self.path) as bag:
            self._check_topics(bag)  # before a DDS participant exists
            find_s = self.delay_s
            if self._node is None:  # a participant on the domain: a graph may take longer
                from hlwnet_ros.graph.domain_guard import domain_in_use
                from hlwnet_ros.middleware.discovery_config import domain_id
                if domain_in_use(domain_id()):
                    find_s = max(find_s, LIVE_FIND_WAIT_S)
            node = self._node or self._make_node()
            pubs = self._publishers(node, bag)
            clock = None
            if CLOCK_TOPIC not in bag.topic_types():
                from hlwnet_ros.middleware.qos import BEST_EFFORT_CLOCK
                clock = node.create_publisher(CLOCK_TYPE, CLOCK_TOPIC, BEST_EFFORT_CLOCK)
            from hlwnet_ros.bags.restamp import live_run_id, restampers
            started = time.monotonic()
            self.run_id = live_run_id(node, find_s)  # spins meanwhile; ends once found
            self._spin_for(mw, node, max(self.delay_s - (time.monotonic() - started), 0.0))
            if self.run_id is not None:  # a live graph reads these topics: let it match
                self._wait_for_readers(mw, node, pubs)
            restamp = {} if self.run_id is None else restampers(
                bag.registry, {t: schemas.real_type(bag.registry, ty)
                               for t, ty in bag.topic_types().items() if t in pubs},
                self.run_id)
            stats = self._play(mw, node, bag, pubs, clock, restamp)
        return stats

    def _play(self, mw, node, bag, pubs, clock, restamp):
        time_type = bag.registry.message_class('builtin_interfaces/msg/Time')
        clock_type = bag.registry.message_class(CLOCK_TYPE)
        self.published = {topic: 0 for topic in pubs}
        start_wall, first_ns, last_ns = time.monotonic(), None, None
        for topic, _, log_ns, data in bag.raw_messages(list(pubs)):
            first_ns = log_ns if first_ns is None else first_ns
            due = start_wall + (log_ns - first_ns) / 1e9 / self.rate
            self._spin_until(mw, node, due)
            if clock is not None and log_ns != last_ns:
                sec, nsec = divmod(log_ns, 1_000_000_000)
                clock.publish(clock_type(clock=time_type(sec=sec, nanosec=nsec)))
            last_ns = log_ns
            if topic in restamp:
                data = restamp[topic](data)
            pubs[topic].publish_raw(data)
            if self.foxglove is not None and topic in self.foxglove.channels:
                self.foxglove.log(topic, data, log_ns)
            self.published[topic] += 1
        mw.spin_once(node, timeout_sec=0.0)
        return {'messages': sum(self.published.values()), 'wall_s': time.monotonic() - start_wall,
                'sim_s': 0.0 if first_ns is None else (last_ns - first_ns) / 1e9,
                'published': dict(self.published)}

    @staticmethod
    def _spin_until(mw, node, due):
        while True:
            left = due - time.monotonic()
            if left <= 0:
                return
            mw.spin_once(node, timeout_sec=min(left, 0.05))

    def _spin_for(self, mw, node, seconds):
        self._spin_until(mw, node, time.monotonic() + seconds)

    def _wait_for_readers(self, mw, node, pubs) -> None:
        """Onto a live graph: until every publisher has a reader and the counts hold still.

        What is sent before a volatile reader matches never reaches it (Fast DDS takes
        seconds on a loaded host, longer than ``--delay``); at most
        :data:`LIVE_MATCH_WAIT_S`.
        """
        deadline = time.monotonic() + LIVE_MATCH_WAIT_S
        last, steady_since = None, time.monotonic()
        while time.monotonic() < deadline:
            counts = [p.get_subscription_count() for p in pubs.values()]
            if counts != last:
                last, steady_since = counts, time.monotonic()
            elif min(counts, default=1) > 0 and time.monotonic() - steady_since >= 0.5:
                return
            mw.spin_once(node, timeout_sec=0.05)


def _rosidl_class(type_name: str):
    """The rosidl class of ``pkg/msg/Name`` or of a service's ``pkg/srv/Name_Event``."""
    from hlwnet_ros.middleware import rclpy_backend
    package, kind, name = type_name.split('/')
    if kind == 'srv' and name.endswith('_Event'):
        return rclpy_backend.get_service_type(f'{package}/srv/{name[:-len("_Event")]}').Event
    return rclpy_backend.get_message_type(type_name)
