"""The UE side of one handover: admit at the target AP, release at the old one, report.

One attempt has one ``handover_id = (ue_id << 32) | attempt``. Legs, each with a wall-clock
stamp: ``request_sent`` (here), ``ap_received`` / ``ap_committed`` (the target's
AdmitHandover response), ``response_received`` (here), ``old_ap_released`` (the old AP's
ReleaseHandover response). The finished attempt goes out as one ``HandoverEvent``; an
initial association (no old AP) skips the release.
"""

from hlwnet_ros.network.handover import HHO, classify
from hlwnet_ros.nodes import topics


class HandoverSignalling:
    """Runs handover attempts of one UE over :class:`~.calls.ServiceCalls`.

    Args:
        node: the UE agent (message types, clock, ``stamp_of``).
        calls: its :class:`~.calls.ServiceCalls`.
        event_pub: publisher of ``/hlwnet/handover_events``.
        ue_id: the UE.
    """

    def __init__(self, node, calls, event_pub, ue_id: int):
        self.node = node
        self.calls = calls
        self.event_pub = event_pub
        self.ue_id = ue_id
        self.attempts = 0
        self._admit = node.srv_type(topics.ADMIT_TYPE)
        self._release = node.srv_type(topics.RELEASE_TYPE)
        self._event_type = node.msg_type(topics.TYPES[topics.HANDOVER_EVENTS])

    def start(self, step: int, from_ap: int, to_ap: int, rate_mbps: float, sinr_db: float,
              on_finished) -> None:
        """Move the UE from ``from_ap`` (-1: none) to ``to_ap``; then ``on_finished(moved)``."""
        self.attempts += 1
        ev = self._event_type(handover_id=(self.ue_id << 32) | self.attempts,
                              stamp=self.node.stamp_of(step), step=step, ue_id=self.ue_id,
                              from_ap=from_ap, to_ap=to_ap, kind=self._kind(from_ap, to_ap))
        clock = self.node.get_clock()
        ev.request_sent = clock.wall_msg()
        request = self._admit.Request(
            handover_id=ev.handover_id, stamp=ev.stamp, step=step, ue_id=self.ue_id,
            from_ap=from_ap, to_ap=to_ap, rate_mbps=rate_mbps, sinr_db=sinr_db,
            request_sent=ev.request_sent)
        self.calls.call(self._admit, topics.admit_service(to_ap), request,
                        lambda resp: self._admitted(ev, resp, on_finished))

    def _kind(self, from_ap, to_ap) -> int:
        kind = classify(from_ap, to_ap, self.node.params.scenario)
        if kind is None:
            return self._event_type.KIND_INITIAL
        return self._event_type.KIND_HHO if kind == HHO else self._event_type.KIND_VHO

    def _admitted(self, ev, response, on_finished) -> None:
        ev.response_received = self.node.get_clock().wall_msg()
        if response is None or not response.accepted:
            ev.outcome = ev.OUTCOME_TIMEOUT if response is None else ev.OUTCOME_REJECTED
            if response is not None:
                ev.ap_received = response.ap_received
            self._finish(ev, False, on_finished)
            return
        ev.ap_received, ev.ap_committed = response.ap_received, response.ap_committed
        if ev.from_ap < 0:
            ev.outcome = ev.OUTCOME_COMPLETED
            self._finish(ev, True, on_finished)
            return
        request = self._release.Request(
            handover_id=ev.handover_id, stamp=ev.stamp, step=ev.step, ue_id=self.ue_id,
            ap_id=ev.from_ap, new_ap=ev.to_ap, release_sent=self.node.get_clock().wall_msg())
        self.calls.call(self._release, topics.release_service(ev.from_ap), request,
                        lambda resp: self._released(ev, resp, on_finished))

    def _released(self, ev, response, on_finished) -> None:
        if response is not None and response.released:
            ev.outcome = ev.OUTCOME_COMPLETED
            ev.old_ap_released = response.old_ap_released
        else:
            ev.outcome = ev.OUTCOME_RELEASE_FAILED
        self._finish(ev, True, on_finished)

    def _finish(self, ev, moved, on_finished) -> None:
        self.event_pub.publish(ev)
        on_finished(moved)
