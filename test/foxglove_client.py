"""A plain WebSocket client of Foxglove's protocol, for the live-view tests (loopback only)."""

import json
import socket
import struct
import threading
import time

SUBPROTOCOL = 'foxglove.sdk.v1'
MESSAGE_DATA = 0x01
"""Binary opcode of a message: opcode, uint32 subscription id, uint64 log time, payload."""


def free_port() -> int:
    """A TCP port free on 127.0.0.1 right now."""
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


class Collector(threading.Thread):
    """Connects (retrying until the server is up), subscribes to ``topic``, keeps payloads.

    Args:
        port: the server's port on 127.0.0.1.
        topic: the channel to subscribe to.
        want: stop after this many messages.
        timeout_s: give up after this long.
    """

    def __init__(self, port, topic, want=3, timeout_s=150.0):
        super().__init__(daemon=True)
        self.url = f'ws://127.0.0.1:{port}'
        self.topic, self.want, self.timeout_s = topic, want, timeout_s
        self.channel = None
        self.payloads = []
        self.error = None

    def run(self):
        from websockets.sync.client import connect
        deadline = time.monotonic() + self.timeout_s
        while time.monotonic() < deadline:
            try:
                ws = connect(self.url, subprotocols=[SUBPROTOCOL], open_timeout=2)
            except OSError:
                time.sleep(0.2)
                continue
            with ws:
                try:
                    self._collect(ws, deadline)
                except Exception as exc:  # noqa: BLE001 - reported by the test
                    self.error = repr(exc)
            return
        self.error = f'no server at {self.url} within {self.timeout_s:g} s'

    def _collect(self, ws, deadline):
        while time.monotonic() < deadline and len(self.payloads) < self.want:
            try:
                frame = ws.recv(timeout=1.0)
            except TimeoutError:
                continue
            if isinstance(frame, str):
                msg = json.loads(frame)
                if msg.get('op') == 'advertise' and self.channel is None:
                    for ch in msg['channels']:
                        if ch['topic'] == self.topic:
                            self.channel = ch
                            ws.send(json.dumps({'op': 'subscribe', 'subscriptions': [
                                {'id': 1, 'channelId': ch['id']}]}))
                continue
            if frame[0] == MESSAGE_DATA and struct.unpack_from('<I', frame, 1)[0] == 1:
                self.payloads.append(bytes(frame[13:]))
