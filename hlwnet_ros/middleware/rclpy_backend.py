"""The rclpy backend: ``Node`` is a plain ``rclpy.node.Node`` subclass (ROS 2 Jazzy).

rclpy comes from the venv's Jazzy wheels (``make venv``) or a sourced ROS 2 install.
Everything ROS does itself is rclpy's own (the rmw, ``--ros-args``, parameters with their
descriptors and services, ``/clock`` and ``use_sim_time``, logging to ``/rosout``, timers,
the graph). This module adds only what the Cyclone backend promises too, as
rclpy-compatible supersets: the project's ``declare_parameter(name, default,
description, validator)`` form (a bad value is a :class:`~hlwnet_ros.errors.ConfigError`),
type names and :mod:`.qos` profiles where rclpy takes classes and ``QoSProfile``s, the
graph's service QoS by default, and the small helpers :mod:`.seq` (``seq`` numbering)
and :mod:`.callback_guards` (``validate`` hooks, exception-safe callbacks) behind
rclpy's own entity classes; plus one executor for every node of the process
(``--compose``). Message types are the rosidl ones of hlwnet_msgs as colcon built it
(``install/``).
"""

import array
import importlib
import os
import sys
import time

import rclpy
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.client import Client as RclpyClient
from rclpy.exceptions import ParameterException
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node as RclpyNode
from rclpy.parameter import Parameter as RosParameter
from rclpy.publisher import Publisher as RclpyPublisher
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.service import Service as RclpyService
from rclpy.signals import SignalHandlerOptions
from rclpy.timer import Timer as RclpyTimer

from hlwnet_ros.errors import ConfigError
from hlwnet_ros.middleware import params as P
from hlwnet_ros.middleware.callback_guards import (NO_REPLY, SubscriptionGuard, guard_service,
                                                   guard_timer)
from hlwnet_ros.middleware.graph_wait import GraphWaitMixin
from hlwnet_ros.middleware.param_checks import descriptor_fields, make_descriptor
from hlwnet_ros.middleware.param_store import validate_value
from hlwnet_ros.middleware.qos import SERVICES, as_qos
from hlwnet_ros.middleware.seq import SeqCounter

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
"""As rclpy's executor for every node of a process (``HLWNET_RCLPY_EXECUTOR`` picks)."""
_nodes = []
"""Every middleware node of this process (destroyed by :func:`shutdown`)."""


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
    """The rclpy ``QoSProfile`` of a middleware :class:`~hlwnet_ros.middleware.qos.QoS`.

    A ``QoSProfile`` passes through unchanged (rclpy's meaning).
    """
    if isinstance(qos, QoSProfile):
        return qos
    qos = as_qos(qos)
    return QoSProfile(
        reliability=ReliabilityPolicy.RELIABLE if qos.reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=(DurabilityPolicy.TRANSIENT_LOCAL if qos.transient_local
                    else DurabilityPolicy.VOLATILE),
        history=HistoryPolicy.KEEP_ALL if qos.keep_all else HistoryPolicy.KEEP_LAST,
        depth=max(qos.depth, 1))


class Publisher(RclpyPublisher):
    """As rclpy's ``Publisher``; :meth:`publish` fills ``seq`` (our extra, :mod:`..seq`)."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._numbering = SeqCounter(self.msg_type)

    @property
    def seq(self) -> int:
        """Sequence number of the last published message (our extra)."""
        return self._numbering.seq

    def publish(self, msg) -> None:
        """As rclpy's ``publish``; a message (not serialized bytes) gets the next ``seq``."""
        if not isinstance(msg, (bytes, bytearray, memoryview)):
            self._numbering.stamp(msg)
        super().publish(msg)

    def publish_raw(self, data) -> None:
        """Send already serialized CDR ``data`` unchanged (our extra, e.g. from a bag)."""
        super().publish(bytes(data))


class Client(RclpyClient):
    """As rclpy's ``Client``; :meth:`call_async` fills the request's ``seq`` (our extra)."""

    def call_async(self, request):
        """As rclpy's ``call_async``, the request numbered first."""
        self._numbering.stamp(request)
        return super().call_async(request)


class Service(RclpyService):
    """As rclpy's ``Service``: the response's ``seq`` is filled; a guarded failure sends none.

    The callback is wrapped in :func:`..callback_guards.guard_service`: when it raises,
    it returns :data:`..callback_guards.NO_REPLY` and :meth:`send_response` sends nothing
    (rclpy itself would let the exception end the executor's spin).
    """

    def send_response(self, response, header) -> None:
        """As rclpy's ``send_response``, skipping :data:`NO_REPLY` and numbering the reply."""
        if response is NO_REPLY:
            return
        self._numbering.stamp(response)
        super().send_response(response, header)


class Timer(RclpyTimer):
    """As rclpy's ``Timer``; ``destroy()`` also takes it off its node (as ``destroy_timer``).

    rclpy's ``Timer.destroy()`` alone leaves the timer in the node's list and wait set
    (a cancelled one-shot timer would be kept for the node's life).
    """

    def destroy(self) -> None:
        """Destroy the timer and remove it from its node."""
        node, self._hlwnet_node = getattr(self, '_hlwnet_node', None), None
        if node is None or not node.destroy_timer(self):  # destroy_timer calls destroy()
            super().destroy()


def _adopt(entity, cls, **attrs):
    """Make rclpy's ``entity`` an instance of our subclass ``cls`` (same layout)."""
    entity.__class__ = cls
    for name, value in attrs.items():
        setattr(entity, name, value)
    return entity


class Node(GraphWaitMixin, RclpyNode):
    """A plain ``rclpy.node.Node`` with this project's defaults and a few extras.

    Everything rclpy has is rclpy's own: ``get_logger()`` (``/rosout``), ``get_clock()``
    (a ``ROSClock``: ``/clock`` with ``use_sim_time``), timers, the graph API, the
    parameter services with their descriptors. The constructor takes rclpy's keyword
    arguments plus:

    Args:
        node_name: rclpy's.
        argv: our extra: the command line whose ``--ros-args`` go to this node (default
            ``sys.argv[1:]``; rclpy's ``cli_args``, when given, wins).
        namespace: rclpy's.
        domain_id: our extra: the DDS domain of the process's context (``rclpy.init``).
        parameter_overrides: rclpy's list of ``Parameter``, or (our extra) a
            ``{name: value}`` mapping.
        **kwargs: the rest of rclpy's ``Node`` arguments, as rclpy means them.

    Entities are rclpy's own classes with our extras in small subclasses (:class:`Publisher`,
    :class:`Client`, :class:`Service`, :class:`Timer`): ``seq`` numbering (:mod:`..seq`)
    and callback guards (:mod:`..callback_guards`).
    """

    def __init__(self, node_name, *, argv=None, namespace=None, domain_id=None,
                 parameter_overrides=None, cli_args=None, **kwargs):
        if cli_args is None:
            cli_args = sys.argv[1:] if argv is None else list(argv)
        init(cli_args, domain_id)
        if isinstance(parameter_overrides, dict):
            parameter_overrides = [RosParameter(k, value=v)
                                   for k, v in parameter_overrides.items()]
        super().__init__(node_name, namespace=namespace or None, cli_args=cli_args,
                         parameter_overrides=parameter_overrides, **kwargs)
        _executor.add_node(self)
        _nodes.append(self)

    # --- parameters ---------------------------------------------------------------------
    def declare_parameter(self, name, value=None, descriptor=None, ignore_override=False, *,
                          description=None, validator=None, read_only=None):
        """As rclpy's ``declare_parameter``, accepting this project's form as well.

        rclpy's meaning: ``declare_parameter(name, value, descriptor, ignore_override)``
        with a ``ParameterDescriptor`` (statically typed by ``value``'s type, unless the
        descriptor says ``dynamic_typing``). Our extra form, which the nodes use:
        ``declare_parameter(name, default, description, validator)``, i.e. a description
        string in ``descriptor``'s place and a validator in ``ignore_override``'s (both may
        also be given by keyword). It builds the descriptor itself
        (:func:`..param_checks.descriptor_fields`): type from the default, the
        description, the validator's bounds as ``integer_range``/``floating_point_range``
        and its text as ``additional_constraints``, and ``read_only`` true unless
        ``read_only=False`` (the nodes read their parameters once, in ``__init__``).

        Either form: an override of the wrong type or one the validator rejects raises
        :class:`~hlwnet_ros.errors.ConfigError` naming the node, the parameter and the
        value (as on the Cyclone backend); an integer is accepted for a float parameter.
        """
        if isinstance(descriptor, str):
            description, descriptor = descriptor, None
        if ignore_override is None or callable(ignore_override):
            validator, ignore_override = validator or ignore_override, False
        if name == 'use_sim_time':  # rclpy's own (its TimeSource declares it, through here)
            if self.has_parameter(name):
                return self.get_parameter(name)
            return super().declare_parameter(name, value, descriptor, ignore_override)
        if value is None or (descriptor is not None and descriptor.dynamic_typing):
            return super().declare_parameter(name, value, descriptor, ignore_override)
        P.check_name(name)
        kind = P.type_name(value)
        override = None if ignore_override else self._parameter_overrides.get(name)
        given = value if override is None else override.value
        typed = P.coerce(list(given) if isinstance(given, array.array) else given, kind)
        fqn = self.get_fully_qualified_name()
        if typed is None:
            raise ConfigError(f'parameter {name!r} of node {fqn} must be '
                              f'{P.describe_type(kind)}; got {given!r}')
        reason = validate_value(validator, typed)
        if reason is not None:
            raise ConfigError(f'parameter {name!r} of node {fqn} = {typed!r} is invalid: '
                              f'{reason}')
        if override is not None:  # the checked value, typed as declared (int -> float)
            self._parameter_overrides[name] = RosParameter(name, value=typed)
        if descriptor is None:
            descriptor = make_descriptor(
                descriptor_fields(kind, description or '', validator,
                                  True if read_only is None else read_only),
                ParameterDescriptor, IntegerRange, FloatingPointRange)
        try:
            return super().declare_parameter(name, value, descriptor, ignore_override)
        except ParameterException as exc:
            raise ConfigError(f'parameter {name!r} of node {fqn}: {exc}') from None

    def unused_parameter_overrides(self):
        """Our extra: ``-p`` names no declaration used (not tracked on rclpy: ``[]``)."""
        return []

    # --- entities -----------------------------------------------------------------------
    def create_publisher(self, msg_type, topic, qos_profile, **kwargs):
        """As rclpy's ``create_publisher``, returning our :class:`Publisher` (fills ``seq``).

        Our extras: ``msg_type`` may be a type name (``'pkg/msg/Name'``) and
        ``qos_profile`` one of :mod:`..qos`'s profiles.
        """
        msg_type = get_message_type(msg_type) if isinstance(msg_type, str) else msg_type
        kwargs.setdefault('publisher_class', Publisher)
        return super().create_publisher(msg_type, topic, to_profile(qos_profile), **kwargs)

    def create_subscription(self, msg_type, topic, callback, qos_profile, *, validate=None,
                            **kwargs):
        """As rclpy's ``create_subscription`` with the callback behind a guard.

        Our extras: ``validate(msg)`` may reject messages before the callback sees them,
        and a callback's exception is logged instead of ending the spin
        (:class:`..callback_guards.SubscriptionGuard`); ``msg_type`` and ``qos_profile``
        as in :meth:`create_publisher`. ``raw=True`` etc. are rclpy's.
        """
        msg_type = get_message_type(msg_type) if isinstance(msg_type, str) else msg_type
        guard = SubscriptionGuard(callback, self.get_logger(),
                                  self.resolve_topic_name(topic), validate)
        sub = super().create_subscription(msg_type, topic, guard, to_profile(qos_profile),
                                          **kwargs)
        sub.guard = guard
        return sub

    def set_subscription_waking(self, subscription, waking: bool) -> None:
        """Our extra; a no-op here: rclpy's executor delivers every sample as it comes."""

    def deliver_pending(self, subscription) -> int:
        """Our extra; 0 here: rclpy's executor has already delivered what arrived."""
        return 0

    def create_service(self, srv_type, srv_name, callback, qos_profile=None, **kwargs):
        """As rclpy's ``create_service``; default QoS the graph's, callback guarded.

        A callback that raises is logged and sends no reply (as on the Cyclone backend);
        the response's ``seq`` is numbered per server. Our extras: ``srv_type`` may be a
        name (``'pkg/srv/Name'``), ``qos_profile`` one of :mod:`..qos`'s profiles.
        """
        srv_type = get_service_type(srv_type) if isinstance(srv_type, str) else srv_type
        guarded = guard_service(callback, self.get_logger(), srv_name)
        service = super().create_service(srv_type, srv_name, guarded,
                                         qos_profile=to_profile(qos_profile or SERVICES),
                                         **kwargs)
        return _adopt(service, Service, _numbering=SeqCounter(srv_type.Response))

    def create_client(self, srv_type, srv_name, qos_profile=None, **kwargs):
        """As rclpy's ``create_client``; default QoS the graph's, requests numbered (``seq``)."""
        srv_type = get_service_type(srv_type) if isinstance(srv_type, str) else srv_type
        client = super().create_client(srv_type, srv_name,
                                       qos_profile=to_profile(qos_profile or SERVICES),
                                       **kwargs)
        return _adopt(client, Client, _numbering=SeqCounter(srv_type.Request))

    def create_timer(self, timer_period_sec, callback, *args, **kwargs):
        """As rclpy's ``create_timer``; a callback that raises is logged, not fatal."""
        timer = super().create_timer(timer_period_sec,
                                     guard_timer(callback, self.get_logger()), *args, **kwargs)
        return _adopt(timer, Timer, _hlwnet_node=self)

    def _spin_once(self, timeout_sec):
        _executor.spin_once(timeout_sec=timeout_sec)

    def destroy_node(self):
        """As rclpy's ``destroy_node``, after taking the node off the process's executor."""
        if self in _nodes:
            _nodes.remove(self)
        if _executor is not None:
            _executor.remove_node(self)
        return super().destroy_node()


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
