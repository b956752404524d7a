"""Asynchronous service calls with readiness waits and timeouts, for lockstep nodes.

A lockstep UE agent talks to a few of the 17 APs only, so its clients are created on first
use (creating 51 per agent up front would add thousands of endpoints to discovery; a
realtime agent does so all the same, :mod:`.ue_realtime`, and waits with :meth:`ServiceCalls.
all_ready`). A call then waits, without blocking the loop, until the server is matched,
and gives up after a timeout; a call to a server that was matched before and has gone is
given up within a second, and later calls to it fail at once (a lost AP must not stall
every later step). :meth:`ServiceCalls.poll`, run from the node's ``tick``, drives the
waits and timeouts.

A call with no reply after ``retry_s`` is sent again (then after twice as long, and so on,
until its deadline): Fast DDS drops a reply when the server has not yet matched the
client's reply reader (it waits 100 ms for it), which on a loaded host happens to a client
created just before its first call; giving up would put a timing-dependent fallback into a
lockstep run that must equal the engine. The AP answers a repeated handover request with
the answer it gave (:meth:`~hlwnet_ros.nodes.access_point.AccessPoint.on_admit`), and the
update interval is a pure function of the request, so asking again changes nothing.
"""

import time

MIN_RETRY_S = 0.1
"""The shortest wait for a reply before a call is sent again, s."""
SERVER_CHECK_S = 0.5
"""How often :meth:`ServiceCalls.poll` asks whether the servers of its calls are there, s
(a graph query); a call in flight is asked about only once it is that old."""


class _Call:
    """One call: where it goes, what it sends, what to do with the answer."""

    def __init__(self, name, client, request, on_done, deadline):
        self.name, self.client, self.request = name, client, request
        self.on_done, self.deadline = on_done, deadline
        self.future = None
        self.sent_at = self.resend_at = None
        self.sends = 0


class ServiceCalls:
    """Lazily created clients of one node, and its calls in flight.

    Args:
        node: the middleware node.
        timeout_s: seconds a call may take from :meth:`call` to its reply.
        introspect: a bag is recorded: each client publishes its calls on
            ``<service>/_service_event`` (:mod:`~hlwnet_ros.middleware.service_introspection`)
            and waits before its first call until a reader of that topic (the recorder) is
            there, so the bag has every call; at most ``tap_grace_s`` after the server.
        tap_grace_s: seconds to wait for the recorder (a lost recorder stalls nothing).
        retry_s: at most this many seconds without a reply before a call is sent again
            (doubling each time); once replies came, four times their smoothed time (as
            TCP's retransmission timer), at least :data:`MIN_RETRY_S`: in a composed graph
            a reply takes milliseconds and every lost one holds the lockstep up, on a loaded
            host with 119 processes one took 0.4 s.
        on_busy: ``on_busy(True)`` when a call goes out with none in flight, ``on_busy(False)``
            when the last reply is in (or given up) and its ``on_done`` has run; e.g.
            :meth:`.priority.CallBoost.set`.
    """

    def __init__(self, node, timeout_s: float, introspect: bool = False,
                 tap_grace_s: float = 2.0, on_busy=None, retry_s: float = 1.0):
        self.node = node
        self.timeout_s = timeout_s
        self.retry_s = retry_s
        self.introspect = introspect
        self.tap_grace_s = tap_grace_s
        self._server_ready_at = {}
        self._clients = {}
        self._waiting = []
        self._in_flight = []
        self._seen_ready = set()
        self._gone = set()
        """Servers matched once whose calls were orphaned (asked about again on each call)."""
        self._on_busy = on_busy
        self._was_busy = False
        self._looked_at = -SERVER_CHECK_S
        self.timeouts = 0
        """Calls given up."""
        self.resends = 0
        """Calls sent again for want of a reply."""
        self.reply_s = None
        """Smoothed time from sending a call to its reply, s (``None`` before the first)."""

    def client(self, srv_type, name):
        """The client of service ``name`` (created on first use)."""
        if name not in self._clients:
            client = self._clients[name] = self.node.create_client(srv_type, name)
            if self.introspect:
                from hlwnet_ros.middleware.service_introspection import configure
                configure(self.node, client)
        return self._clients[name]

    def all_ready(self) -> bool:
        """Whether every client made so far has its server (and the tap) matched."""
        for name, client in self._clients.items():
            if name in self._seen_ready:
                continue
            if not client.service_is_ready() or not self._recorder_ready(name, client):
                return False
            self._seen_ready.add(name)
        return True

    def call(self, srv_type, name, request, on_done) -> None:
        """Send ``request`` once ``name`` is matched; ``on_done(response or None)`` later.

        ``None`` means the call failed: no server in time, no reply in time, or the server
        went away.
        """
        call = _Call(name, self.client(srv_type, name), request, on_done,
                     time.monotonic() + self.timeout_s)
        if self._ready(call):
            self._send(call)
        elif name in self._seen_ready:  # it was there and has gone (just asked)
            self._give_up(call)
        else:
            self._waiting.append(call)

    def _ready(self, call) -> bool:
        if call.name in self._seen_ready:
            return self._still_there(call)
        if not call.client.service_is_ready():
            return False
        first = self._server_ready_at.setdefault(call.name, time.monotonic())
        if not self._recorder_ready(call.name, call.client) and \
                time.monotonic() - first < self.tap_grace_s:
            return False
        self._seen_ready.add(call.name)
        return True

    def _still_there(self, call) -> bool:
        """Whether a server matched before is still there.

        Not asked on each call: ``service_is_ready`` is a graph query, and asked on every
        call it took 20 % of a composed 50-UE realtime graph's process (py-spy), 32 % when
        asked at most every :data:`SERVER_CHECK_S` per service (a UE calls each one
        rarely). A server that went away is noticed by :meth:`poll` (the call is orphaned,
        within two :data:`SERVER_CHECK_S`); from then on each call to it asks again, and
        fails at once while it is still gone.
        """
        if call.name not in self._gone:
            return True
        if not call.client.service_is_ready():
            return False
        self._gone.discard(call.name)
        return True

    def _send(self, call) -> None:
        if not self._in_flight:
            self._busy_changed(True)
        self._in_flight.append(call)
        self._transmit(call)

    def _transmit(self, call) -> None:
        call.future = future = call.client.call_async(call.request)
        call.sent_at = time.monotonic()
        call.resend_at = call.sent_at + self._retry_after() * 2 ** call.sends
        call.sends += 1
        future.add_done_callback(lambda f: self._finish(call, f))

    def _busy_changed(self, busy: bool) -> None:
        if self._on_busy is not None and busy != self._was_busy:
            self._was_busy = busy
            self._on_busy(busy)

    def _settle(self) -> None:
        """After a reply or a give-up (whose ``on_done`` may have sent the next call)."""
        if not self._in_flight:
            self._busy_changed(False)

    def _retry_after(self) -> float:
        if self.reply_s is None:
            return self.retry_s
        return min(self.retry_s, max(MIN_RETRY_S, 4.0 * self.reply_s))

    def _finish(self, call, future) -> None:
        if call not in self._in_flight or future is not call.future:
            return  # already given up, or sent again
        self._in_flight.remove(call)
        took = time.monotonic() - call.sent_at
        self.reply_s = took if self.reply_s is None else 0.875 * self.reply_s + 0.125 * took
        try:
            response = future.result()
        except Exception:  # noqa: BLE001 - a failed call reads as no answer
            response = None
        call.on_done(response)
        self._settle()

    def poll(self) -> None:
        """Send calls whose server became ready; give up late ones and orphaned ones.

        Whether a server is there is a graph query (``service_is_ready``: 70 % of a composed
        100-UE graph's process time when asked on every poll, i.e. after every callback),
        so it is asked at most every :data:`SERVER_CHECK_S`, and for a call in flight only
        once it is that old (a lost AP is still noticed within a second); deadlines and
        resends are checked on every poll.
        """
        now = time.monotonic()
        look = now - self._looked_at >= SERVER_CHECK_S
        if look:
            self._looked_at = now
        waiting, self._waiting = self._waiting, []
        for call in waiting:
            if look and self._ready(call):
                self._send(call)
            elif now > call.deadline:
                self._give_up(call)
            else:
                self._waiting.append(call)
        for call in list(self._in_flight):
            if call.future.done():
                continue
            orphaned = look and now - call.sent_at > SERVER_CHECK_S and \
                not call.client.service_is_ready()
            if now > call.deadline or orphaned:
                if orphaned:
                    self._gone.add(call.name)
                self._in_flight.remove(call)
                call.client.remove_pending_request(call.future)
                self._give_up(call)
                self._settle()
            elif now > call.resend_at:
                self.resends += 1
                self.node.get_logger().warn(
                    f'{call.name}: no reply in {now - call.sent_at:.1f} s; asking again',
                    throttle_duration_sec=5.0)
                call.client.remove_pending_request(call.future)
                self._transmit(call)

    def _give_up(self, call) -> None:
        self.timeouts += 1
        call.on_done(None)

    def _recorder_ready(self, name, client) -> bool:
        """Whether the client's introspection events have a reader (or none are sent)."""
        if not self.introspect:
            return True
        events = getattr(client, 'introspection', None)
        if events is not None:  # Cyclone DDS: the event writer's own matches
            return events.matched() > 0
        from hlwnet_ros.middleware.service_introspection import event_topic
        return self.node.count_subscribers(event_topic(name)) > 0  # rclpy: discovery

    @property
    def busy(self) -> bool:
        """Whether calls are waiting or in flight."""
        return bool(self._waiting or self._in_flight)
