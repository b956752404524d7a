"""ROS 2 services on Cyclone DDS in rmw_cyclonedds' wire format.

A service ``/s`` is a request topic ``rq/sRequest`` and a reply topic ``rr/sReply``. Every
request and reply body is preceded by rmw_cyclonedds' header ``{uint64 guid; int64 seq}``:
the client puts its request writer's instance handle and a per-client counter there, the
server copies the header into the reply, and the client keeps only replies carrying its
own guid. Servers announce ``serviceid=``, clients ``clientid=`` in USER_DATA; like
rmw_cyclonedds, a server holds a reply back until it has matched the reply reader of the
client that asked (else the reply could be sent before the client can receive it).
Interoperable with rmw_cyclonedds peers; rmw_fastrtps encodes request ids differently.
"""

import secrets
import struct
import time

from cyclonedds._clayer import ddspy_take
from cyclonedds.core import ReadCondition
from cyclonedds.pub import DataWriter
from cyclonedds.qos import Policy
from cyclonedds.sub import DataReader

from hlwnet_ros.middleware.callback_guards import NO_REPLY, guard_service
from hlwnet_ros.middleware.cdr import ENCAPSULATION_LE, CdrError
from hlwnet_ros.middleware.cyclone_backend.entities import (ANY_STATE, TAKE_BATCH, dds_qos,
                                                            gid_of, write_bytes)
from hlwnet_ros.middleware.cyclone_backend.introspection import EventWriter, header_gid_and_seq
from hlwnet_ros.middleware.futures import Future
from hlwnet_ros.middleware.names import dds_service_topics
from hlwnet_ros.middleware.qos import SERVICES
from hlwnet_ros.middleware.seq import SeqCounter
from hlwnet_ros.middleware.service_introspection import (REQUEST_RECEIVED, REQUEST_SENT,
                                                         RESPONSE_RECEIVED, RESPONSE_SENT)

HEADER = struct.Struct('<Qq')
BODY_OFFSET = 4 + HEADER.size
"""Request/reply body offset: encapsulation header + request header."""
GUID_MASK = 0xFFFF_FFFF_FFFF_FFFF
HOLD_REPLY_S = 5.0
"""How long a reply waits for the asking client's reply reader to match."""


def _user_data_value(endpoint, key):
    """``value`` of ``key=value;`` in a matched endpoint's USER_DATA, or ``None``."""
    if endpoint is None:
        return None
    try:
        data = endpoint.qos[Policy.Userdata].data.decode(errors='replace')
    except (KeyError, AttributeError):
        return None
    for item in data.split(';'):
        name, sep, value = item.partition('=')
        if sep and name == key:
            return value
    return None


def _matched(get) -> list:
    """Instance handles of an endpoint's matched peers (``get`` is the bound getter).

    cyclonedds-python 11 sizes its buffer with one call and fills it with a second; a
    peer that matches in between makes it raise IndexError, so retry.
    """
    for _ in range(10):
        try:
            return get()
        except IndexError:
            continue
    return []


def _u64(handle: int) -> int:
    """An instance handle as unsigned (matched-endpoint lists give it signed, infos not)."""
    return handle & 0xFFFF_FFFF_FFFF_FFFF


def _matched_subscriptions(writer) -> list:
    """Instance handles of a writer's matched readers."""
    return _matched(writer.get_matched_subscriptions)


class _Endpoints:
    """The request and reply DDS entities of one service or client."""

    def __init__(self, ctx, srv_type, fq_name, id_key, request_writer):
        self.ident = secrets.token_hex(16)
        request_topic, reply_topic = dds_service_topics(fq_name)
        user_data = f'typehash={srv_type.type_hash};{id_key}={self.ident};'
        req = ctx.topic(request_topic, srv_type.Request.__msgtype__, request_header=True)
        rep = ctx.topic(reply_topic, srv_type.Response.__msgtype__, request_header=True)
        part = ctx.participant
        if request_writer:
            self.writer = DataWriter(part, req, qos=dds_qos(SERVICES, user_data, True))
            self.reader = DataReader(part, rep, qos=dds_qos(SERVICES, user_data))
        else:
            self.reader = DataReader(part, req, qos=dds_qos(SERVICES, user_data))
            self.writer = DataWriter(part, rep, qos=dds_qos(SERVICES, user_data, True))
        self.gids = (gid_of(self.reader), gid_of(self.writer))
        self.condition = ReadCondition(self.reader, ANY_STATE)

    def take(self):
        samples = ddspy_take(self.reader._ref, ANY_STATE, TAKE_BATCH)
        return [] if isinstance(samples, int) else samples


class Service:
    """Serves ``callback(request, response) -> response`` on a service name."""

    def __init__(self, ctx, logger, srv_type, fq_name, callback):
        self.srv_type = srv_type
        self.service_name = fq_name
        self.callback = callback
        self._guarded = guard_service(callback, logger, fq_name)
        self.served = 0
        self.errors = 0
        self._logger = logger
        self._io = _Endpoints(ctx, srv_type, fq_name, 'serviceid', request_writer=False)
        self._ctx = ctx
        self._numbering = SeqCounter(srv_type.Response)
        self._client_of = {}
        self._ready_clients = set()
        self._reply_readers_seen = set()
        self._match_counts = None
        self._held = []
        self.introspection = EventWriter(ctx, srv_type, fq_name)
        self._key = ctx.add_handler(self._io.condition, self._on_requests)
        ctx.add_service(self)

    def configure_introspection(self, clock, service_event_pub_qos, introspection_state):
        """Publish this server's events (rclpy's method) on ``<service>/_service_event``."""
        self.introspection.configure(clock, service_event_pub_qos, introspection_state)

    @property
    def gids(self):
        """(request reader gid, reply writer gid)."""
        return self._io.gids

    def _on_requests(self):
        for data, info in self._io.take():
            if info.valid_data:
                self._serve(data, info.publication_handle)

    def _serve(self, data, publication):
        try:
            request = self.srv_type.Request.deserialize(data, BODY_OFFSET)
        except CdrError as exc:
            self._logger.warn(f'dropped a malformed request on {self.service_name}: {exc}',
                              throttle_duration_sec=1.0)
            return
        if self.introspection.on:
            self.introspection.publish(REQUEST_RECEIVED, *header_gid_and_seq(data), request)
        response = self._guarded(request, self.srv_type.Response())
        if response is NO_REPLY:  # logged by the guard; the client times out
            self.errors += 1
            return
        self._numbering.stamp(response)
        buf = bytearray(ENCAPSULATION_LE)
        buf += data[4:BODY_OFFSET]
        response.serialize_into(buf)
        self.served += 1
        if self.introspection.on:
            self.introspection.publish(RESPONSE_SENT, *header_gid_and_seq(data), response)
        if self._client_ready(publication):
            write_bytes(self._io.writer._ref, bytes(buf), self.service_name)
        else:
            self._held.append((time.monotonic() + HOLD_REPLY_S, bytes(buf), publication))
            self._ctx.add_retry(self._send_held)

    def _client_ready(self, publication) -> bool:
        publication = _u64(publication)
        if publication not in self._client_of:
            endpoint = self._io.reader.get_matched_publication_data(publication)
            self._client_of[publication] = _user_data_value(endpoint, 'clientid')
        client = self._client_of[publication]
        if client is None or client in self._ready_clients:
            return True  # a client without clientid: assume all is well (as rmw does)
        self._learn_reply_readers()
        return client in self._ready_clients

    def _learn_reply_readers(self) -> None:
        for handle in _matched_subscriptions(self._io.writer):
            if handle in self._reply_readers_seen:
                continue
            found = _user_data_value(self._io.writer.get_matched_subscription_data(handle),
                                     'clientid')
            if found is not None:
                self._reply_readers_seen.add(handle)
                self._ready_clients.add(found)

    def refresh_clients(self) -> None:
        """Learn the clients matched since the last look, off the reply path.

        Looking a client up in the discovery data takes 0.2-0.6 ms a peer; done at a reply,
        it lands in the handover legs being timed. Run by the loop now and then
        (:meth:`~.context.Context.spin_once`); cheap while nothing new has matched.
        """
        counts = (self._io.reader.get_subscription_matched_status().total_count,
                  self._io.writer.get_publication_matched_status().total_count)
        if counts == self._match_counts:
            return
        self._match_counts = counts
        for handle in _matched(self._io.reader.get_matched_publications):
            if _u64(handle) not in self._client_of:
                endpoint = self._io.reader.get_matched_publication_data(handle)
                self._client_of[_u64(handle)] = _user_data_value(endpoint, 'clientid')
        self._learn_reply_readers()

    def _send_held(self) -> bool:
        keep = []
        for deadline, data, publication in self._held:
            if self._client_ready(publication) or time.monotonic() > deadline:
                write_bytes(self._io.writer._ref, data, self.service_name)
            else:
                keep.append((deadline, data, publication))
        self._held = keep
        return bool(keep)


class Client:
    """Calls a service asynchronously: ``call_async(request) -> Future``."""

    def __init__(self, ctx, logger, srv_type, fq_name):
        self.srv_type = srv_type
        self.service_name = fq_name
        self._logger = logger
        self._io = _Endpoints(ctx, srv_type, fq_name, 'clientid', request_writer=True)
        self._guid = self._io.writer.instance_handle & GUID_MASK
        self._guid_bytes = struct.pack('<Q', self._guid)
        self._numbering = SeqCounter(srv_type.Request)
        """Numbers the requests: ``seq`` (when the type has one) and the request header."""
        self._pending = {}
        self._ctx = ctx
        self.introspection = EventWriter(ctx, srv_type, fq_name)
        self._key = ctx.add_handler(self._io.condition, self._on_replies)
        self._waking = True
        # Every reply of the service reaches every client of it (ROS 2's design): an idle
        # client would wake its process for the other clients' replies, so it listens only
        # while a call of its own is out (what arrived meanwhile is discarded on the next take).
        self._set_waking(False)

    def _set_waking(self, waking: bool) -> None:
        if waking == self._waking:
            return
        self._waking = waking
        if waking:
            self._ctx.waitset.attach(self._io.condition, self._key)
        else:
            self._ctx.waitset.detach(self._key)

    @property
    def gids(self):
        """(reply reader gid, request writer gid)."""
        return self._io.gids

    def configure_introspection(self, clock, service_event_pub_qos, introspection_state):
        """Publish this client's events (rclpy's method) on ``<service>/_service_event``."""
        self.introspection.configure(clock, service_event_pub_qos, introspection_state)

    def call_async(self, request) -> Future:
        """Send ``request``; the future completes (from the spin loop) with the response."""
        if type(request) is not self.srv_type.Request:
            raise TypeError(f'{self.service_name} takes {self.srv_type.Request.__msgtype__}')
        self._numbering.stamp(request)
        seq = self._numbering.seq
        buf = bytearray(ENCAPSULATION_LE)
        buf += HEADER.pack(self._guid, seq)
        request.serialize_into(buf)
        future = Future()
        self._pending[seq] = future
        self._set_waking(True)
        try:
            write_bytes(self._io.writer._ref, bytes(buf), self.service_name)
        except Exception as exc:  # noqa: BLE001 - surfaces through the future
            del self._pending[seq]
            self._set_waking(bool(self._pending))
            future.set_exception(exc)
            return future
        if self.introspection.on:
            self.introspection.publish(REQUEST_SENT, *header_gid_and_seq(buf), request)
        return future

    def _on_replies(self):
        for data, info in self._io.take():
            # Every client of the service sees every reply: check the guid before decoding.
            if not info.valid_data or data[4:12] != self._guid_bytes:
                continue
            (seq,) = struct.unpack_from('<q', data, 12)
            future = self._pending.pop(seq, None)
            if self.introspection.on:  # rcl: on every reply taken, awaited or not
                self._introspect_reply(data)
            if future is None or future.done():
                continue
            try:
                future.set_result(self.srv_type.Response.deserialize(data, BODY_OFFSET))
            except CdrError as exc:
                future.set_exception(exc)
            except Exception:  # noqa: BLE001 - a done callback failed; keep spinning
                self._logger.error(f'a done callback of {self.service_name} raised',
                                   throttle_duration_sec=1.0)
        if not self._pending:
            self._set_waking(False)

    def _introspect_reply(self, data) -> None:
        try:
            response = self.srv_type.Response.deserialize(data, BODY_OFFSET)
        except CdrError:
            return  # reported through the future
        self.introspection.publish(RESPONSE_RECEIVED, *header_gid_and_seq(data), response)

    def service_is_ready(self) -> bool:
        """Whether a server's request reader and reply writer are both matched."""
        return (self._io.writer.get_publication_matched_status().current_count > 0
                and self._io.reader.get_subscription_matched_status().current_count > 0)

    def wait_for_service(self, timeout_sec=None) -> bool:
        """Block until :meth:`service_is_ready` (discovery runs in Cyclone's threads)."""
        deadline = None if timeout_sec is None else time.monotonic() + timeout_sec
        while not self.service_is_ready():
            if deadline is not None and time.monotonic() >= deadline:
                return False
            time.sleep(0.01)
        return True

    def remove_pending_request(self, future) -> None:
        """Forget a pending call (e.g. after a timeout); a late reply is then ignored."""
        for seq, pending in list(self._pending.items()):
            if pending is future:
                del self._pending[seq]
        if not self._pending:
            self._set_waking(False)

    @property
    def pending_count(self) -> int:
        """Calls sent whose reply has not arrived."""
        return len(self._pending)
