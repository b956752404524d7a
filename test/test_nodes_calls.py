"""ServiceCalls: whether the clients made so far are matched (what a realtime agent waits for)."""

from hlwnet_ros.nodes.calls import ServiceCalls

INTERVAL = 'hlwnet_msgs/srv/GetUpdateInterval'


def _serve(node, srv, name, interval_s):
    def answer(request, response):
        response.ue_id, response.valid, response.interval_s = request.ue_id, True, interval_s
        return response
    return node.create_service(srv, name, answer)


def test_all_ready_waits_for_every_client_made_so_far(mw):
    """Two clients, one server: not ready; the second server comes: ready, and calls work."""
    srv = mw.get_service_type(INTERVAL)
    ue = mw.Node('ue_0', argv=[])
    ap = mw.Node('ap_0', argv=[])
    calls = ServiceCalls(ue, timeout_s=5.0)
    assert calls.all_ready()  # no clients yet
    calls.client(srv, '/ap_0/get_update_interval')
    calls.client(srv, '/ap_1/get_update_interval')
    _serve(ap, srv, '/ap_0/get_update_interval', 0.5)
    ue.wait_for(lambda: calls.all_ready(), 2.0)
    assert not calls.all_ready()  # /ap_1 has no server
    _serve(ap, srv, '/ap_1/get_update_interval', 1.5)
    assert ue.wait_for(lambda: calls.all_ready(), 10.0)
    answers = []
    calls.call(srv, '/ap_1/get_update_interval', srv.Request(ue_id=3), answers.append)
    assert ue.wait_for(lambda: answers, 5.0)
    assert answers[0].ue_id == 3 and answers[0].interval_s == 1.5


def test_all_ready_waits_for_a_reader_of_the_introspection_events(mw):
    """Recording (introspect=True): a matched server is not enough, the recorder must be there."""
    from hlwnet_ros.middleware.qos import RELIABLE_KEEP_ALL
    from hlwnet_ros.middleware.service_introspection import event_topic
    srv = mw.get_service_type(INTERVAL)
    ue = mw.Node('ue_0', argv=[])
    ap = mw.Node('ap_0', argv=[])
    calls = ServiceCalls(ue, timeout_s=5.0, introspect=True)
    calls.client(srv, '/ap_0/get_update_interval')
    _serve(ap, srv, '/ap_0/get_update_interval', 0.5)
    assert ue.wait_for(lambda: calls._clients['/ap_0/get_update_interval'].service_is_ready(),
                       10.0)
    assert not calls.all_ready()  # no reader of /ap_0/get_update_interval/_service_event
    rec = mw.Node('metrics_recorder', argv=[])
    rec.create_subscription(srv.Event, event_topic('/ap_0/get_update_interval'),
                            lambda m: None, RELIABLE_KEEP_ALL)
    assert ue.wait_for(lambda: calls.all_ready(), 10.0)


def test_on_busy_spans_the_calls_in_flight_including_one_sent_from_a_reply(mw):
    """True when the first call goes out; False only once the reply to the last is handled.

    A handover's release is sent from the admission's reply: the agent stays busy between.
    """
    srv = mw.get_service_type(INTERVAL)
    ue = mw.Node('ue_0', argv=[])
    ap = mw.Node('ap_0', argv=[])
    _serve(ap, srv, '/ap_0/get_update_interval', 0.5)
    _serve(ap, srv, '/ap_1/get_update_interval', 1.5)
    events, answers = [], []
    calls = ServiceCalls(ue, timeout_s=5.0, on_busy=events.append)
    calls.client(srv, '/ap_0/get_update_interval')
    calls.client(srv, '/ap_1/get_update_interval')
    assert ue.wait_for(lambda: calls.all_ready(), 10.0)

    def first(response):
        answers.append(response.interval_s)
        assert events == [True]  # still busy while the reply is handled
        calls.call(srv, '/ap_1/get_update_interval', srv.Request(ue_id=1), last)

    def last(response):
        answers.append(response.interval_s)
        assert events == [True]
    calls.call(srv, '/ap_0/get_update_interval', srv.Request(ue_id=1), first)
    assert events == [True]
    assert ue.wait_for(lambda: len(answers) == 2, 5.0)
    assert answers == [0.5, 1.5] and events == [True, False] and not calls.busy
