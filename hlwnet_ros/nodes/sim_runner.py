"""The engine's trial, stepped by the graph: decisions arrive from the agents, shares from the APs.

:class:`GraphTrialRunner` is the engine's :class:`~hlwnet_ros.engine.simulation.TrialRunner`
(same world, scheduler, association, landing and metrics, in the same order) with two
hooks replaced: the *decide* part takes the decisions the graph made on this step's
snapshot (:meth:`TrialRunner.accept`, as the engine's own ``_decide`` does), and the
*serve* part computes each UE's throughput ``min(rho C, R)`` from the time shares the
access points reported, for the host each AP says it serves. In a correct run the APs'
hosts equal the engine's association; every disagreement is counted.

With ``follow_aps`` (a signalling delay, or realtime mode) a decision does not move the UE
when it lands: the UE moves when its new AP commits it, so the association in effect
*follows the APs' view* (handovers and interruptions are counted at the commit step).
Without ``check_schedule`` (realtime: agents decide on their own clocks) the decisions are
booked at the step they arrived, and due UEs and effect steps are not compared.
"""

from dataclasses import dataclass
from typing import Optional

import numpy as np

from hlwnet_ros.engine.simulation import TrialRunner
from hlwnet_ros.policies.base import Decision


@dataclass
class GraphDecision:
    """One decision made in the graph for ``ues`` on the snapshot of the current step."""

    ues: np.ndarray
    hosts: np.ndarray
    next_interval_s: Optional[np.ndarray]
    runtime_s: float
    effect_step: int
    """The effect step the decider computed (checked against the engine's)."""


class GraphTrialRunner(TrialRunner):
    """A :class:`TrialRunner` whose decisions and allocations come from the graph."""

    def __init__(self, cfg, seed, channel=None, follow_aps=False, check_schedule=True):
        super().__init__(cfg, seed, channel=channel)
        self.follow_aps = follow_aps
        self.check_schedule = check_schedule
        self.decisions = []
        self.ap_hosts = None
        self.ap_shares = None
        self.association_mismatches = 0
        """UE-steps whose AP-reported host differs from the engine's association."""
        self.effect_mismatches = 0
        """Decisions whose effect step differs from the engine's."""
        self.schedule_mismatches = 0
        """UE-steps where a UE decided although not due, or was due and did not decide."""
        self.last_hosts = self.association.hosts.copy()

    def step_with(self, decisions, ap_hosts: np.ndarray, ap_shares: np.ndarray) -> int:
        """Perform the current step with the graph's decisions and the APs' allocation."""
        self.decisions = list(decisions)
        self.ap_hosts, self.ap_shares = ap_hosts, ap_shares
        return self.step()

    def _decide(self, state, ues: np.ndarray) -> None:
        decided = np.concatenate([d.ues for d in self.decisions]) if self.decisions \
            else np.zeros(0, dtype=np.int64)
        if self.check_schedule:
            self.schedule_mismatches += len(np.setxor1d(decided, ues))
        for d in self.decisions:
            decision = Decision(hosts=d.hosts, next_interval_s=d.next_interval_s)
            effect = self.accept(state.step, d.ues, decision, d.runtime_s)
            if self.check_schedule:
                self.effect_mismatches += int(effect != d.effect_step)
        self.decisions = []

    def step(self) -> int:
        """As :meth:`TrialRunner.step`; decisions of a step nobody was due are still booked."""
        n = self.world.step
        if self.decisions and not len(self.scheduler.due(n)):
            self._decide(self.world.state(), np.zeros(0, dtype=np.int64))
        return super().step()

    def _land(self, n: int) -> None:
        """Move the UEs: with ``follow_aps`` to where the APs say (a commit moves a UE)."""
        if not self.follow_aps:
            super()._land(n)
            return
        self.scheduler.landing(n)  # consumed, so the schedule stays the engine's
        hosts = self.ap_hosts
        moved = np.flatnonzero((hosts >= 0) & (hosts != self.association.hosts))
        if len(moved):
            hho, vho = self.association.apply(n, moved, hosts[moved], count=n > 0)
            self.metrics.record_handovers(hho, vho)

    def _serve(self, state) -> None:
        hosts, shares = self.ap_hosts, self.ap_shares
        served = hosts >= 0
        cap = np.zeros(len(hosts))
        rows = np.flatnonzero(served)
        cap[rows] = state.capacity_mbps[rows, hosts[rows]]
        thr = np.where(served, np.minimum(shares * cap, state.rates_mbps), 0.0)
        if self.association.hho_steps or self.association.vho_steps:
            thr[self.association.interrupted(state.step)] = 0.0
        self.association_mismatches += int(np.count_nonzero(hosts != self.association.hosts))
        self.last_throughput = thr
        self.last_hosts = hosts.copy()
        self.metrics.record_step(state.step, thr, hosts, state.positions)
