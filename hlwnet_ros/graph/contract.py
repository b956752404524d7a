"""The graph's contract: every node's publishers, subscriptions and services.

One table (:func:`node_endpoints`) drives the orchestrator's discovery wait
(:func:`expectations`), the conformance checker and the topic table of
``docs/node_graph.md``. It must match what the node classes create (a test checks it
against a running graph).
"""

from dataclasses import dataclass

from hlwnet_ros.nodes import topics as T


@dataclass(frozen=True)
class GraphShape:
    """What determines the graph's endpoints."""

    n_ues: int
    n_aps: int
    controlled: bool
    """A controller-run policy (``lb_controller`` decides; agents follow)."""
    agents_need_snapshot: bool
    agents_read_feedback: bool
    aps_need_snapshot: bool
    recorder: bool = True
    bag: bool = False
    """The recorder also records a bag (its raw readers; the APs' service events)."""
    visualizer: bool = False
    """The ``visualizer`` node publishes the markers (``hlwnet run``'s default)."""

    @classmethod
    def of(cls, params, recorder: bool = True, bag: bool = False,
           visualizer: bool = False) -> 'GraphShape':
        """The shape of a run (a :class:`~hlwnet_ros.nodes.run_params.RunParams`)."""
        from hlwnet_ros.nodes.deciders import AGENT_DECIDERS, uses_controller
        needs = getattr(AGENT_DECIDERS.get(params.policy), 'needs_network', False)
        return cls(n_ues=params.n_ues, n_aps=params.scenario.n_aps,
                   controlled=uses_controller(params.policy), agents_need_snapshot=needs,
                   agents_read_feedback=needs and params.condition_info == 'last-reported',
                   aps_need_snapshot=params.scenario.allocation == 'pf', recorder=recorder,
                   bag=recorder and bag, visualizer=visualizer)

    def node_names(self) -> list:
        """Every node of the graph, fully qualified."""
        names = [T.SIM_NODE] + [T.ap_node(a) for a in range(self.n_aps)]
        names += [T.ue_node(k) for k in range(self.n_ues)]
        names += [T.CONTROLLER_NODE] if self.controlled else []
        names += [T.RECORDER_NODE] if self.recorder else []
        names += [T.VISUALIZER_NODE] if self.visualizer else []
        return ['/' + n for n in names]


@dataclass(frozen=True)
class Endpoint:
    """One publisher (``pub``), subscription (``sub``) or service server (``srv``)."""

    kind: str
    name: str
    type: str
    qos: object = None
    """The :class:`~hlwnet_ros.middleware.qos.QoS` (None for services: ``SERVICES``)."""


def _pub(name, qos=None, type_=None):
    return Endpoint('pub', name, type_ or T.TYPES[name], qos or T.QOS[name])


def _sub(name, qos=None, type_=None):
    return Endpoint('sub', name, type_ or T.TYPES[name], qos or T.QOS[name])


def _services(a):
    return ((T.admit_service(a), T.ADMIT_TYPE), (T.release_service(a), T.RELEASE_TYPE),
            (T.interval_service(a), T.INTERVAL_TYPE))


def _service_events(kind, service, srv_type):
    """The ``<service>/_service_event`` endpoint of a service (UE clients add theirs lazily)."""
    from hlwnet_ros.middleware.service_introspection import event_qos, event_topic
    return Endpoint(kind, event_topic(service), srv_type + '_Event', event_qos())


def node_endpoints(node: str, shape: GraphShape) -> list:
    """The endpoints node ``node`` (``room_sim``, ``ap_3``, ``ue_7``, ...) must have."""
    clock = [_sub(T.CLOCK, T.CLOCK_READER_QOS)]  # every node runs with use_sim_time:=true
    topo = [_sub(T.TOPOLOGY)]
    if node == T.SIM_NODE:
        out = [_pub(T.CLOCK), _pub(T.TOPOLOGY), _pub(T.SNAPSHOT), _pub(T.THROUGHPUT),
               _pub(T.UES_DONE), _sub(T.STEP_DONE), _sub(T.FEEDBACK)]
        out += [_pub(T.channel_state(k), T.CHANNEL_STATE_QOS, T.CHANNEL_STATE_TYPE)
                for k in range(shape.n_ues)]
        out += [_sub(T.ap_state(a), T.AP_STATE_READER_QOS, T.AP_STATE_TYPE)
                for a in range(shape.n_aps)]
        return out + ([_sub(T.ASSIGNMENT)] if shape.controlled else [])
    if node.startswith('ap_'):
        a = int(node[3:])
        out = [_pub(T.ap_state(a), T.AP_STATE_QOS, T.AP_STATE_TYPE), _sub(T.UES_DONE),
               Endpoint('srv', T.admit_service(a), T.ADMIT_TYPE),
               Endpoint('srv', T.release_service(a), T.RELEASE_TYPE),
               Endpoint('srv', T.interval_service(a), T.INTERVAL_TYPE)]
        if shape.bag:  # service introspection (middleware.service_introspection)
            out += [_service_events('pub', name, srv) for name, srv in _services(a)]
        return out + ([_sub(T.SNAPSHOT)] if shape.aps_need_snapshot else []) + topo + clock
    if node.startswith('ue_'):
        k = int(node[3:])
        out = [_pub(T.FEEDBACK), _pub(T.HANDOVER_EVENTS), _pub(T.STEP_DONE),
               _sub(T.channel_state(k), T.CHANNEL_STATE_READER_QOS, T.CHANNEL_STATE_TYPE)]
        out += [_sub(T.SNAPSHOT)] if shape.agents_need_snapshot else []
        out += [_sub(T.ASSIGNMENT)] if shape.controlled else []
        out += [_sub(T.FEEDBACK)] if shape.agents_read_feedback else []
        return out + topo + clock
    if node == T.CONTROLLER_NODE:
        return [_pub(T.ASSIGNMENT), _pub(T.STEP_DONE), _sub(T.SNAPSHOT)] + topo + clock
    if node == T.RECORDER_NODE:
        rec = T.RECORDER_QOS
        out = [_pub(T.METRICS), _sub(T.TOPOLOGY), _sub(T.THROUGHPUT, rec),
               _sub(T.FEEDBACK, rec), _sub(T.STEP_DONE, rec), _sub(T.HANDOVER_EVENTS, rec),
               _sub(T.SNAPSHOT, rec)]
        out += [_sub(T.ap_state(a), rec, T.AP_STATE_TYPE) for a in range(shape.n_aps)]
        if shape.bag:  # the bag's raw readers (bags.graph_recording.record_graph)
            out += [_sub(T.channel_state(k), rec, T.CHANNEL_STATE_TYPE)
                    for k in range(shape.n_ues)]
            out += [_sub(T.UES_DONE, rec)]  # /hlwnet/metrics: the recorder writes its own
            out += [_service_events('sub', name, srv) for a in range(shape.n_aps)
                    for name, srv in _services(a)]
            out += [_sub(name, rec) for name in T.VISUALIZER_TOPICS] if shape.visualizer else []
        return out + ([_sub(T.ASSIGNMENT, rec)] if shape.controlled else []) + clock
    if node == T.VISUALIZER_NODE:
        rec = T.RECORDER_QOS
        return [_pub(name) for name in T.VISUALIZER_TOPICS] + [
            _sub(T.SNAPSHOT, rec), _sub(T.THROUGHPUT, rec), _sub(T.HANDOVER_EVENTS, rec),
            _sub(T.STEP_DONE, rec)] + clock
    raise ValueError(f'no such node in the graph: {node!r}')


def expectations(shape: GraphShape) -> dict:
    """``wait_for_graph`` keyword arguments: every node, endpoint count and service."""
    publishers, subscribers, services = {}, {}, []
    for node in shape.node_names():
        for ep in node_endpoints(node.lstrip('/'), shape):
            if ep.kind == 'srv':
                services.append(ep.name)
                continue
            if ep.name == T.CLOCK and ep.kind == 'sub':
                continue  # best effort, not part of the lockstep
            table = publishers if ep.kind == 'pub' else subscribers
            table[ep.name] = table.get(ep.name, 0) + 1
    return dict(nodes=shape.node_names(), publishers=publishers, subscribers=subscribers,
                services=services)
