"""The association in effect: host AP per UE, handover counting and handover interruption.

A handover is a change of host AP when a decision lands. It is horizontal (``hho``) between
two LiFi APs and vertical (``vho``) between LiFi and WiFi. The initial association (the
state before step 0's throughput) is not a handover. With ``sc.handover_interruption`` a UE
gets zero throughput for ``hho_interruption_s`` / ``vho_interruption_s`` (rounded up to whole
steps) from the step its handover lands; it keeps its place in the new AP's time sharing,
because the AP's scheduler already counts it.
"""

import numpy as np

from hlwnet_ros.engine.scheduler import lag_steps
from hlwnet_ros.network.handover import handover_kinds
from hlwnet_ros.scenario import Scenario


class Association:
    """Host APs in effect, with handover classification and interruption timers.

    Args:
        sc: the scenario (AP types and the interruption model).
        hosts: (N,) initial host AP of every UE (not counted as handovers).
    """

    def __init__(self, sc: Scenario, hosts: np.ndarray):
        self.scenario = sc
        self.n_aps = sc.n_aps
        self.hosts = np.array(hosts, dtype=np.int64)
        self._check(self.hosts)
        on = sc.handover_interruption
        self.hho_steps = lag_steps(sc.hho_interruption_s, sc.step_s) if on else 0
        """Steps of zero throughput after a horizontal handover."""
        self.vho_steps = lag_steps(sc.vho_interruption_s, sc.step_s) if on else 0
        """Steps of zero throughput after a vertical handover."""
        self.blocked_until = np.zeros(len(self.hosts), dtype=np.int64)
        """(N,) first step at which each UE is served again after its last handover."""

    def _check(self, hosts: np.ndarray) -> None:
        if hosts.size and (hosts.min() < 0 or hosts.max() >= self.n_aps):
            raise ValueError(f'host AP index out of range [0, {self.n_aps - 1}]: {hosts}')

    def apply(self, step: int, ues: np.ndarray, hosts: np.ndarray, count: bool = True) -> tuple:
        """Hand ``ues`` over to ``hosts`` at ``step``; returns ``(n_hho, n_vho)``.

        Args:
            step: the step at which the decision lands.
            ues: (K,) UE indices.
            hosts: (K,) their new host APs.
            count: False for the initial association (no handovers, no interruption).
        """
        ues = np.asarray(ues, dtype=np.int64)
        hosts = np.asarray(hosts, dtype=np.int64)
        self._check(hosts)
        if not count:
            self.hosts[ues] = hosts
            return 0, 0
        hho, vho = handover_kinds(self.hosts[ues], hosts, self.scenario)
        if self.hho_steps:
            self.blocked_until[ues[hho]] = step + self.hho_steps
        if self.vho_steps:
            self.blocked_until[ues[vho]] = step + self.vho_steps
        self.hosts[ues] = hosts
        return int(hho.sum()), int(vho.sum())

    def interrupted(self, step: int) -> np.ndarray:
        """(N,) True for UEs inside a handover interruption at ``step``."""
        return self.blocked_until > step
