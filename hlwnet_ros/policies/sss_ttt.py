"""SSS with the standard (3GPP) handover: hysteresis margin and time-to-trigger.

The paper's SSS baseline "with a standard handover process" (TTT 160 ms, 3GPP R13; the
1 dB margin of Wu et al. 2020). Each UE decides at every step and keeps one timer per AP
(the 3GPP event-A3 rule): the timer of AP ``a`` runs while ``SINR_a > SINR_host +
sss_hysteresis_db`` and resets as soon as that fails. Once a timer has run for
``sss_ttt_s``, the UE hands over to the highest-SINR AP among those whose timers expired,
and all its timers restart against the new host. A UE's first decision is plain SSS.
"""

import numpy as np

from hlwnet_ros.policies.base import Decision, Observation, Policy, PolicyContext
from hlwnet_ros.policies.sss import JI2024_SSS_RUNTIME_S, sss_hosts

#: Slack on the time-to-trigger comparison, seconds (step times are sums of floats).
TIME_SLACK_S = 1e-9


class SssTttPolicy(Policy):
    """User-centric SSS with a per-UE time-to-trigger and hysteresis, decided every step."""

    name = 'sss-ttt'
    summary = ('SSS with the standard handover: switch after the best AP beats the host by '
               'the hysteresis for the time-to-trigger (1 dB, 160 ms)')
    schedule = 'user'

    def __init__(self, ctx: PolicyContext):
        """Start with no host known and no timer running."""
        super().__init__(ctx)
        self._hosts = np.full(ctx.n_ues, -1, dtype=np.int64)
        """(N,) the host this policy last chose per UE (-1 = no decision yet)."""
        self._since_s = None
        """(N, A) time at which each AP started beating the host by the margin (NaN = not)."""

    def decide(self, obs: Observation, ues: np.ndarray) -> Decision:
        """Advance the timers of ``ues`` to ``obs.time_s`` and hand over where one expired."""
        ues = np.asarray(ues, dtype=np.int64)
        sinr = np.asarray(obs.sinr_db)[ues]
        if self._since_s is None:
            self._since_s = np.full((self.ctx.n_ues, sinr.shape[1]), np.nan)
        hosts = self._hosts[ues]
        first = hosts < 0
        hosts[first] = sss_hosts(sinr[first])
        since = self._since_s[ues]
        since[first] = np.nan
        hosts, since = self._advance(sinr, hosts, since, float(obs.time_s))
        self._hosts[ues] = hosts
        self._since_s[ues] = since
        step = np.full(ues.shape[0], self.scenario.step_s)
        return Decision(hosts=hosts.copy(), next_interval_s=step)

    def _advance(self, sinr: np.ndarray, hosts: np.ndarray, since: np.ndarray, now_s: float):
        """Update the timers of K UEs; return their new hosts and timers."""
        sc = self.scenario
        rows = np.arange(hosts.shape[0])
        beats = sinr > sinr[rows, hosts][:, None] + sc.sss_hysteresis_db
        since = np.where(beats, np.where(np.isnan(since), now_s, since), np.nan)
        expired = beats & (now_s - since >= sc.sss_ttt_s - TIME_SLACK_S)
        switch = expired.any(axis=1)
        if switch.any():
            best = np.argmax(np.where(expired[switch], sinr[switch], -np.inf), axis=1)
            hosts = hosts.copy()
            hosts[switch] = best
            since[switch] = np.nan
        return hosts, since

    def ji2024_runtime_s(self, n_ues: int) -> float:
        """The authors' SSS runtime (42 us), seconds."""
        return JI2024_SSS_RUNTIME_S
