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


NAME = '/ap_0/get_update_interval'


def _lossy_server(mw, answer_unless, **calls_args):
    """A UE's calls to an AP that drops its reply to request n (1-based) if ``answer_unless(n)``.

    Returns ``(ue, calls, seen, ask)``: ``seen`` the UE ids of the requests served,
    ``ask(ue_id, timeout_s)`` the answers once one came (polling the calls meanwhile), else
    ``[]``.
    """
    srv = mw.get_service_type(INTERVAL)
    ue = mw.Node('ue_0', argv=[])
    ap = mw.Node('ap_0', argv=[])
    seen = []

    def answer(request, response):
        seen.append(int(request.ue_id))
        if answer_unless(len(seen)):
            raise RuntimeError('reply lost')  # a failed callback sends no reply
        response.ue_id, response.valid, response.interval_s = request.ue_id, True, 0.7
        return response
    ap.create_service(srv, NAME, answer)
    calls = ServiceCalls(ue, **calls_args)
    calls.client(srv, NAME)
    assert ue.wait_for(lambda: calls.all_ready(), 10.0)

    def ask(ue_id, timeout_s):
        answers = []
        calls.call(srv, NAME, srv.Request(ue_id=ue_id), answers.append)
        ue.wait_for(lambda: (calls.poll(), answers)[1], timeout_s)
        return answers
    return ue, calls, seen, ask


def test_a_call_whose_reply_is_lost_is_sent_again_and_answered(mw):
    """A lost first reply: the call goes out again after ``retry_s`` and is answered.

    The server's callback fails the first time, so nothing is sent back; nothing is given up.
    """
    _, calls, seen, ask = _lossy_server(mw, lambda n: n == 1, timeout_s=10.0, retry_s=0.3)
    answers = ask(4, 8.0)
    assert answers
    assert seen == [4, 4] and answers[0].interval_s == 0.7 and answers[0].ue_id == 4
    assert calls.resends == 1 and calls.timeouts == 0 and not calls.busy


def test_a_call_never_answered_is_resent_with_backoff_then_given_up(mw):
    """No reply ever: sent again after 0.2 s, then 0.4 s later, ...; given up at 1.2 s.

    Sends at 0, 0.2 and 0.6 s (the next would be at 1.4 s); a loaded host that stalls the
    loop may skip one, but without the doubling there would be five.
    """
    ue, calls, seen, ask = _lossy_server(mw, lambda n: True, timeout_s=1.2, retry_s=0.2)
    answers = ask(2, 8.0)
    assert answers
    assert answers == [None] and calls.timeouts == 1
    assert 1 <= calls.resends <= 2
    assert ue.wait_for(lambda: len(seen) == calls.resends + 1, 2.0)


def test_once_replies_came_a_lost_one_is_asked_again_after_a_few_reply_times(mw):
    """Once replies came, a lost one is asked again after a few reply times, not 5 s.

    The resend timer follows the replies' smoothed time (here milliseconds): a lockstep
    graph waits for every lost reply.
    """
    import time
    _, calls, seen, ask = _lossy_server(mw, lambda n: n == 2, timeout_s=20.0, retry_s=5.0)
    assert ask(1, 5.0) and calls.reply_s is not None
    t0 = time.monotonic()
    assert ask(2, 10.0)
    assert time.monotonic() - t0 < 4.0 and calls.resends == 1 and seen == [1, 2, 2]


def test_a_server_that_went_away_is_given_up_then_refused_at_once(mw):
    """Answered, then the server is destroyed: the next call is orphaned, later ones refused.

    Calls to a server seen before do not ask the graph (a graph query per call was 20 % of a
    composed graph's time); the orphan check of ``poll`` notices it within a second, and a
    call after that fails in ``call`` itself while the server stays away.
    """
    import time
    import pytest
    if mw.NAME != 'rclpy':
        pytest.skip("the Cyclone fallback's destroy_node keeps the node's services (their DDS "
                    'entities live until the process ends; a killed AP process is covered by '
                    'test_graph_kills.py)')
    srv = mw.get_service_type(INTERVAL)
    ue = mw.Node('ue_0', argv=[])
    ap = mw.Node('ap_0', argv=[])
    calls = ServiceCalls(ue, timeout_s=30.0)
    _serve(ap, srv, '/ap_0/get_update_interval', 0.5)

    def ask(ue_id, timeout_s):
        answers = []
        calls.call(srv, '/ap_0/get_update_interval', srv.Request(ue_id=ue_id), answers.append)
        ue.wait_for(lambda: (calls.poll(), answers)[1], timeout_s)
        return answers
    assert [a.ue_id for a in ask(1, 10.0)] == [1]
    client = calls._clients['/ap_0/get_update_interval']
    asked, is_ready = [], client.service_is_ready
    client.service_is_ready = lambda: asked.append(1) or is_ready()
    assert [a.ue_id for a in ask(5, 10.0)] == [5] and asked == []  # no graph query
    ap.destroy_node()  # the AP is gone (as a killed one)
    assert ue.wait_for(lambda: not is_ready(), 10.0)
    t0 = time.monotonic()
    assert ask(2, 10.0) == [None]  # sent (not asked about), then orphaned: not the 30 s timeout
    assert time.monotonic() - t0 < 5.0 and not calls.busy
    refused = []
    calls.call(srv, '/ap_0/get_update_interval', srv.Request(ue_id=3), refused.append)
    assert refused == [None]  # at once, without a spin
    assert calls.timeouts == 2 and asked  # asked about once its call was orphaned
