"""Asynchronous service calls with readiness waits and timeouts, for lockstep nodes.

A UE agent talks to a few of the 17 APs only, so its clients are created on first use
(creating 51 per agent up front would add thousands of endpoints to discovery). A call
then waits, without blocking the loop, until the server is matched, and gives up after a
timeout; :meth:`ServiceCalls.poll` (run from the node's ``tick``) drives both.
"""

import time


class ServiceCalls:
    """Lazily created clients of one node, and its calls in flight.

    Args:
        node: the middleware node.
        timeout_s: seconds a call may take from :meth:`call` to its reply.
    """

    def __init__(self, node, timeout_s: float):
        self.node = node
        self.timeout_s = timeout_s
        self._clients = {}
        self._waiting = []
        self._in_flight = []
        self.timeouts = 0
        """Calls given up."""

    def client(self, srv_type, name):
        """The client of service ``name`` (created on first use)."""
        if name not in self._clients:
            self._clients[name] = self.node.create_client(srv_type, name)
        return self._clients[name]

    def call(self, srv_type, name, request, on_done) -> None:
        """Send ``request`` once ``name`` is matched; ``on_done(response or None)`` later.

        ``None`` means the call timed out (no server, or no reply in time).
        """
        entry = [self.client(srv_type, name), request, on_done,
                 time.monotonic() + self.timeout_s, None]
        if entry[0].service_is_ready():
            self._send(entry)
        else:
            self._waiting.append(entry)

    def _send(self, entry):
        client, request = entry[0], entry[1]
        future = client.call_async(request)
        entry[4] = future
        self._in_flight.append(entry)
        future.add_done_callback(lambda f: self._finish(entry, f))

    def _finish(self, entry, future):
        if entry not in self._in_flight:
            return  # already timed out
        self._in_flight.remove(entry)
        try:
            response = future.result()
        except Exception:  # noqa: BLE001 - a failed call reads as no answer
            response = None
        entry[2](response)

    def poll(self) -> None:
        """Send calls whose server became ready; time out the late ones."""
        now = time.monotonic()
        waiting, self._waiting = self._waiting, []
        for entry in waiting:
            if entry[0].service_is_ready():
                self._send(entry)
            elif now > entry[3]:
                self._give_up(entry)
            else:
                self._waiting.append(entry)
        for entry in list(self._in_flight):
            if now > entry[3] and not entry[4].done():
                self._in_flight.remove(entry)
                entry[0].remove_pending_request(entry[4])
                self._give_up(entry)

    def _give_up(self, entry):
        self.timeouts += 1
        entry[2](None)

    @property
    def busy(self) -> bool:
        """Whether calls are waiting or in flight."""
        return bool(self._waiting or self._in_flight)
