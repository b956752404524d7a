"""``Node`` on Cyclone DDS: the subset of ``rclpy.node.Node`` the graph's nodes use.

Under rclpy's names and meaning (``declare_parameter(name, value, descriptor,
ignore_override)``, ``get_logger()`` with ``throttle_duration_sec``, ``create_timer``,
``get_clock()`` whose ``now()`` is a ``Time``, ``get_name``/``get_namespace``/
``get_fully_qualified_name``, ``count_publishers``/``count_subscribers``/
``count_services``, ``get_publishers_info_by_topic``), with the same rclpy-compatible
extras as the rclpy backend's ``Node`` (the project's ``declare_parameter(name, default,
description, validator)`` form, type names for classes, ``validate=`` on subscriptions).
What rclpy does not have here: parameter services, ``/rosout``, callback groups
(accepted, ignored: one thread spins every node of the process).
"""

import sys

from hlwnet_ros.middleware import names
from hlwnet_ros.middleware.callback_guards import guard_timer
from hlwnet_ros.middleware.clock import Clock
from hlwnet_ros.middleware.cyclone_backend import runtime
from hlwnet_ros.middleware.cyclone_backend.entities import Publisher, Subscription
from hlwnet_ros.middleware.cyclone_backend.services import Client, Service
from hlwnet_ros.middleware.cyclone_backend.timers import Timer
from hlwnet_ros.middleware.graph_wait import GraphWaitMixin
from hlwnet_ros.middleware.log import Logger, level_for
from hlwnet_ros.middleware.param_store import ParameterStore
from hlwnet_ros.middleware.qos import as_qos
from hlwnet_ros.middleware.ros_args import parse_ros_args


class Node(GraphWaitMixin):
    """A ROS 2 node on the process-wide Cyclone DDS participant.

    Args:
        node_name: default name (``-r __node:=NAME`` overrides it).
        argv: command line to take ``--ros-args`` from (default ``sys.argv[1:]``).
        namespace: default namespace (``-r __ns:=/NS`` overrides it).
        domain_id: DDS domain for the process participant (default ``ROS_DOMAIN_ID``).
        parameter_overrides: ``{name: value}`` applied after the command line, or rclpy's
            list of ``Parameter`` (anything with ``.name`` and ``.value``).
        cli_args: rclpy's name for the node's own arguments; wins over ``argv``.

    Raises:
        ConfigError: a malformed ``--ros-args`` section or name.
    """

    def __init__(self, node_name, *, argv=None, namespace='', domain_id=None,
                 parameter_overrides=None, cli_args=None):
        if cli_args is not None:
            argv = cli_args
        if parameter_overrides is not None and not isinstance(parameter_overrides, dict):
            parameter_overrides = {p.name: p.value for p in parameter_overrides}
        ros_args = parse_ros_args(sys.argv[1:] if argv is None else argv)
        self._name = names.check_node_name(ros_args.node_name(node_name))
        self._namespace = names.check_namespace(ros_args.namespace(node_name, namespace))
        self._fqn = names.fully_qualified_node_name(self._namespace, self._name)
        self._ros_args = ros_args
        self._logger = Logger(self._name, level_for(self._name, ros_args.log_levels))
        self._params = ParameterStore(self._fqn, ros_args, parameter_overrides)
        use_sim_time = self.declare_parameter(
            'use_sim_time', False, 'follow /clock instead of the wall clock',
            read_only=False).value
        self.context = runtime.get_context(domain_id)
        self._readers, self._writers = [], []
        # Entities live as long as the node (cyclonedds deletes unreferenced readers/writers).
        self._subscriptions, self._timers, self._entities = [], [], []
        self._closed = False
        time_type = self.context.registry.message_class('builtin_interfaces/msg/Time')
        source = self.context.sim_time_source(self._logger) if use_sim_time else None
        self._clock = Clock(time_type, source)
        if source is not None:  # the process's /clock reader serves this node too (as rclpy's)
            self._readers.append(self.context.clock_reader_gid())
        self.context.nodes.append(self)
        self.context.participant_info.mark_dirty()

    # --- identity, logging, clock, parameters ---------------------------------------------
    def get_name(self) -> str:
        """Node name."""
        return self._name

    def get_namespace(self) -> str:
        """Node namespace (``'/'`` at the root)."""
        return self._namespace

    def get_fully_qualified_name(self) -> str:
        """``/namespace/name``."""
        return self._fqn

    def get_logger(self) -> Logger:
        """The node's logger."""
        return self._logger

    def get_clock(self) -> Clock:
        """The node's clock (sim time when ``use_sim_time`` is true)."""
        return self._clock

    def declare_parameter(self, name, value=None, descriptor=None, ignore_override=False, *,
                          description=None, validator=None, read_only=None):
        """Declare a parameter: rclpy's signature, and the project's form as well.

        rclpy's meaning: ``declare_parameter(name, value, descriptor, ignore_override)``
        (typed by ``value``; ``descriptor`` a ``ParameterDescriptor`` of rcl_interfaces or
        of :mod:`..param_checks`). Our extra form: ``declare_parameter(name, default,
        description, validator)`` (a description string in ``descriptor``'s place, a
        validator in ``ignore_override``'s); the descriptor is then built as on the rclpy
        backend, ``read_only`` unless ``read_only=False``. See
        :meth:`..param_store.ParameterStore.declare`.
        """
        if isinstance(descriptor, str):
            description, descriptor = descriptor, None
        if ignore_override is None or callable(ignore_override):
            validator, ignore_override = validator or ignore_override, False
        return self._params.declare(name, value, description or '', validator, descriptor,
                                    ignore_override, True if read_only is None else read_only)

    def get_parameter(self, name):
        """A declared parameter (``.value``)."""
        return self._params.get(name)

    def get_parameters(self, names):
        """The declared parameters ``names`` (rclpy's)."""
        return [self._params.get(name) for name in names]

    def describe_parameter(self, name):
        """The ``ParameterDescriptor`` of a declared parameter (rclpy's)."""
        return self._params.get(name).descriptor

    def describe_parameters(self, names):
        """The descriptors of ``names`` (rclpy's)."""
        return [self.describe_parameter(name) for name in names]

    def has_parameter(self, name) -> bool:
        """Whether ``name`` is declared."""
        return self._params.has(name)

    def set_parameter(self, name, value):
        """Our extra: change a declared, not read-only parameter (type, validator checked)."""
        return self._params.set(name, value)

    def unused_parameter_overrides(self):
        """``-p`` names no declaration used (likely typos)."""
        return self._params.unused_overrides()

    # --- names ------------------------------------------------------------------------------
    def resolve_topic_name(self, topic: str) -> str:
        """Fully qualified name of ``topic`` for this node (remaps applied)."""
        return names.resolve(topic, self._namespace, self._name, self._ros_args.remaps)

    resolve_service_name = resolve_topic_name

    def _type(self, msg_type):
        if isinstance(msg_type, str):
            return self.context.registry.message_class(msg_type)
        return msg_type

    def _srv_type(self, srv_type):
        if isinstance(srv_type, str):
            return self.context.registry.service_type(srv_type)
        return srv_type

    # --- entities ---------------------------------------------------------------------------
    def create_publisher(self, msg_type, topic, qos):
        """Publisher of ``msg_type`` (class or ``'pkg/msg/Name'``) on ``topic``."""
        pub = Publisher(self.context, self._type(msg_type), self.resolve_topic_name(topic),
                        as_qos(qos))
        self._entities.append(pub)
        self._register(writers=[pub.gid])
        return pub

    def create_subscription(self, msg_type, topic, callback, qos, *, validate=None,
                            raw=False, callback_group=None):
        """Subscription calling ``callback(msg)``; ``validate(msg)`` may reject messages.

        ``raw`` and ``callback_group`` (ignored) are rclpy's; ``validate`` is our extra
        (:class:`..callback_guards.SubscriptionGuard`).
        """
        sub = Subscription(self.context, self._logger, self._type(msg_type),
                           self.resolve_topic_name(topic), callback, as_qos(qos), validate,
                           raw)
        self._subscriptions.append(sub)
        self._register(readers=[sub.gid])
        return sub

    def track_writers(self) -> None:
        """Start reading ``ros_discovery_info`` now, for :meth:`sample_writer_node`.

        Early (before the node's subscriptions get data), so the announcements of every
        peer are in before the first sample is checked.
        """
        self.context.node_writers()

    def sample_writer_node(self, subscription):
        """``(name, namespace)`` of the node whose writer sent the sample being delivered.

        Our extra (rclpy 7.1.5 gives a callback no publisher GID): ``None`` for a writer
        no node announced in ``ros_discovery_info``, or announced by a participant that
        was not the first to name that node (:class:`..graph_info.NodeWriters`).
        """
        return self.context.node_writers().node_of(subscription.sample_writer)

    def set_subscription_waking(self, subscription, waking: bool) -> None:
        """Whether ``subscription``'s samples wake the spin loop (see ``Subscription``)."""
        subscription.set_waking(waking)

    def deliver_pending(self, subscription) -> int:
        """Run ``subscription``'s callback for every sample waiting now; returns the count."""
        return subscription.deliver_pending()

    def create_service(self, srv_type, srv_name, callback):
        """Service calling ``callback(request, response) -> response``."""
        srv = Service(self.context, self._logger, self._srv_type(srv_type),
                      self.resolve_service_name(srv_name), callback)
        self._entities.append(srv)
        self._register(readers=[srv.gids[0]], writers=[srv.gids[1]])
        srv.introspection.on_writer = lambda gid: self._register(writers=[gid])
        return srv

    def create_client(self, srv_type, srv_name):
        """Client with ``call_async(request) -> Future`` and ``wait_for_service()``."""
        cli = Client(self.context, self._logger, self._srv_type(srv_type),
                     self.resolve_service_name(srv_name))
        self._entities.append(cli)
        self._register(readers=[cli.gids[0]], writers=[cli.gids[1]])
        cli.introspection.on_writer = lambda gid: self._register(writers=[gid])
        return cli

    def create_timer(self, timer_period_sec, callback, callback_group=None, clock=None,
                     autostart=True):
        """As rclpy's ``create_timer``; a callback that raises is logged, not fatal.

        On ``clock`` (default the node's: sim time when ``use_sim_time``), started unless
        ``autostart`` is false; ``callback_group`` is ignored. The guard is
        :func:`..callback_guards.guard_timer`.
        """
        timer = Timer(self.context, clock or self._clock, timer_period_sec,
                      guard_timer(callback, self._logger))
        if not autostart:
            timer.cancel()
        self._timers.append(timer)
        return timer

    def _register(self, readers=(), writers=()):
        self._readers.extend(readers)
        self._writers.extend(writers)
        self.context.participant_info.mark_dirty()

    def endpoint_gids(self):
        """``(reader gids, writer gids)`` of this node (for ``ros_discovery_info``)."""
        return list(self._readers), list(self._writers)

    # --- graph --------------------------------------------------------------------------------
    def count_publishers(self, topic: str) -> int:
        """Writers on ``topic`` anywhere in the domain (this process included)."""
        return self.context.graph_cache().count(names.dds_topic(self.resolve_topic_name(topic)),
                                                writers=True)

    def count_subscribers(self, topic: str) -> int:
        """Readers on ``topic`` anywhere in the domain."""
        return self.context.graph_cache().count(names.dds_topic(self.resolve_topic_name(topic)),
                                                writers=False)

    def count_services(self, srv_name: str) -> int:
        """Servers of ``srv_name`` (request readers)."""
        request, _ = names.dds_service_topics(self.resolve_service_name(srv_name))
        return self.context.graph_cache().count(request, writers=False)

    def get_node_names_and_namespaces(self):
        """``[(name, namespace), ...]`` of every ROS node in the domain."""
        self.context.participant_info.flush()
        return self.context.graph_cache().node_names_and_namespaces()

    def get_node_names(self):
        """Names of every ROS node in the domain."""
        return [name for name, _ in self.get_node_names_and_namespaces()]

    def get_publishers_info_by_topic(self, topic: str) -> list:
        """Writers on ``topic``: ``{'node_name', 'node_namespace', 'topic_type', 'qos'}``."""
        return self.context.graph_cache().endpoints_info(
            names.dds_topic(self.resolve_topic_name(topic)), writers=True)

    def get_subscriptions_info_by_topic(self, topic: str) -> list:
        """Readers on ``topic`` (as :meth:`get_publishers_info_by_topic`)."""
        return self.context.graph_cache().endpoints_info(
            names.dds_topic(self.resolve_topic_name(topic)), writers=False)

    def get_topic_names_and_types(self):
        """``[(ROS topic name, [ROS type names])]`` known to discovery."""
        return self.context.graph_cache().topic_names_and_types()

    def _spin_once(self, timeout_sec):
        self.context.spin_once(timeout_sec)

    def destroy_node(self) -> None:
        """Stop this node's callbacks and drop it from ``ros_discovery_info``."""
        if self._closed:
            return
        self._closed = True
        for sub in self._subscriptions:
            sub.destroy()
        for timer in self._timers:
            timer.destroy()
        if self in self.context.nodes:
            self.context.nodes.remove(self)
            self.context.participant_info.mark_dirty()
