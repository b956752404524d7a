"""The per-process Cyclone DDS context: one participant, one WaitSet, one executor loop.

Every node of a process (one, or all of them with ``--compose``) shares this participant,
so the process is one entry against the participant limit, and a single-threaded loop
serves all of their readers, timers and service replies. ``spin_once`` waits on the
WaitSet (woken by data, by a guard condition, or by the next wall timer), takes the
samples of exactly the readers that fired and runs their callbacks.
"""

import atexit
import time

from cyclonedds.core import DDSException, GuardCondition
from cyclonedds.domain import DomainParticipant
from cyclonedds.qos import Policy, Qos
from cyclonedds.topic import Topic

from hlwnet_ros.errors import HlwnetError
from hlwnet_ros.middleware import discovery_config, msg_types
from hlwnet_ros.middleware.cyclone_backend.idl_types import IdlTypes
from hlwnet_ros.middleware.cyclone_backend.waitset import IndexedWaitSet

GUARD_KEY = 0
SIGNAL_POLL_NS = 100_000_000
"""Longest single wait (0.1 s), so Ctrl-C and SIGTERM are handled promptly."""
RETRY_POLL_NS = 5_000_000
"""Wait while replies are held back for a client that is not matched yet (5 ms)."""
SERVICE_REFRESH_S = 0.25
"""How often the loop lets services learn newly matched clients (cheap when none are)."""


class Context:
    """DDS participant and executor shared by all nodes of this process.

    Args:
        domain_id: DDS domain; default ``ROS_DOMAIN_ID`` (or 0).
    """

    def __init__(self, domain_id=None):
        self.discovery_mode = discovery_config.apply()
        self.domain_id = discovery_config.domain_id() if domain_id is None else int(domain_id)
        try:
            # enclave=/; makes ROS tools treat us as a ROS participant, not a bare DDS app.
            self.participant = DomainParticipant(self.domain_id,
                                                 qos=Qos(Policy.Userdata(b'enclave=/;')))
        except DDSException as exc:
            raise HlwnetError(
                f'cannot create a DDS participant on domain {self.domain_id}: {exc}. At most '
                f'{discovery_config.MAX_PARTICIPANTS} participants fit on one host and domain; '
                'run `hlwnet doctor` to see the configuration in use') from None
        self.registry = msg_types.registry()
        self.idl = IdlTypes(self.registry)
        self.waitset = IndexedWaitSet(self.participant)
        self._guard = GuardCondition(self.participant)
        self.waitset.attach(self._guard, GUARD_KEY)
        self._handlers = {}
        self._next_key = GUARD_KEY + 1
        self._topics = {}
        self.nodes = []
        self.timers = []
        self._retry = []
        self._services = []
        self._services_refreshed = 0.0
        self.time_source = None
        self._clock_sub = None
        self.graph = None
        self._node_writers = None
        from hlwnet_ros.middleware.graph_info import ParticipantInfo
        self.participant_info = ParticipantInfo(self)
        self.ok = True
        atexit.register(self.shutdown)

    # --- entities ---------------------------------------------------------------------
    def topic(self, dds_name, typename, request_header=False):
        """The DDS topic ``dds_name`` of ROS type ``typename`` (created once per process)."""
        topic = self._topics.get(dds_name)
        if topic is None:
            topic = Topic(self.participant, dds_name, self.idl.get(typename, request_header))
            self._topics[dds_name] = topic
        return topic

    def add_handler(self, condition, handler) -> int:
        """Call ``handler()`` from the loop whenever ``condition`` triggers; return its key."""
        key = self._next_key
        self._next_key += 1
        self._handlers[key] = handler
        self.waitset.attach(condition, key)
        return key

    def remove_handler(self, key) -> None:
        """Forget a handler added with :meth:`add_handler`."""
        self.waitset.detach(key)
        self._handlers.pop(key, None)

    def add_service(self, service) -> None:
        """Let the loop refresh ``service``'s view of its clients now and then."""
        self._services.append(service)

    def add_retry(self, retry) -> None:
        """Call ``retry()`` every loop iteration until it returns False (held-back replies)."""
        if retry not in self._retry:
            self._retry.append(retry)

    def wake(self) -> None:
        """Make a blocked :meth:`spin_once` return."""
        self._guard.set(True)

    def graph_cache(self):
        """The :class:`~hlwnet_ros.middleware.graph_info.GraphCache` (created on first use)."""
        if self.graph is None:
            from hlwnet_ros.middleware.graph_info import GraphCache
            self.graph = GraphCache(self)
        return self.graph

    def node_writers(self):
        """The :class:`~hlwnet_ros.middleware.graph_info.NodeWriters` (created on first use)."""
        if self._node_writers is None:
            from hlwnet_ros.middleware.graph_info import NodeWriters
            self._node_writers = NodeWriters(self)
        return self._node_writers

    def sim_time_source(self, logger):
        """The shared ``/clock`` time source (subscribes to ``/clock`` on first use).

        ``/clock`` comes every simulation step to every sim-time node; waking each process
        for it costs more CPU than anything else a lockstep step asks of most nodes. So the
        reader only wakes the loop while a sim-time timer waits on it
        (:meth:`clock_wakes_loop`); otherwise its samples are taken before every dispatch
        and whenever a sim-time clock is read, so callbacks and ``now()`` see the latest
        ``/clock`` as if it had been delivered on arrival.
        """
        if self.time_source is None:
            from hlwnet_ros.middleware.clock import TimeSource, from_msg
            from hlwnet_ros.middleware.cyclone_backend.entities import Subscription
            from hlwnet_ros.middleware.qos import BEST_EFFORT_CLOCK
            clock_type = self.registry.message_class('rosgraph_msgs/msg/Clock')
            self._clock_sub = Subscription(self, logger, clock_type, '/clock',
                                           lambda msg: source.update(from_msg(msg.clock)),
                                           BEST_EFFORT_CLOCK)
            source = TimeSource(refresh=self._refresh_clock)
            self.time_source = source
            self._clock_sub.set_waking(False)
        return self.time_source

    def clock_wakes_loop(self) -> None:
        """Let ``/clock`` wake the loop from now on (a sim-time timer needs it)."""
        if self._clock_sub is not None:
            self._clock_sub.set_waking(True)

    def _refresh_clock(self) -> None:
        sub = self._clock_sub
        if sub is not None and not sub.waking and self.ok:
            sub.deliver_pending()

    def clock_reader_gid(self) -> bytes:
        """GUID of the shared ``/clock`` reader (listed under every sim-time node)."""
        return self._clock_sub.gid

    # --- executor -----------------------------------------------------------------------
    def spin_once(self, timeout_sec=None) -> bool:
        """Handle what is ready, waiting up to ``timeout_sec`` (None: until something is)."""
        if not self.ok:
            return False
        self.participant_info.flush()
        deadline = None if timeout_sec is None else time.monotonic_ns() + int(timeout_sec * 1e9)
        while True:
            wait_ns = self._wait_budget(deadline)
            keys = self.waitset.wait(wait_ns)
            worked = self._dispatch(keys)
            if not self.ok:  # a callback shut the process down
                return worked
            worked = self._run_timers() or worked
            if self._retry:
                self._retry = [r for r in self._retry if r()]
            self._refresh_services()
            if worked or not self.ok or (deadline is not None and
                                         time.monotonic_ns() >= deadline):
                return worked

    def _refresh_services(self) -> None:
        """Every :data:`SERVICE_REFRESH_S`, when the loop runs anyway (no wake-up of its own)."""
        now = time.monotonic()
        if self._services and now - self._services_refreshed >= SERVICE_REFRESH_S:
            self._services_refreshed = now
            for service in self._services:
                service.refresh_clients()

    def _wait_budget(self, deadline):
        budget = SIGNAL_POLL_NS
        if deadline is not None:
            budget = min(budget, deadline - time.monotonic_ns())
        if self._retry:
            budget = min(budget, RETRY_POLL_NS)
        for timer in self.timers:
            if not timer.uses_sim_time and not timer.is_canceled():
                budget = min(budget, timer.time_until_next_call_ns())
        return max(0, budget)

    def _dispatch(self, keys) -> bool:
        worked = False
        if keys and self._clock_sub is not None:
            self._refresh_clock()  # callbacks see the sim time of the latest /clock
        for key in keys:
            if key == GUARD_KEY:
                self._guard.take()
                continue
            handler = self._handlers.get(key)
            if handler is not None:
                handler()
                worked = True
        return worked

    def _run_timers(self) -> bool:
        fired = False
        for timer in list(self.timers):
            fired = timer.fire_if_due() or fired
        return fired

    def spin(self) -> None:
        """Run the loop until :meth:`shutdown` (or Ctrl-C, which propagates)."""
        while self.ok:
            self.spin_once(None)

    def shutdown(self) -> None:
        """Delete the participant (peers see us leave at once) and stop the loop."""
        if not self.ok:
            return
        self.ok = False
        for node in list(self.nodes):
            node._closed = True
        self.waitset.close()
        self.participant._delete(self.participant._ref)
        self._topics.clear()
        self._handlers.clear()
