"""Publish/subscribe through the middleware, on every backend available here.

Each test runs on its own DDS domain with loopback-only discovery. The backend-independent
tests run on Cyclone DDS always and on rclpy wherever it is installed.
"""

import subprocess
import sys
import time

import numpy as np
import pytest

from hlwnet_ros.middleware import qos
from hlwnet_ros.middleware.testing import isolate
from hlwnet_ros.middleware.validation import check_message, message_validator


@pytest.fixture
def cyclone(monkeypatch, request):
    """The Cyclone DDS backend only (tests of its wire-level behaviour)."""
    isolate(monkeypatch, request.node.name)
    from hlwnet_ros.middleware import cyclone_backend as module
    yield module
    module.shutdown()


def matched(node, pub, subs=1, timeout=5.0):
    """Wait until ``pub`` has ``subs`` matched readers."""
    return node.wait_for(lambda: pub.get_subscription_count() >= subs, timeout)


def test_messages_arrive_in_order_with_sequence_numbers(mw):
    """Two nodes in one process; seq is filled per publisher; numpy arrays arrive intact."""
    state_type = mw.get_message_type('hlwnet_msgs/msg/ChannelState')
    talker, listener = mw.Node('room_sim', argv=[]), mw.Node('ue_agent', argv=[])
    got = []
    listener.create_subscription(state_type, '/ue_7/channel_state', got.append,
                                 qos.RELIABLE(10))
    pub = talker.create_publisher(state_type, '/ue_7/channel_state', qos.RELIABLE(10))
    assert matched(talker, pub)
    sinr = np.linspace(-20.0, 70.0, 17)
    for step in range(5):
        pub.publish(state_type(step=step, ue_id=7, n_aps=17, sinr_db=sinr,
                               capacity_mbps=sinr * 2, host_ap=-1))
    assert listener.wait_for(lambda: len(got) == 5, 5.0)
    assert [m.seq for m in got] == [1, 2, 3, 4, 5]
    assert [m.step for m in got] == [0, 1, 2, 3, 4]
    assert np.array_equal(np.asarray(got[-1].capacity_mbps), sinr * 2)
    assert got[0].host_ap == -1 and check_message(got[0], n_aps=17) is None


def test_validate_hook_and_callback_errors_never_stop_the_loop(mw):
    """Rejected messages are dropped; a raising callback is logged; delivery goes on."""
    snap_type = mw.get_message_type('hlwnet_msgs/msg/NetworkSnapshot')
    node = mw.Node('metrics_recorder', argv=[])
    good = []

    def callback(msg):
        if msg.step == 2:
            raise RuntimeError('boom')
        good.append(msg.step)
    node.create_subscription(snap_type, '/hlwnet/network_snapshot', callback,
                             qos.RELIABLE_KEEP_ALL, validate=message_validator(n_ues=2, n_aps=3))
    pub = node.create_publisher(snap_type, '/hlwnet/network_snapshot', qos.RELIABLE_KEEP_ALL)
    assert matched(node, pub)
    ok = dict(n_ues=2, n_aps=3, sinr_db=np.zeros(6), capacity_mbps=np.ones(6),
              rates_mbps=[10.0, 20.0], association=[0, 2], positions_m=np.zeros(4),
              velocities_mps=np.zeros(4))
    pub.publish(snap_type(step=0, **ok))
    pub.publish(snap_type(step=1, **{**ok, 'sinr_db': np.full(6, np.nan)}))  # NaN
    pub.publish(snap_type(step=2, **ok))  # callback raises
    pub.publish(snap_type(step=3, **{**ok, 'rates_mbps': [1.0]}))  # wrong size
    pub.publish(snap_type(step=4, **{**ok, 'association': [0, 9]}))  # unknown AP id
    pub.publish(snap_type(step=5, **ok))
    assert node.wait_for(lambda: good == [0, 5], 5.0), good


def test_check_message_reasons(mw):
    """The validator names what is wrong."""
    state_type = mw.get_message_type('hlwnet_msgs/msg/ChannelState')
    msg = state_type(ue_id=3, n_aps=2, sinr_db=[1.0, 2.0], capacity_mbps=[1.0])
    assert 'len(capacity_mbps) = 1, expected n_aps = 2' in check_message(msg)
    msg = state_type(ue_id=3, n_aps=2, sinr_db=[1.0, float('inf')], capacity_mbps=[1.0, 1.0])
    assert 'sinr_db holds a non-finite value at index 1' in check_message(msg)
    msg = state_type(ue_id=30, n_aps=2, sinr_db=[1.0, 2.0], capacity_mbps=[1.0, 1.0])
    assert 'ue_id = 30 is not a UE id in [0, 20)' in check_message(msg, n_ues=20)
    assert 'n_aps = 2, expected 17' in check_message(msg, n_aps=17)


def test_late_joiner_gets_transient_local_topology(mw):
    """The topology published before a subscriber existed still reaches it."""
    topo_type = mw.get_message_type('hlwnet_msgs/msg/Topology')
    sim = mw.Node('room_sim', argv=[])
    pub = sim.create_publisher(topo_type, '/hlwnet/topology', qos.TRANSIENT_LOCAL_TOPOLOGY)
    pub.publish(topo_type(n_aps=2, n_ues=1, wifi_index=1, ap_positions_m=np.arange(6.0),
                          ap_types=[1, 4], scenario_name='ji2024'))
    late = mw.Node('access_point', argv=[])
    got = []
    late.create_subscription(topo_type, '/hlwnet/topology', got.append,
                             qos.TRANSIENT_LOCAL_TOPOLOGY)
    assert late.wait_for(lambda: len(got) == 1, 5.0)
    assert got[0].scenario_name == 'ji2024' and list(got[0].ap_types) == [1, 4]


def test_sim_time_follows_clock_and_drives_timers(mw):
    """With use_sim_time the clock is /clock (0 before the first), timers tick on it."""
    clock_type = mw.get_message_type('rosgraph_msgs/msg/Clock')
    time_type = mw.get_message_type('builtin_interfaces/msg/Time')
    sim = mw.Node('room_sim', argv=[])
    agent = mw.Node('ue_agent', argv=['--ros-args', '-p', 'use_sim_time:=true'])
    assert agent.get_clock().now().nanoseconds == 0
    ticks = []
    agent.create_timer(0.1, lambda: ticks.append(agent.get_clock().now().nanoseconds))
    pub = sim.create_publisher(clock_type, '/clock', qos.BEST_EFFORT_CLOCK)
    assert agent.wait_for(lambda: pub.get_subscription_count() >= 1, 5.0)
    for step in range(1, 101):  # 1 s of sim time in 10 ms steps
        ns = step * 10_000_000
        pub.publish(clock_type(clock=time_type(sec=ns // 10**9, nanosec=ns % 10**9)))
        agent.wait_for(lambda n=ns: agent.get_clock().now().nanoseconds >= n, 1.0, poll_sec=0.005)
    assert agent.get_clock().now().nanoseconds == 1_000_000_000
    agent.wait_for(lambda: len(ticks) >= 10, 1.0)
    assert 9 <= len(ticks) <= 10  # best effort may lose a /clock sample, never add one
    assert ticks == sorted(ticks) and ticks[0] >= 100_000_000
    stalled = len(ticks)
    agent.wait_for(lambda: False, 0.3)  # wall time passes, sim time does not
    assert len(ticks) == stalled


def test_wall_timer_fires_periodically(mw):
    """Without use_sim_time a timer runs on wall time."""
    node = mw.Node('ticker', argv=[])
    ticks = []
    node.create_timer(0.02, lambda: ticks.append(time.monotonic()))
    assert node.wait_for(lambda: len(ticks) >= 5, 3.0)
    assert min(np.diff(ticks)) > 0.01


def test_shared_topic_with_many_writers_loses_nothing_when_read_keep_all(mw):
    """30 nodes report step completion on one topic; a keep-all reader gets all 30."""
    done_type = mw.get_message_type('hlwnet_msgs/msg/StepDone')
    sim = mw.Node('room_sim', argv=[])
    got = []
    sim.create_subscription(done_type, '/hlwnet/step_done', got.append, qos.RELIABLE_KEEP_ALL)
    agents = [mw.Node(f'ue_{k}', argv=[]) for k in range(30)]
    pubs = [a.create_publisher(done_type, '/hlwnet/step_done', qos.RELIABLE_KEEP_ALL)
            for a in agents]
    assert sim.wait_for(lambda: all(p.get_subscription_count() for p in pubs), 10.0)
    for k, pub in enumerate(pubs):
        pub.publish(done_type(step=0, role=done_type.ROLE_UE, entity_id=k))
    assert sim.wait_for(lambda: len(got) == 30, 5.0)
    assert sorted(m.entity_id for m in got) == list(range(30))


def test_graph_queries_and_wait_for_graph(mw):
    """Node names, endpoint counts and the orchestrator's "everything matched" wait."""
    ping = mw.get_message_type('hlwnet_msgs/msg/Ping')
    a = mw.Node('ap_3', argv=['--ros-args', '-r', '__ns:=/aps'])
    b = mw.Node('orchestrator', argv=[])
    a.create_publisher(ping, '/probe', qos.RELIABLE(10))
    b.create_subscription(ping, '/probe', lambda m: None, qos.RELIABLE(10))
    missing = b.wait_for_graph(nodes=['/aps/ap_3', '/orchestrator'], publishers={'/probe': 1},
                               subscribers={'/probe': 1}, timeout_sec=10.0)
    assert missing == []
    assert ('ap_3', '/aps') in b.get_node_names_and_namespaces()
    assert b.count_publishers('/probe') == 1 and b.count_subscribers('/probe') == 1
    assert b.wait_for_graph(nodes=['/nobody'], publishers={'/probe': 2},
                            timeout_sec=0.3) == ['node /nobody',
                                                 '2 publisher(s) on /probe (have 1)']


def test_echo_from_a_second_process(mw, repo_root, request):
    """Round trip through another process; its node is visible in the graph."""
    ping = mw.get_message_type('hlwnet_msgs/msg/Ping')
    child = subprocess.Popen(
        [sys.executable, '-m', 'hlwnet_ros.middleware.echo_node', '--ros-args', '-p',
         'ping_topic:=/t/ping', '-p', 'pong_topic:=/t/pong', '-p', 'lifetime_s:=30'],
        cwd=str(repo_root), stderr=subprocess.PIPE, text=True)
    try:
        node = mw.Node('prober', argv=[])
        echoes = []
        node.create_subscription(ping, '/t/pong', echoes.append, qos.RELIABLE_KEEP_ALL)
        pub = node.create_publisher(ping, '/t/ping', qos.RELIABLE_KEEP_ALL)
        assert node.wait_for_graph(nodes=['/hlwnet_echo'], publishers={'/t/pong': 1},
                                   subscribers={'/t/ping': 1}, timeout_sec=20.0) == []
        assert matched(node, pub, timeout=10.0)
        for _ in range(3):
            pub.publish(ping(origin='prober', payload=bytes(range(50))))
        assert node.wait_for(lambda: len(echoes) == 3, 10.0)
        assert [e.echo_of for e in echoes] == [1, 2, 3]
        assert bytes(echoes[0].payload) == bytes(range(50))
        assert echoes[0].origin == 'hlwnet_echo'
    finally:
        child.terminate()
        assert child.wait(10) == 0, child.stderr.read()


def test_nodes_of_one_process_share_one_participant(cyclone):
    """``--compose``: many nodes, one participant, all listed in ros_discovery_info."""
    nodes = [cyclone.Node(f'ue_{k}', argv=[]) for k in range(3)]
    assert len({id(n.context.participant) for n in nodes}) == 1
    ping = nodes[0].context.registry.message_class('hlwnet_msgs/msg/Ping')
    pub = nodes[1].create_publisher(ping, '/x', qos.RELIABLE(1))
    sub = nodes[2].create_subscription(ping, '/x', lambda m: None, qos.RELIABLE(1))
    reader = cyclone.Node('reader', argv=[])
    assert reader.wait_for(lambda: {'ue_0', 'ue_1', 'ue_2', 'reader'} <=
                           set(reader.get_node_names()), 5.0)
    cache = reader.context.graph_cache()
    assert cache.writers[pub.gid][0] == 'rt/x' and cache.readers[sub.gid][0] == 'rt/x'
    readers, writers = nodes[1].endpoint_gids()
    assert writers == [pub.gid] and readers == []


def test_malformed_bytes_are_dropped_not_fatal(cyclone):
    """Undecodable bytes reaching a subscription are counted and dropped; delivery goes on.

    Cyclone refuses to send bytes that do not fit the type, so they are injected directly.
    """
    from hlwnet_ros.middleware.exceptions import MiddlewareError
    node = cyclone.Node('ue_agent', argv=[])
    state_type = node.context.registry.message_class('hlwnet_msgs/msg/ChannelState')
    got = []
    sub = node.create_subscription(state_type, '/ue_0/channel_state', got.append,
                                   qos.RELIABLE_KEEP_ALL)
    pub = node.create_publisher(state_type, '/ue_0/channel_state', qos.RELIABLE_KEEP_ALL)
    assert matched(node, pub)
    good = state_type(n_aps=1, sinr_db=[3.0], capacity_mbps=[4.0]).serialize()
    with pytest.raises(MiddlewareError, match='/ue_0/channel_state'):
        pub.publish_raw(good[:17])
    sub.dispatch(good[:17])
    sub.dispatch(b'\x00\x00\x00\x00' + good[4:])  # big-endian header
    pub.publish_raw(good)
    assert node.wait_for(lambda: len(got) == 1, 5.0)
    assert sub.dropped == 2 and sub.received == 1


def test_qos_compatibility_rules():
    """Request/offer: reliable readers need reliable writers, transient-local likewise."""
    assert qos.compatible(qos.RELIABLE(1), qos.BEST_EFFORT(1))
    assert not qos.compatible(qos.BEST_EFFORT(1), qos.RELIABLE(1))
    assert not qos.compatible(qos.RELIABLE(1), qos.TRANSIENT_LOCAL_TOPOLOGY)
    assert qos.compatible(qos.TRANSIENT_LOCAL_TOPOLOGY, qos.RELIABLE_KEEP_ALL)
    assert qos.as_qos(5) == qos.RELIABLE(5)
    assert qos.SERVICES.describe() == 'reliable, volatile, keep_all'


def test_a_paused_subscription_keeps_samples_until_asked(cyclone):
    """Not waking: samples wait in the reader; deliver_pending or resuming delivers them all."""
    state_type = cyclone.get_message_type('hlwnet_msgs/msg/ChannelState')
    node = cyclone.Node('ue_agent', argv=[])
    got = []
    sub = node.create_subscription(state_type, '/ue_1/channel_state',
                                   lambda m: got.append(m.step), qos.RELIABLE_KEEP_ALL)
    pub = node.create_publisher(state_type, '/ue_1/channel_state', qos.RELIABLE_KEEP_ALL)
    assert matched(node, pub)
    node.set_subscription_waking(sub, False)
    node.set_subscription_waking(sub, False)  # idempotent
    for step in range(3):
        pub.publish(state_type(step=step, ue_id=1, n_aps=2, sinr_db=[0.0, 1.0],
                               capacity_mbps=[1.0, 2.0]))
    node.wait_for(lambda: False, 0.3)  # spinning does not deliver them
    assert got == []
    assert node.deliver_pending(sub) == 3 and got == [0, 1, 2]
    assert node.deliver_pending(sub) == 0
    pub.publish(state_type(step=3, ue_id=1, n_aps=2, sinr_db=[0.0, 1.0],
                           capacity_mbps=[1.0, 2.0]))
    node.wait_for(lambda: False, 0.2)
    assert got == [0, 1, 2]
    node.set_subscription_waking(sub, True)
    assert node.wait_for(lambda: got == [0, 1, 2, 3], 5.0), got


def test_sim_time_without_timers_is_current_in_callbacks(mw):
    """/clock need not wake a node without sim-time timers, yet callbacks see its latest value."""
    clock_type = mw.get_message_type('rosgraph_msgs/msg/Clock')
    time_type = mw.get_message_type('builtin_interfaces/msg/Time')
    step_type = mw.get_message_type('hlwnet_msgs/msg/StepDone')
    sim = mw.Node('room_sim', argv=[])
    agent = mw.Node('ap_1', argv=['--ros-args', '-p', 'use_sim_time:=true'])
    seen = []
    agent.create_subscription(step_type, '/hlwnet/ues_done',
                              lambda m: seen.append((m.step, agent.get_clock().now().nanoseconds)),
                              qos.RELIABLE_KEEP_ALL)
    clock = sim.create_publisher(clock_type, '/clock', qos.BEST_EFFORT_CLOCK)
    done = sim.create_publisher(step_type, '/hlwnet/ues_done', qos.RELIABLE_KEEP_ALL)
    assert agent.wait_for(lambda: clock.get_subscription_count() >= 1
                          and done.get_subscription_count() >= 1, 5.0)
    for step in range(1, 6):
        ns = step * 10_000_000
        clock.publish(clock_type(clock=time_type(sec=0, nanosec=ns)))
        sim.wait_for(lambda: False, 0.05)  # the /clock sample reaches the agent's reader
        done.publish(step_type(step=step))
        assert agent.wait_for(lambda s=step: len(seen) == s, 5.0)
    assert seen == [(s, s * 10_000_000) for s in range(1, 6)]
    clock.publish(clock_type(clock=time_type(sec=1, nanosec=0)))
    assert agent.wait_for(lambda: agent.get_clock().now().nanoseconds == 1_000_000_000, 2.0)
