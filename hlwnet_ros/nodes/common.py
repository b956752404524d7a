"""What every graph node shares: message classes, sim-time stamps, the topology check.

:class:`GraphNodeMixin` is mixed into each node class next to the middleware ``Node``.
It also stamps the run's ``run_id`` on everything the node publishes, requests or answers,
and puts :class:`~.sender_checks.SenderChecks` in front of every subscription and service
callback (samples of another run, replayed or out of step are dropped and counted).
Stamps are taken from the step (``step * step_s``), not from the node's clock: in lockstep
a ``/clock`` message (best effort) may arrive after the step's data, and the stamp must not
depend on that race. The clock still follows ``/clock`` with ``use_sim_time:=true``.
"""

from hlwnet_ros.errors import ConfigError
from hlwnet_ros.middleware import get_message_type, get_service_type
from hlwnet_ros.middleware.names import UNKNOWN_NODE, endpoint_node_name  # noqa: F401
from hlwnet_ros.nodes import topics
from hlwnet_ros.nodes.conversions import stamp
from hlwnet_ros.nodes.sender_checks import SenderChecks

ONE_SHOT_MIN_S = 1e-6
"""Shortest one-shot wait: a time already past fires after one pass of the loop."""


class GraphNodeMixin:
    """Helpers for nodes that know the run (``self.params``, a :class:`RunParams`)."""

    finishes = False
    """Whether the process may end when this node is done (see :mod:`.process`)."""
    exit_code = None

    def msg_type(self, name):
        """Message class of ``name`` (``pkg/msg/Name``)."""
        return get_message_type(name)

    def srv_type(self, name):
        """Service type of ``name`` (``pkg/srv/Name``)."""
        return get_service_type(name)

    def stamp_of(self, step: int):
        """``builtin_interfaces/Time`` of ``step`` in simulation time."""
        return stamp(step, self.params.step_s, self._time_type)

    def init_graph_node(self, params) -> None:
        """Remember the run and prepare the stamp type and the fatal-error slot."""
        self.params = params
        self._time_type = get_message_type('builtin_interfaces/msg/Time')
        self._fatal = None
        self.run_id = params.run_id
        # realtime nodes work on the newest sample: only lockstep has a step window, and
        # steps in order per sender (a realtime heartbeat may run ahead of a report)
        self.checks = SenderChecks(params.run_id, params.n_steps, self.get_logger(),
                                   None if params.realtime else self.step_window,
                                   steps_in_order=not params.realtime,
                                   allowed_writers=params.allow_writers)
        # Cyclone tells a node each sample's writer: the checks keep a sample about UE k
        # to ue_k's own writers (rclpy 7.1.5 cannot: the orchestrator's writer watch does)
        track = getattr(self, 'track_writers', None)
        if track is not None:
            track()

    def step_window(self, topic: str):
        """``(lo, hi)``: the steps this node accepts on ``topic`` now (``None`` = any).

        Lockstep nodes override it with the step they work on (and the next).
        """
        return None

    # --- the run id out, the checks in -----------------------------------------------------
    # rclpy's signatures pass through (rclpy.node.Node's own __init__ and TimeSource call
    # these with keywords such as qos_profile= and callback_group=)
    def create_publisher(self, msg_type, topic, *args, **kwargs):
        """The backend's publisher; each message also gets this run's ``run_id``."""
        pub = super().create_publisher(msg_type, topic, *args, **kwargs)
        pub.publish = _stamping(pub.publish, getattr(self, 'run_id', 0))
        return pub

    def create_subscription(self, msg_type, topic, callback, *args, validate=None,
                            raw=False, **kwargs):
        """The backend's subscription behind this node's :class:`SenderChecks`."""
        checks = getattr(self, 'checks', None)
        if checks is None:
            return super().create_subscription(msg_type, topic, callback, *args,
                                               validate=validate, raw=raw, **kwargs)
        inner = callback
        holder = []  # the backend's subscription: which writer sent the sample being checked
        writer = None
        if getattr(self, 'sample_writer_node', None) is not None:
            def writer():
                return self.sample_writer_node(holder[0])
        if raw:
            accept = checks.raw_filter(topic, msg_type, writer)
            if accept is None:
                return super().create_subscription(msg_type, topic, callback, *args,
                                                   validate=validate, raw=raw, **kwargs)
        else:
            check = checks.validator(topic, validate, writer)

            def accept(msg):
                return check(msg) is None

        # in the callback, not as the backend's validate hook: a flood is dropped at the
        # cost of the checks (rclpy's logger, which the hook's drops go through, inspects
        # the caller's source on every call, throttled or not: ~5 ms a sample)
        def callback(msg):
            if accept(msg):
                inner(msg)
        sub = super().create_subscription(msg_type, topic, callback, *args, raw=raw, **kwargs)
        holder.append(sub)
        return sub

    def create_service(self, srv_type, srv_name, callback, *args, **kwargs):
        """The backend's service; a request of another run gets an empty (refusing) reply."""
        run_id = getattr(self, 'run_id', 0)
        checks = getattr(self, 'checks', None)

        def checked(request, response):
            theirs = getattr(request, 'run_id', run_id)
            if theirs == run_id:
                response = callback(request, response)
            elif checks is not None:
                checks._drop('run_id', srv_name, f'request of run {theirs:#x}')
            if hasattr(response, 'run_id'):
                response.run_id = run_id
            return response
        return super().create_service(srv_type, srv_name, checked, *args, **kwargs)

    def create_client(self, srv_type, srv_name, *args, **kwargs):
        """The backend's client; each request also gets this run's ``run_id``."""
        client = super().create_client(srv_type, srv_name, *args, **kwargs)
        client.call_async = _stamping(client.call_async, getattr(self, 'run_id', 0))
        return client

    def subscribe_topology(self) -> None:
        """Check the simulator's topology against this node's scenario when it arrives."""
        self.create_subscription(topics.TYPES[topics.TOPOLOGY], topics.TOPOLOGY,
                                 self.on_topology, topics.QOS[topics.TOPOLOGY])

    def on_topology(self, msg) -> None:
        """A topology of another scenario means the nodes were started inconsistently."""
        mine = self.params.scenario.physics_hash()
        if msg.physics_hash != mine or msg.n_ues != self.params.n_ues:
            self.fail(f'the simulator runs scenario hash {msg.physics_hash} with {msg.n_ues} '
                      f'UEs; this node was started for hash {mine} with {self.params.n_ues} '
                      'UEs: give every node the same parameters')

    def one_shot_timer(self, delay_s: float, callback):
        """A timer that calls ``callback()`` once, ``delay_s`` from now, and is then gone.

        Returns the timer, for :meth:`cancel_timer` before it fires.
        """
        holder = []

        def fire():
            self.cancel_timer(holder[0])
            callback()
        holder.append(self.create_timer(max(delay_s, ONE_SHOT_MIN_S), fire))
        return holder[0]

    @staticmethod
    def cancel_timer(timer) -> None:
        """Stop ``timer`` and drop it from the loop (both backends' timers can do so)."""
        timer.cancel()
        destroy = getattr(timer, 'destroy', None)
        if destroy is not None:
            destroy()

    def fail(self, message: str) -> None:
        """Stop the process at the next tick with ``message`` (exit code 2)."""
        self.get_logger().error(message)
        self._fatal = message

    def tick(self) -> None:
        """Run after every spin; raises the error recorded by :meth:`fail`."""
        if self._fatal is not None:
            raise ConfigError(self._fatal)


def graph_node_names(n_ues: int, n_aps: int) -> set:
    """Every node name a graph of ``n_ues`` UEs and ``n_aps`` APs may have."""
    return ({topics.ue_node(k) for k in range(n_ues)} | {topics.ap_node(a) for a in range(n_aps)}
            | {topics.SIM_NODE, topics.RECORDER_NODE, topics.CONTROLLER_NODE})


def check_id(name: str, value: int, count: int, what: str) -> int:
    """``value`` if it is in ``[0, count)``; else ConfigError naming parameter ``name``."""
    if not 0 <= value < count:
        raise ConfigError(f'parameter {name} = {value} is not a valid {what}: it must be in '
                          f'[0, {count - 1}] (set it with --ros-args -p {name}:=K)')
    return value


def _stamping(send, run_id: int):
    """``send`` (a publish or a ``call_async``) that first puts ``run_id`` on what it sends."""
    def stamped(msg):
        if hasattr(msg, 'run_id'):
            msg.run_id = run_id
        return send(msg)
    return stamped
