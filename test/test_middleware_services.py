"""Services and clients with asynchronous calls, on every backend available here."""

import subprocess
import sys
import textwrap

import pytest

from hlwnet_ros.middleware.clock import wall_msg

ADMIT = 'hlwnet_msgs/srv/AdmitHandover'
INTERVAL = 'hlwnet_msgs/srv/GetUpdateInterval'


def admit_server(node, srv, full_after=None):
    """An AP-like admit service: accepts until ``full_after`` UEs are attached."""
    attached = []

    def admit(request, response):
        response.handover_id = request.handover_id
        response.ue_id = request.ue_id
        response.ap_id = 3
        response.ap_received = wall_msg(node)
        if full_after is not None and len(attached) >= full_after:
            response.accepted, response.reason = False, srv.Response.REASON_FULL
        else:
            attached.append(request.ue_id)
            response.accepted = True
            response.ap_committed = wall_msg(node)
        response.n_attached = len(attached)
        return response
    return node.create_service(srv, '/ap_3/admit_handover', admit)


def test_async_calls_are_correlated_across_clients(mw):
    """Two clients, 40 calls in flight: every future gets its own reply; seq per side."""
    srv = mw.get_service_type(ADMIT)
    ap = mw.Node('ap_3', argv=[])
    admit_server(ap, srv, full_after=30)
    ues = [mw.Node(f'ue_{k}', argv=[]) for k in range(2)]
    clients = [u.create_client(srv, '/ap_3/admit_handover') for u in ues]
    assert all(c.wait_for_service(5.0) for c in clients)
    futures = []
    for i in range(20):
        for k, client in enumerate(clients):
            ue_id = 2 * i + k
            request = srv.Request(handover_id=(ue_id << 32) | 1, ue_id=ue_id, from_ap=-1,
                                  to_ap=3, rate_mbps=50.0)
            futures.append((ue_id, request, client.call_async(request)))
    assert ap.wait_for(lambda: all(f.done() for _, _, f in futures), 10.0)
    for ue_id, request, future in futures:
        reply = future.result()
        assert reply.ue_id == ue_id and reply.handover_id == request.handover_id
    assert [r.seq for _, r, _ in futures[::2]] == list(range(1, 21))  # per-client request seq
    replies = sorted(f.result().seq for _, _, f in futures)
    assert replies == list(range(1, 41))  # per-server response seq
    accepted = [f.result().accepted for _, _, f in futures]
    assert accepted.count(True) == 30 and accepted.count(False) == 10
    assert all(f.result().reason == srv.Response.REASON_FULL
               for _, _, f in futures if not f.result().accepted)


def test_an_idle_client_does_not_wake_the_loop_for_the_others_replies(mw, monkeypatch):
    """Every reply reaches every client of a service; only a caller's reader is listened to.

    Client A calls ten times; client B (idle) is never woken for A's replies, yet B's
    first call afterwards gets its own reply (the stale ones are skipped, not delivered).
    """
    if mw.__name__.endswith('rclpy_backend'):
        pytest.skip("rclpy's executor owns its wait set")
    srv = mw.get_service_type(ADMIT)
    ap = mw.Node('ap_3', argv=[])
    admit_server(ap, srv)
    ue_a, ue_b = mw.Node('ue_a', argv=[]), mw.Node('ue_b', argv=[])
    a = ue_a.create_client(srv, '/ap_3/admit_handover')
    b = ue_b.create_client(srv, '/ap_3/admit_handover')
    assert a.wait_for_service(5.0) and b.wait_for_service(5.0)
    woken = []
    original = b._on_replies
    monkeypatch.setattr(b, '_on_replies', lambda: (woken.append(1), original()))
    ap.context._handlers[b._key] = b._on_replies
    for i in range(10):
        future = a.call_async(srv.Request(handover_id=i, ue_id=1, from_ap=-1, to_ap=3))
        assert ap.wait_for(future.done, 5.0) and future.result().handover_id == i
    assert woken == []  # B's reader held A's replies without waking anyone
    future = b.call_async(srv.Request(handover_id=99, ue_id=2, from_ap=-1, to_ap=3))
    assert ap.wait_for(future.done, 5.0)
    assert future.result().handover_id == 99 and future.result().ue_id == 2
    assert woken  # listening while its own call was out
    assert b.pending_count == 0 and a.pending_count == 0


def test_a_server_learns_its_clients_off_the_reply_path(mw, monkeypatch):
    """Once the loop has refreshed the server's clients, replying looks nothing up.

    A discovery-data lookup costs 0.2-0.6 ms a peer; at a reply it would sit inside the
    handover legs being timed, so it is done by the loop beforehand.
    """
    if mw.__name__.endswith('rclpy_backend'):
        pytest.skip('the Cyclone backend\'s own service')
    srv = mw.get_service_type(ADMIT)
    ap = mw.Node('ap_3', argv=[])
    service = admit_server(ap, srv)
    ues = [mw.Node(f'ue_{k}', argv=[]) for k in range(3)]
    clients = [u.create_client(srv, '/ap_3/admit_handover') for u in ues]
    assert all(c.wait_for_service(5.0) for c in clients)
    assert ap.wait_for(lambda: (service.refresh_clients() or True) and
                       len(service._ready_clients) == 3 and len(service._client_of) == 3, 5.0)

    def no_lookups(*args):
        raise AssertionError(f'a discovery lookup on the reply path: {args}')
    monkeypatch.setattr(service._io.reader, 'get_matched_publication_data', no_lookups)
    monkeypatch.setattr(service._io.writer, 'get_matched_subscription_data', no_lookups)
    futures = [c.call_async(srv.Request(handover_id=k, ue_id=k, from_ap=-1, to_ap=3))
               for k, c in enumerate(clients)]
    assert ap.wait_for(lambda: all(f.done() for f in futures), 5.0)
    assert [f.result().handover_id for f in futures] == [0, 1, 2]
    assert service.errors == 0


def test_failing_server_callback_sends_no_reply_and_keeps_serving(mw):
    """An exception in the server callback is logged; the next call is answered."""
    srv = mw.get_service_type(INTERVAL)
    node = mw.Node('ap_0', argv=[])

    def interval(request, response):
        if request.speed_mps < 0:
            raise ValueError('negative speed')
        response.ue_id, response.valid = request.ue_id, True
        response.interval_s = min(2.0, 1.0 / max(request.speed_mps, 0.5))
        return response
    node.create_service(srv, '/ap_0/get_update_interval', interval)
    client = node.create_client(srv, '/ap_0/get_update_interval')
    assert client.wait_for_service(5.0)
    bad = client.call_async(srv.Request(ue_id=1, speed_mps=-1.0))
    good = client.call_async(srv.Request(ue_id=2, speed_mps=2.0))
    assert mw.spin_until_future_complete(node, good, 5.0)
    assert good.result().interval_s == 0.5 and good.result().ue_id == 2
    node.wait_for(lambda: bad.done(), 0.3)
    assert not bad.done()
    client.remove_pending_request(bad)


def test_wait_for_service_times_out_without_a_server(mw):
    """No server: wait_for_service returns False after the timeout."""
    srv = mw.get_service_type(INTERVAL)
    client = mw.Node('ue_9', argv=[]).create_client(srv, '/ap_16/get_update_interval')
    assert client.wait_for_service(0.3) is False
    assert not client.service_is_ready()


SERVER = textwrap.dedent('''\
    import sys
    from hlwnet_ros.middleware import Node, get_service_type, run_node
    from hlwnet_ros.middleware.clock import wall_msg
    srv = get_service_type('hlwnet_msgs/srv/ReleaseHandover')

    class Ap(Node):
        def __init__(self):
            super().__init__('ap_5', argv=[])
            self.create_service(srv, '/ap_5/release', self.release)

        def release(self, request, response):
            response.handover_id = request.handover_id
            response.ue_id = request.ue_id
            response.released = request.ap_id == 5
            response.old_ap_released = wall_msg(self)
            return response

    sys.exit(run_node(Ap, name='ap_5'))
''')


def test_service_in_a_second_process(mw, repo_root):
    """A server in another process answers; handover id and stamps come back."""
    srv = mw.get_service_type('hlwnet_msgs/srv/ReleaseHandover')
    child = subprocess.Popen([sys.executable, '-c', SERVER], cwd=str(repo_root),
                             stderr=subprocess.PIPE, text=True)
    try:
        node = mw.Node('ue_1', argv=[])
        client = node.create_client(srv, '/ap_5/release')
        assert client.wait_for_service(20.0), 'server process not discovered'
        stamp = wall_msg(node)
        future = client.call_async(srv.Request(handover_id=42, ue_id=1, ap_id=5, new_ap=2,
                                               release_sent=stamp))
        assert mw.spin_until_future_complete(node, future, 10.0)
        reply = future.result()
        assert reply.handover_id == 42 and reply.released and reply.seq == 1
        sent = stamp.sec * 10**9 + stamp.nanosec
        released = reply.old_ap_released.sec * 10**9 + reply.old_ap_released.nanosec
        assert 0 <= released - sent < 10 * 10**9
    finally:
        child.terminate()
        assert child.wait(10) == 0, child.stderr.read()


def test_introspection_publishes_four_events_per_call(mw):
    """Four events per call; METADATA: no contents; OFF: none.

    CONTENTS: client and server publish REQUEST_SENT/RECEIVED with the request and
    RESPONSE_SENT/RECEIVED with the response, one sequence number (rclpy's
    configure_introspection on rclpy, ours on Cyclone DDS).
    """
    from hlwnet_ros.middleware.qos import RELIABLE_KEEP_ALL
    from hlwnet_ros.middleware.service_introspection import (ServiceIntrospectionState,
                                                             configure, event_topic)
    srv = mw.get_service_type(ADMIT)
    ap, ue, rec = (mw.Node(name, argv=[]) for name in ('ap_3', 'ue_1', 'metrics_recorder'))
    server = admit_server(ap, srv)
    client = ue.create_client(srv, '/ap_3/admit_handover')
    events = []
    rec.create_subscription(srv.Event, event_topic('/ap_3/admit_handover'), events.append,
                            RELIABLE_KEEP_ALL)
    for node, entity in ((ap, server), (ue, client)):
        configure(node, entity)
    assert client.wait_for_service(5.0)
    assert ue.wait_for(lambda: rec.count_publishers('/ap_3/admit_handover/_service_event')
                       == 2 and len(rec.get_publishers_info_by_topic(
                           '/ap_3/admit_handover/_service_event')) == 2, 10.0)
    ue.wait_for(lambda: False, 0.5)  # discovered is not yet matched on every vendor

    def call(ue_id):
        future = client.call_async(srv.Request(ue_id=ue_id, to_ap=3, rate_mbps=2.0))
        assert mw.spin_until_future_complete(ue, future, 5.0)
    call(4)
    assert rec.wait_for(lambda: len(events) >= 4, 10.0)
    assert type(events[0]).__name__.endswith('AdmitHandover_Event')
    by_type = {int(e.info.event_type): e for e in events}
    assert sorted(by_type) == [0, 1, 2, 3] and len(events) == 4
    assert {int(e.info.sequence_number) for e in events} == {1}
    for kind in (0, 1):
        assert len(by_type[kind].request) == 1 and len(by_type[kind].response) == 0
        assert by_type[kind].request[0].ue_id == 4
    for kind in (2, 3):
        assert len(by_type[kind].request) == 0 and by_type[kind].response[0].accepted
    for node, entity in ((ap, server), (ue, client)):
        configure(node, entity, ServiceIntrospectionState.METADATA)
    call(5)
    assert rec.wait_for(lambda: len(events) >= 8, 10.0)
    assert all(len(e.request) + len(e.response) == 0 for e in events[4:])
    assert {int(e.info.sequence_number) for e in events[4:]} == {2}
    for node, entity in ((ap, server), (ue, client)):
        configure(node, entity, ServiceIntrospectionState.OFF)
    call(6)
    rec.wait_for(lambda: len(events) > 8, 1.0)
    assert len(events) == 8


@pytest.fixture
def cyclone(monkeypatch, request):
    """The Cyclone DDS backend on this test's own domain."""
    from hlwnet_ros.middleware.testing import isolate
    isolate(monkeypatch, request.node.name)
    from hlwnet_ros.middleware import cyclone_backend as module
    yield module
    module.shutdown()


def test_cyclone_events_are_the_event_messages_bytes(cyclone):
    """The packed events equal the ``_Event`` class's serialization (every service, state)."""
    import numpy as np

    from hlwnet_ros.middleware.service_introspection import ServiceIntrospectionState as State
    from hlwnet_ros.middleware.service_introspection import configure
    mw = cyclone
    node = mw.Node('ap_0', argv=[])
    reg = node.context.registry
    info_type = reg.message_class('service_msgs/msg/ServiceEventInfo')
    time_type = reg.message_class('builtin_interfaces/msg/Time')
    gid = bytes(range(16))
    for name in reg.services:
        srv = mw.get_service_type(name)
        service = node.create_service(srv, '/' + name.split('/')[-1].lower(), lambda q, r: r)
        events = service.introspection
        for state in (State.CONTENTS, State.METADATA):
            configure(node, service, state)
            for kind in range(4):
                msg = srv.Request(seq=9) if kind < 2 else srv.Response(seq=5)
                ours = events.serialize(kind, gid, 77, msg)
                sec, nanosec = np.frombuffer(ours[8:16], '<u4')  # the stamp it took
                event = srv.Event(info=info_type(
                    event_type=kind, stamp=time_type(sec=int(sec), nanosec=int(nanosec)),
                    client_gid=np.frombuffer(gid, np.uint8), sequence_number=77))
                if state == State.CONTENTS:
                    setattr(event, 'request' if kind < 2 else 'response', [msg])
                assert ours == event.serialize(), (name, state, kind)
