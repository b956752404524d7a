"""The UE side of one handover: admit at the target AP, release at the old one, report.

One attempt has one ``handover_id = (ue_id << 32) | attempt``. Legs, each with a wall-clock
stamp and a sim-time stamp: ``request_sent`` (here), ``ap_received`` / ``ap_committed``
(the target's AdmitHandover response), ``response_received`` (here), ``old_ap_released``
(the old AP's ReleaseHandover response). The finished attempt goes out as one
``HandoverEvent``; an initial association (no old AP) skips the release.

With an emulated backhaul delay the target replies at once but commits later
(:mod:`.signalling_delay`): the attempt is then *pending* and the UE keeps its old AP
(make-before-break). A service cannot defer its reply, so the UE acts on it at the commit,
as if the reply had arrived then: in lockstep at the commit step (the agent calls
:meth:`HandoverSignalling.complete_due` at the start of each step), in realtime at the
commit time (a wall timer). Only then does it stamp ``response_received`` and release the
old AP. Without a delay nothing is pending and the legs run back to back, as before.
"""

import time

from hlwnet_ros.middleware.clock import from_msg, wall_msg
from hlwnet_ros.network.handover import classify
from hlwnet_ros.network.handover import HHO
from hlwnet_ros.nodes import topics


class _Attempt:
    """One handover in progress: its event and what to call when it ends."""

    def __init__(self, event, on_moved, on_done):
        self.event, self.on_moved, self.on_done = event, on_moved, on_done
        self.commit_step = None


class HandoverSignalling:
    """Runs handover attempts of one UE over :class:`~.calls.ServiceCalls`.

    Args:
        node: the UE agent (message types, ``stamp_of``, ``current_step``, timers).
        calls: its :class:`~.calls.ServiceCalls`.
        event_pub: publisher of ``/hlwnet/handover_events``.
        ue_id: the UE.
        realtime: pending attempts end on a wall timer (else at their commit step).
    """

    def __init__(self, node, calls, event_pub, ue_id: int, realtime: bool = False):
        self.node = node
        self.calls = calls
        self.event_pub = event_pub
        self.ue_id = ue_id
        self.realtime = realtime
        self.attempts = 0
        self.current = None
        """The :class:`_Attempt` in flight or pending, else ``None``."""
        self._admit = self.admit_type = node.srv_type(topics.ADMIT_TYPE)
        self._release = self.release_type = node.srv_type(topics.RELEASE_TYPE)
        self._event_type = node.msg_type(topics.TYPES[topics.HANDOVER_EVENTS])

    @property
    def pending(self) -> bool:
        """An admitted attempt waits for its commit (the UE is still at its old AP)."""
        return self.current is not None and self.current.commit_step is not None

    @property
    def busy(self) -> bool:
        """An attempt is in flight or pending."""
        return self.current is not None

    def start(self, step: int, from_ap: int, to_ap: int, rate_mbps: float, sinr_db: float,
              on_moved, on_done) -> None:
        """Move the UE from ``from_ap`` (-1: none) to ``to_ap``.

        ``on_moved(moved)`` runs when the attempt ends (whether the UE is at ``to_ap``),
        then ``on_done()``; ``on_done()`` also runs as soon as the attempt turns pending.
        """
        self.attempts += 1
        sim_now = self.node.stamp_of(step)
        ev = self._event_type(handover_id=(self.ue_id << 32) | self.attempts,
                              stamp=sim_now, step=step, ue_id=self.ue_id,
                              from_ap=from_ap, to_ap=to_ap, kind=self._kind(from_ap, to_ap))
        ev.request_sent = wall_msg(self.node)
        ev.request_sent_sim = sim_now
        self.current = attempt = _Attempt(ev, on_moved, on_done)
        request = self._admit.Request(
            handover_id=ev.handover_id, stamp=ev.stamp, step=step, ue_id=self.ue_id,
            from_ap=from_ap, to_ap=to_ap, rate_mbps=rate_mbps, sinr_db=sinr_db,
            request_sent=ev.request_sent, request_sent_sim=sim_now)
        self.calls.call(self._admit, topics.admit_service(to_ap), request,
                        lambda resp: self._admitted(attempt, resp))

    def _kind(self, from_ap, to_ap) -> int:
        kind = classify(from_ap, to_ap, self.node.params.scenario)
        if kind is None:
            return self._event_type.KIND_INITIAL
        return self._event_type.KIND_HHO if kind == HHO else self._event_type.KIND_VHO

    def _admitted(self, attempt, response) -> None:
        ev = attempt.event
        ev.response_received = wall_msg(self.node)
        ev.response_received_sim = self.node.stamp_of(self.node.current_step)
        if response is None or not response.accepted:
            ev.outcome = ev.OUTCOME_TIMEOUT if response is None else ev.OUTCOME_REJECTED
            if response is not None:
                ev.ap_received, ev.ap_received_sim = response.ap_received, \
                    response.ap_received_sim
            self._finish(attempt, False)
            return
        ev.ap_received, ev.ap_committed = response.ap_received, response.ap_committed
        ev.ap_received_sim, ev.ap_committed_sim = response.ap_received_sim, \
            response.ap_committed_sim
        ev.commit_step = response.commit_step
        if ev.from_ap < 0:
            ev.outcome = ev.OUTCOME_COMPLETED
            self._finish(attempt, True)
        elif self._wait_for_commit(attempt, response):
            attempt.on_done()
        else:
            self._send_release(attempt)

    def _wait_for_commit(self, attempt, response) -> bool:
        """Hold a reply whose commit lies ahead; whether it is held."""
        if self.realtime:
            wait_s = (from_msg(response.ap_committed) - time.time_ns()) / 1e9
            if wait_s <= 0.0:
                return False
            attempt.commit_step = int(response.commit_step)
            self.node.one_shot_timer(wait_s, lambda: self._timer_fired(attempt))
            return True
        if int(response.commit_step) <= attempt.event.step:
            return False
        attempt.commit_step = int(response.commit_step)
        return True

    def _timer_fired(self, attempt) -> None:
        if self.current is attempt:
            self._commit_reached(attempt)

    def complete_due(self, step: int, on_done) -> None:
        """Lockstep, at the start of ``step``: end a pending attempt whose commit has come.

        ``on_done()`` runs once that attempt has ended (at once when there is none).
        """
        attempt = self.current
        if attempt is None or attempt.commit_step is None or self.realtime or \
                step < attempt.commit_step:
            on_done()
            return
        attempt.on_done = on_done
        self._commit_reached(attempt)

    def _commit_reached(self, attempt) -> None:
        """The reply counts as arrived now: stamp it and release the old AP."""
        ev = attempt.event
        ev.response_received = wall_msg(self.node)
        ev.response_received_sim = self.node.stamp_of(self.node.current_step)
        attempt.commit_step = None
        self._send_release(attempt)

    def _send_release(self, attempt) -> None:
        ev = attempt.event
        request = self._release.Request(
            handover_id=ev.handover_id, stamp=ev.stamp, step=ev.step, ue_id=self.ue_id,
            ap_id=ev.from_ap, new_ap=ev.to_ap, release_sent=wall_msg(self.node),
            release_sent_sim=self.node.stamp_of(self.node.current_step))
        self.calls.call(self._release, topics.release_service(ev.from_ap), request,
                        lambda resp: self._released(attempt, resp))

    def _released(self, attempt, response) -> None:
        ev = attempt.event
        if response is not None and response.released:
            ev.outcome = ev.OUTCOME_COMPLETED
            ev.old_ap_released = response.old_ap_released
            ev.old_ap_released_sim = response.old_ap_released_sim
        else:
            ev.outcome = ev.OUTCOME_RELEASE_FAILED
        self._finish(attempt, True)

    def _finish(self, attempt, moved) -> None:
        self.event_pub.publish(attempt.event)
        if self.current is attempt:
            self.current = None
        attempt.on_moved(moved)
        attempt.on_done()
