"""SSS, the signal strength strategy: every UE picks the AP with the highest SINR (MODEL.md §7.2).

SSS balances no load; it is the baseline without LB capability and the start point of GT.
"""

import numpy as np

from hlwnet_ros.policies.base import Decision, Observation, Policy

#: The authors' SSS runtime per call, used as the ``--runtime-lag ji2024`` delay, seconds
#: (mytopo ``runtime_SSS``; it rounds to zero 10 ms steps).
JI2024_SSS_RUNTIME_S = 0.000042


def sss_hosts(sinr_db: np.ndarray) -> np.ndarray:
    """Host AP of each UE under SSS: ``argmax`` of its clipped SINR row, ``(N,)`` int.

    Ties go to the lowest AP index (the first maximum), as ``np.argmax`` does.
    """
    return np.argmax(np.asarray(sinr_db), axis=1).astype(np.int64)


class SssPolicy(Policy):
    """Network-centric SSS: all UEs re-select their strongest AP every ``--interval``."""

    name = 'sss'
    summary = 'signal strength strategy: every UE joins the AP with the highest SINR'
    schedule = 'network'

    def decide(self, obs: Observation, ues: np.ndarray) -> Decision:
        """Choose the strongest AP for each UE in ``ues``."""
        ues = np.asarray(ues, dtype=np.int64)
        return Decision(hosts=sss_hosts(obs.sinr_db[ues]))

    def ji2024_runtime_s(self, n_ues: int) -> float:
        """The authors' SSS runtime (42 us, independent of the UE count), seconds."""
        return JI2024_SSS_RUNTIME_S
