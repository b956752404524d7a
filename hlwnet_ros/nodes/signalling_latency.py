"""Handover signalling latency per leg, from the ``HandoverEvent`` leg stamps.

Each event carries a wall-clock stamp per leg: ``request_sent`` (UE), ``ap_received`` and
``ap_committed`` (target AP), ``response_received`` (UE), ``old_ap_released`` (old AP); a leg
that did not happen has a zero stamp. The legs are::

    request    = ap_received       - request_sent
    admit      = ap_committed      - ap_received
    response   = response_received - ap_committed
    release    = old_ap_released   - response_received
    end_to_end = old_ap_released (or response_received without an old AP) - request_sent

:class:`SignallingLatency` collects them and gives ``{leg: {'p50', 'p90', 'p99'}}`` in ms
for ``signalling_latency_ms`` (wall time) and ``signalling_latency_sim_ms`` (sim time), over
the handover attempts (``signalling_attempts``). Initial associations (no old AP) are
counted apart (``initial_associations``): they are no handovers, carry no backhaul delay,
and a UE's first call also waits for its client's discovery.

Sim time: each leg also has a sim-time stamp (``request_sent_sim`` ...); a leg happened
when its two wall stamps are set (sim time 0 is a real stamp at step 0). In lockstep the
simulator does not advance while a UE's handover is in flight, so without a backhaul delay
every leg happens within the step of the request and every sim-time leg is 0 ms. With
``--signalling-delay`` the target commits at the first step at least the delay after the
request (:mod:`.signalling_delay`), and the UE acts on the reply there: the ``admit`` and
``end_to_end`` legs are then the delay rounded up to whole steps. In realtime the sim
stamps are the step each node was in (one step of resolution).
"""

import numpy as np

LEGS = ('request', 'admit', 'response', 'release', 'end_to_end')
PERCENTILES = (50, 90, 99)
NS_PER_MS = 1e6  # ns per ms


STAMPS = ('request_sent', 'ap_received', 'ap_committed', 'response_received',
          'old_ap_released')
SIM_STAMPS = tuple(f'{name}_sim' for name in STAMPS)


def _ns(stamp) -> int:
    if stamp is None:
        return 0  # a message without this stamp: the leg did not happen
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def leg_durations_ns(event, sim: bool = False) -> dict:
    """``{leg: duration ns}`` of the legs of ``event`` whose two wall stamps are both set.

    With ``sim`` the durations are taken from the sim-time stamps (``None`` stamps, from a
    message without them, read as 0).
    """
    wall = [_ns(getattr(event, name, None)) for name in STAMPS]
    pairs = _pairs(wall)
    if int(getattr(event, 'from_ap', -1)) >= 0 and not wall[4]:
        del pairs['end_to_end']  # an old AP that never released: the attempt did not end
    pairs = {leg: ab for leg, ab in pairs.items() if ab[0] and ab[1]}
    if not sim:
        return {leg: b - a for leg, (a, b) in pairs.items()}
    sim_pairs = _pairs([_ns(getattr(event, name, None)) for name in SIM_STAMPS],
                       released=bool(wall[4]))
    return {leg: sim_pairs[leg][1] - sim_pairs[leg][0] for leg in pairs}


def _pairs(stamps, released=None) -> dict:
    """The two stamps of each leg; ``end_to_end`` ends at the release when there was one."""
    sent, received, committed, back, freed = stamps
    ended = freed if (freed if released is None else released) else back
    return {'request': (sent, received), 'admit': (received, committed),
            'response': (committed, back), 'release': (back, freed),
            'end_to_end': (sent, ended)}


def percentiles_ms(values_ms) -> dict:
    """``{'p50', 'p90', 'p99'}`` of ``values_ms`` (all 0.0 with no value)."""
    v = np.asarray(values_ms, dtype=float)
    if not v.size:
        return {f'p{q}': 0.0 for q in PERCENTILES}
    return {f'p{q}': float(x) for q, x in zip(PERCENTILES, np.percentile(v, PERCENTILES))}


class SignallingLatency:
    """Leg latencies of every handover attempt of a run, wall and sim time."""

    def __init__(self):
        self.wall_ms = {leg: [] for leg in LEGS}
        self.sim_ms = {leg: [] for leg in LEGS}
        self.initial_associations = 0

    def add(self, event) -> None:
        """One ``HandoverEvent`` (an initial association is only counted)."""
        if int(getattr(event, 'from_ap', -1)) < 0:
            self.initial_associations += 1
            return
        sim = leg_durations_ns(event, sim=True)
        for leg, ns in leg_durations_ns(event).items():
            # different nodes' clocks (same host) can disagree by a few us: clamp at 0
            self.wall_ms[leg].append(max(ns / NS_PER_MS, 0.0))
            self.sim_ms[leg].append(max(sim[leg] / NS_PER_MS, 0.0))

    def count(self, leg: str = 'end_to_end') -> int:
        """Attempts with a measured ``leg``."""
        return len(self.wall_ms[leg])

    def summary_ms(self) -> dict:
        """``{leg: {'p50', 'p90', 'p99'}}`` in wall-clock ms."""
        return {leg: percentiles_ms(self.wall_ms[leg]) for leg in LEGS}

    def summary_sim_ms(self) -> dict:
        """``{leg: {'p50', 'p90', 'p99'}}`` in sim-time ms (0 in lockstep without a delay)."""
        return {leg: percentiles_ms(self.sim_ms[leg]) for leg in LEGS}
