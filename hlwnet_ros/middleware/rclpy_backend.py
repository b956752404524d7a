"""The rclpy backend: the middleware API as a thin layer over rclpy (ROS 2 Jazzy).

rclpy comes from the venv's Jazzy wheels (``make venv``) or a sourced ROS 2 install.
Everything ROS does itself is left to rclpy (the rmw, ``--ros-args``, parameters
services, ``/clock`` and ``use_sim_time``, logging, the graph). This layer only adds what the
Cyclone backend promises too: the same parameter type checks and validators (a bad value
is a :class:`~hlwnet_ros.errors.ConfigError`), ``validate`` hooks and exception-safe
callbacks on subscriptions, services and timers, automatic ``seq`` numbers, the graph's
service QoS, ``get_clock().now()`` in nanoseconds, and one single-threaded executor for
every node of the process (``--compose``). Message types are the rosidl ones of
hlwnet_msgs as colcon built it (``install/``).
"""

import importlib
import os
import sys
import time
import traceback

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions

from hlwnet_ros.errors import ConfigError
from hlwnet_ros.middleware import params as P
from hlwnet_ros.middleware.graph_wait import GraphWaitMixin
from hlwnet_ros.middleware.param_store import Parameter, validate_value
from hlwnet_ros.middleware.qos import SERVICES, as_qos

NAME = 'rclpy'
_executor = None
IDLE_S = 0.25
"""Longest wait inside the executor. Without rclpy's signal handlers (see :func:`init`) a
SIGINT or SIGTERM is handled when the wait returns, so no wait is unbounded."""
_first_discovery = None
"""``(ROS_AUTOMATIC_DISCOVERY_RANGE, FASTRTPS_DEFAULT_PROFILES_FILE)`` of the first init."""
EXECUTOR_ENV = 'HLWNET_RCLPY_EXECUTOR'
EXECUTORS = ('single-threaded', 'events')
DEFAULT_EXECUTOR = 'events'
"""rclpy's executor for every node of a process (``HLWNET_RCLPY_EXECUTOR`` picks)."""
_nodes = []
"""Every middleware node of this process (destroyed by :func:`shutdown`)."""
_NO_REPLY = object()
"""What a service callback that raised returns: the reply is not sent."""


def _interface(name, kind):
    """The rosidl class of ``pkg/<kind>/Name`` (``pkg/Name`` accepted).

    rosidl_runtime_py (where ROS keeps ``get_message``) is not among the PyPI wheels; what
    it does is this import.
    """
    parts = name.split('/')
    if len(parts) == 2:
        parts = [parts[0], kind, parts[1]]
    if len(parts) != 3 or parts[1] != kind or not all(parts):
        raise ConfigError(f'{name!r} is not a {kind} type name (pkg/{kind}/Name)')
    try:
        return getattr(importlib.import_module(f'{parts[0]}.{kind}'), parts[2])
    except (AttributeError, ImportError) as exc:
        raise ConfigError(f'{kind} type {name!r} is not available to rclpy ({exc}); run '
                          '`make venv` (it builds msg_schemas/ with colcon) or source '
                          'install/setup.bash, or use HLWNET_MIDDLEWARE=cyclonedds') from None


def get_message_type(name):
    """The rosidl message class of ``pkg/msg/Name`` (``hlwnet_msgs`` must be built)."""
    return _interface(name, 'msg')


def get_service_type(name):
    """The rosidl service class of ``pkg/srv/Name``."""
    return _interface(name, 'srv')


def to_profile(qos) -> QoSProfile:
    """The rclpy ``QoSProfile`` of a middleware :class:`~hlwnet_ros.middleware.qos.QoS`."""
    qos = as_qos(qos)
    return QoSProfile(
        reliability=ReliabilityPolicy.RELIABLE if qos.reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=(DurabilityPolicy.TRANSIENT_LOCAL if qos.transient_local
                    else DurabilityPolicy.VOLATILE),
        history=HistoryPolicy.KEEP_ALL if qos.keep_all else HistoryPolicy.KEEP_LAST,
        depth=max(qos.depth, 1))


def _report_raise(logger, what: str) -> None:
    """Log the exception being handled, at most once a second.

    A callback's exception is reported here instead of ending the executor's spin, which
    is what rclpy does with it.
    """
    logger.error(f'{what} raised:\n{traceback.format_exc()}', throttle_duration_sec=1.0)


def _has_seq(msg_type):
    return 'seq' in msg_type.get_fields_and_field_types()


class _Clock:
    """``now()`` in ns over an rclpy clock (so node code is backend-independent)."""

    def __init__(self, clock, time_type):
        self._clock = clock
        self._time_type = time_type

    @property
    def uses_sim_time(self):
        return self._clock.ros_time_is_active

    def now(self) -> int:
        return self._clock.now().nanoseconds

    def now_msg(self):
        return self._clock.now().to_msg()

    def wall_msg(self):
        sec, nsec = divmod(time.time_ns(), 1_000_000_000)
        return self._time_type(sec=sec, nanosec=nsec)


class _Publisher:
    def __init__(self, pub, msg_type):
        self._pub, self.msg_type, self.seq = pub, msg_type, 0
        self.topic_name = pub.topic_name
        self._auto_seq = _has_seq(msg_type)

    def publish(self, msg):
        if self._auto_seq:
            self.seq += 1
            msg.seq = self.seq
        self._pub.publish(msg)

    def publish_raw(self, data):
        self._pub.publish(bytes(data))

    def get_subscription_count(self):
        return self._pub.get_subscription_count()


class _Client:
    def __init__(self, client, srv_type):
        self._client, self._seq = client, 0
        self._auto_seq = _has_seq(srv_type.Request)
        self.service_name = client.srv_name

    def call_async(self, request):
        self._seq += 1
        if self._auto_seq:
            request.seq = self._seq
        return self._client.call_async(request)

    def wait_for_service(self, timeout_sec=None):
        return self._client.wait_for_service(timeout_sec=timeout_sec)

    def service_is_ready(self):
        return self._client.service_is_ready()

    def remove_pending_request(self, future):
        self._client.remove_pending_request(future)


class Node(GraphWaitMixin):
    """The middleware ``Node`` on rclpy (same constructor and methods as on Cyclone DDS)."""

    def __init__(self, node_name, *, argv=None, namespace='', domain_id=None,
                 parameter_overrides=None):
        argv = sys.argv[1:] if argv is None else list(argv)
        init(argv, domain_id)
        from rclpy.parameter import Parameter as RosParameter
        overrides = [RosParameter(k, value=v) for k, v in (parameter_overrides or {}).items()]
        self._node = rclpy.create_node(node_name, namespace=namespace or None, cli_args=argv,
                                       parameter_overrides=overrides)
        _executor.add_node(self._node)
        _nodes.append(self)
        time_type = get_message_type('builtin_interfaces/msg/Time')
        self._clock = _Clock(self._node.get_clock(), time_type)
        self._fqn = self._node.get_fully_qualified_name()
        self._declared = {}

    def __getattr__(self, name):
        # get_name, get_namespace, get_logger, count_publishers, ... come from rclpy.
        node = self.__dict__.get('_node')
        if node is None:
            raise AttributeError(name)
        return getattr(node, name)

    def get_clock(self):
        """Clock with ``now()`` in ns (sim time when ``use_sim_time``)."""
        return self._clock

    def declare_parameter(self, name, default, description='', validator=None):
        """Declare through rclpy; type and validator checked as on the Cyclone backend."""
        from rcl_interfaces.msg import ParameterDescriptor
        P.check_name(name)
        kind = P.type_name(default)
        if name == 'use_sim_time' and self._node.has_parameter(name):
            param = self._node.get_parameter(name)
        else:
            param = self._node.declare_parameter(
                name, default, ParameterDescriptor(description=description,
                                                   dynamic_typing=True))
        value = P.coerce(param.value, kind)
        if value is None:
            raise ConfigError(f'parameter {name!r} of node {self._fqn} must be '
                              f'{P.describe_type(kind)}; got {param.value!r}')
        reason = validate_value(validator, value)
        if reason is not None:
            raise ConfigError(f'parameter {name!r} of node {self._fqn} = {value!r} is invalid: '
                              f'{reason}')
        result = Parameter(name, value, kind, description, 'rclpy')
        self._declared[name] = result
        return result

    def get_parameter(self, name):
        """A parameter declared through :meth:`declare_parameter`."""
        return self._declared.get(name) or self._node.get_parameter(name)

    def create_publisher(self, msg_type, topic, qos):
        """Publisher that fills ``seq``."""
        msg_type = get_message_type(msg_type) if isinstance(msg_type, str) else msg_type
        return _Publisher(self._node.create_publisher(msg_type, topic, to_profile(qos)), msg_type)

    def create_subscription(self, msg_type, topic, callback, qos, *, validate=None, raw=False):
        """Subscription whose callback errors and rejected messages are logged, not fatal."""
        msg_type = get_message_type(msg_type) if isinstance(msg_type, str) else msg_type
        logger = self._node.get_logger()

        def guarded(msg):
            try:
                verdict = None if validate is None else validate(msg)
                if verdict is not None and verdict is not True:
                    logger.warn(f'dropped a message on {topic}: {verdict}',
                                throttle_duration_sec=1.0)
                    return
                callback(msg)
            except Exception:  # noqa: BLE001 - keep the executor alive
                _report_raise(logger, f'callback for {topic}')
        return self._node.create_subscription(msg_type, topic, guarded, to_profile(qos), raw=raw)

    def set_subscription_waking(self, subscription, waking: bool) -> None:
        """No-op: rclpy's executor delivers every sample as it comes."""

    def deliver_pending(self, subscription) -> int:
        """0: rclpy's executor has already delivered what arrived."""
        return 0

    def create_service(self, srv_type, srv_name, callback):
        """Service with the graph's service QoS; the response's ``seq`` is filled per server.

        A callback that raises is logged and sends no reply (as on the Cyclone backend);
        rclpy itself would let the exception end the executor's spin.
        """
        srv_type = get_service_type(srv_type) if isinstance(srv_type, str) else srv_type
        counter = [0]
        auto_seq = _has_seq(srv_type.Response)
        logger = self._node.get_logger()

        def serve(request, response):
            try:
                response = callback(request, response)
            except Exception:  # noqa: BLE001 - one bad request must not end the node
                _report_raise(logger, f'service {srv_name} callback (no reply sent)')
                return _NO_REPLY
            if auto_seq:
                counter[0] += 1
                response.seq = counter[0]
            return response
        service = self._node.create_service(srv_type, srv_name, serve,
                                            qos_profile=to_profile(SERVICES))
        send = service.send_response
        # the executor sends whatever the callback returned: skip the no-reply marker
        service.send_response = lambda response, header: (
            None if response is _NO_REPLY else send(response, header))
        return service

    def create_client(self, srv_type, srv_name):
        """Client with the graph's service QoS whose requests get ``seq`` filled."""
        srv_type = get_service_type(srv_type) if isinstance(srv_type, str) else srv_type
        return _Client(self._node.create_client(srv_type, srv_name,
                                                qos_profile=to_profile(SERVICES)), srv_type)

    def create_timer(self, timer_period_sec, callback):
        """Timer on the node's ROS clock; a callback that raises is logged, not fatal."""
        logger = self._node.get_logger()

        def guarded():
            try:
                callback()
            except Exception:  # noqa: BLE001 - keep the executor alive
                _report_raise(logger, 'timer callback')
        timer = self._node.create_timer(timer_period_sec, guarded)
        node, real_destroy = self._node, timer.destroy

        def destroy():
            # Timer.destroy() alone leaves the timer in the node's list (and wait set);
            # Node.destroy_timer() removes it, then calls the real Timer.destroy()
            timer.destroy = real_destroy
            node.destroy_timer(timer)
        timer.destroy = destroy
        return timer

    def count_services(self, srv_name):
        """1 if a server of ``srv_name`` is known to the graph, else 0."""
        fq = self._node.resolve_service_name(srv_name)
        return int(any(name == fq for name, _ in self._node.get_service_names_and_types()))

    def unused_parameter_overrides(self):
        """Not tracked on rclpy (rclpy keeps overrides internally)."""
        return []

    def _spin_once(self, timeout_sec):
        _executor.spin_once(timeout_sec=timeout_sec)

    def destroy_node(self):
        """Remove from the executor and destroy the rclpy node."""
        if self in _nodes:
            _nodes.remove(self)
        if _executor is not None:
            _executor.remove_node(self._node)
        self._node.destroy_node()


def init(argv=None, domain_id=None):
    """``rclpy.init`` once per process, and the shared executor."""
    global _executor
    if not rclpy.ok():
        _check_discovery_unchanged()
        # No global ROS arguments: each node's --ros-args go to that node alone (given as
        # the first node's, its __ns/__node/-p would apply to every later node here).
        # Python's own SIGINT/SIGTERM behaviour, as on the Cyclone backend: rclpy's handlers
        # would turn SIGTERM into a context shutdown, also in processes forked later
        # (a multiprocessing pool's terminate() then waits forever on its workers).
        rclpy.init(args=['hlwnet'], domain_id=domain_id,
                   signal_handler_options=SignalHandlerOptions.NO)
    elif domain_id is not None and domain_id != _domain_of_context():
        raise ConfigError(f'rclpy runs on domain {_domain_of_context()} in this process; a node '
                          f'on domain {domain_id} needs shutdown() first (one context, one '
                          'domain)')
    if _executor is None:
        try:
            _executor = make_executor(os.environ.get(EXECUTOR_ENV) or DEFAULT_EXECUTOR)
        except BaseException:
            rclpy.try_shutdown()
            raise
    return _executor


def _domain_of_context() -> int:
    return rclpy.get_default_context().get_domain_id()


def make_executor(name: str):
    """A new rclpy executor by name: ``single-threaded`` or ``events``.

    ``events`` is ``rclpy.experimental.EventsExecutor`` (C++; rclpy calls it experimental).
    It is only ever driven by ``spin_once`` here: its ``spin()`` stalled in two probes of
    ROS2_INTEROP.md section 0.
    """
    if name == 'single-threaded':
        return SingleThreadedExecutor()
    if name == 'events':
        import contextlib
        from rclpy.experimental import EventsExecutor
        # it enables faulthandler on sys.stderr, which must be a real file (not so under
        # pytest's capture): the process's own stderr is
        with contextlib.redirect_stderr(sys.__stderr__ or sys.stderr):
            return EventsExecutor()
    raise ConfigError(f'{EXECUTOR_ENV}={name!r}: expected one of {", ".join(EXECUTORS)}')


def first_discovery():
    """``(range, profile)`` this process's Fast DDS started with; ``None`` before then."""
    return _first_discovery


def _check_discovery_unchanged():
    """Apply this host's discovery settings; refuse to change the profile mid-process.

    Fast DDS reads ``FASTRTPS_DEFAULT_PROFILES_FILE`` once per process: a process that
    started it without the loopback profile would, asked for it later, run with
    ``SYSTEM_DEFAULT`` discovery and the built-in transports (multicast off the host).
    """
    global _first_discovery
    from hlwnet_ros.middleware.ros_env import PROFILE_ENV, RANGE_ENV, apply_discovery
    apply_discovery(os.environ)
    now = (os.environ.get(RANGE_ENV), os.environ.get(PROFILE_ENV))
    if _first_discovery is None:
        _first_discovery = now
    elif now != _first_discovery and now[1]:
        raise ConfigError(
            f'Fast DDS was started in this process with {RANGE_ENV}={_first_discovery[0]}'
            f' and no profile; it reads {PROFILE_ENV} only once per process, so the graph '
            f'of {now[1]} cannot be joined from here: run it from a fresh process '
            '(hlwnet run)')


def ok():
    """Whether rclpy is initialised."""
    return rclpy.ok()


def spin_once(node=None, timeout_sec=None):
    """Run ready callbacks of every node of the process (waiting at most :data:`IDLE_S`)."""
    if _executor is not None:
        _executor.spin_once(timeout_sec=IDLE_S if timeout_sec is None
                            else min(timeout_sec, IDLE_S))


def spin(node=None):
    """Spin every node of the process until shutdown (or SIGINT / SIGTERM)."""
    while _executor is not None and rclpy.ok():
        _executor.spin_once(timeout_sec=IDLE_S)


def spin_until_future_complete(node, future, timeout_sec=None):
    """Spin until ``future`` completes or ``timeout_sec`` passes; return ``future.done()``.

    A loop of ``spin_once``: rclpy's own ``spin_until_future_complete`` costs 7.5-8.3 ms
    p50 per service call here, the loop 0.27 ms (ROS2_INTEROP.md section 0).
    """
    deadline = None if timeout_sec is None else time.monotonic() + timeout_sec
    while not future.done() and _executor is not None:
        left = IDLE_S if deadline is None else deadline - time.monotonic()
        if left <= 0:
            break
        _executor.spin_once(timeout_sec=min(left, IDLE_S))
    return future.done()


def shutdown():
    """Destroy the executor and shut rclpy down."""
    global _executor
    # Destroy this process's nodes first: a node left alive keeps its context, and with it
    # the DDS participant, its endpoints and their matches, until garbage collection.
    for node in list(_nodes):
        node.destroy_node()
    if _executor is not None:
        _executor.shutdown()
        _executor = None
    rclpy.try_shutdown()
