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
for ``signalling_latency_ms`` (wall time) and ``signalling_latency_sim_ms`` (sim time).

Sim time: in lockstep the simulator does not advance while a UE's handover is in flight (the
UE reports its step only after the last leg), so every leg of an attempt happens at the sim
time of its decision step, ``event.stamp``, and every sim-time leg is 0 ms. An emulated
backhaul delay (not there yet) would make them non-zero.
"""

import numpy as np

LEGS = ('request', 'admit', 'response', 'release', 'end_to_end')
PERCENTILES = (50, 90, 99)
NS_PER_MS = 1e6  # ns per ms


STAMPS = ('request_sent', 'ap_received', 'ap_committed', 'response_received',
          'old_ap_released')


def _ns(stamp) -> int:
    if stamp is None:
        return 0  # a message without this stamp: the leg did not happen
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def leg_durations_ns(event) -> dict:
    """``{leg: duration ns}`` of the legs of ``event`` whose two stamps are both set."""
    sent, received, committed, back, released = (_ns(getattr(event, name, None))
                                                 for name in STAMPS)
    pairs = {'request': (sent, received), 'admit': (received, committed),
             'response': (committed, back), 'release': (back, released),
             'end_to_end': (sent, released if released else back)}
    if int(getattr(event, 'from_ap', -1)) >= 0 and not released:
        del pairs['end_to_end']  # an old AP that never released: the attempt did not end
    return {leg: b - a for leg, (a, b) in pairs.items() if a and b}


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

    def add(self, event) -> None:
        """One ``HandoverEvent``."""
        for leg, ns in leg_durations_ns(event).items():
            # different nodes' clocks (same host) can disagree by a few us: clamp at 0
            self.wall_ms[leg].append(max(ns / NS_PER_MS, 0.0))
            self.sim_ms[leg].append(0.0)  # lockstep: all legs within the decision step

    def count(self, leg: str = 'end_to_end') -> int:
        """Attempts with a measured ``leg``."""
        return len(self.wall_ms[leg])

    def summary_ms(self) -> dict:
        """``{leg: {'p50', 'p90', 'p99'}}`` in wall-clock ms."""
        return {leg: percentiles_ms(self.wall_ms[leg]) for leg in LEGS}

    def summary_sim_ms(self) -> dict:
        """``{leg: {'p50', 'p90', 'p99'}}`` in sim-time ms (0 in lockstep, no delay)."""
        return {leg: percentiles_ms(self.sim_ms[leg]) for leg in LEGS}
